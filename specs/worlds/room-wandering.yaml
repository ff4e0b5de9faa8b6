# CHIME on the paper's benchmark room (paper §IV) plus one wandering disc: a distractor
# that moves by itself every step (predictable from its past, never controllable).
# Everything else, learner included, is specs/paper-chime.yaml unchanged.
name: room-wandering
seed: 0
iterations: 5000
environment:
  type: room
  preset: paper_wandering
inverse_model:
  type: knn
  k: 5
  mode: nearest
  inverse_context_weight: 0.2  # pick examples by what they achieved; context planning reaches their context
competence:
  type: knn_gain
planner:
  type: straight_line
interest:
  type: sagg_riac
  progress_noise: 2  # progress must stand out of the competence noise
evaluation:
  every: 500
  environment: {reset_every: 0}  # the room resets every 10 primitives: not in the middle of a test
