# explauto's 7-joint planar arm (chime-arm) with the default learner: one true
# model, hand <- joints. benchmarks/worlds.py runs every spec of this folder;
# they differ in their environment and iteration budget only (docs/worlds.md).
name: world-arm
seed: 0
iterations: 2000
environment:
  type: arm
  n_joints: 7
  length_ratio: 1.5
  noise: 0.02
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
