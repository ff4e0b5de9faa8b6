# Flat SAGG-RIAC baseline on the same room and components: models only from
# primitive spaces (no hierarchy over observables, no context planning).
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
  progress_noise: 2  # progress must stand out of the competence noise (flat noisy models drew the episodes)
learner:
  p_random: 0.2
  hierarchy:
    every: 50
    policies: primitive
  execution:
    step_budget: 10
    context_planning: false
evaluation:                      # the tests of specs/paper-chime.yaml (it has no chained pushes to search)
  every: 500
  step_budget: 20
  environment: {reset_every: 0}
  execution: {tolerance: 0.02}
