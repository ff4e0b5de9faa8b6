# Flat SAGG-RIAC on explauto's 7-joint planar arm (high_dim config): the only
# model is hand <- joints. Compared with explauto in benchmarks/arm_peer.py.
# local_linear beat nearest on the bench (seed 0: 0.189 vs 0.273 mean error);
# the random-shooting default (64) is kept: with 0 the run is 3x faster but
# explores worse (same-rows absolute model 0.047 vs 0.037).
name: arm-sagg-riac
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
  mode: local_linear
competence:
  type: knn_gain
planner:
  type: straight_line
interest:
  type: sagg_riac
learner:
  p_random: 0.2
  random_spaces: primitive
  hierarchy:
    every: 50
    policies: primitive
  execution:
    step_budget: 10
    context_planning: false
evaluation:
  every: 0
