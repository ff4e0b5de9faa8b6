# The paper's benchmark room (9 useless primitive spaces, 94 noise and
# constant observables) with the default learner: the suite's reference world.
# benchmarks/worlds.py runs every spec of this folder; they differ in their
# environment and iteration budget only (docs/worlds.md).
name: world-room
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
  progress_noise: 2
evaluation:
  every: 500
  environment: {reset_every: 0}  # the room resets every 10 primitives: not in the middle of a test
