# Flat SAGG-RIAC on the paper's room: policies are primitive spaces only, no
# context planning, goals chosen by interest alone. Tested as paper-chime.yaml.
name: paper-sagg-riac
seed: 0
iterations: 5000
environment:
  type: room
  preset: paper
inverse_model:
  type: knn
  k: 5
  mode: nearest
  inverse_context_weight: 0.2
competence:
  type: knn_gain
planner:
  type: straight_line
interest:
  type: sagg_riac
  progress_noise: 2  # progress must stand out of the competence noise
learner:
  curiosity: 0
  hierarchy:
    policies: primitive
  execution:
    learning:
      contexts: {planning: false}
      chain: {enabled: false}
    testing:
      contexts: {planning: false}
evaluation:
  every: 500
  environment: {reset_every: 0}  # the room resets every 10 primitives: not in the middle of a test
