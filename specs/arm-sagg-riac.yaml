# Flat SAGG-RIAC on explauto's 7-joint planar arm (high_dim config): the only
# model is hand <- joints. Compared with explauto in benchmarks/arm_peer.py.
# The hierarchy update picks an absolute outcome here (hand <- joints (absolute):
# the arm is position-controlled), and random shooting is off: with an absolute
# model the inverse answer is as good (docs/decisions/0001-settings-layout.md).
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
  random_spaces: primitive
  curiosity: 0
  hierarchy:
    every: 500  # the one model appears at the first update; later ones only cost time
    policies: primitive
  execution:
    learning:
      contexts: {planning: false}
      shooting: {samples: 0}
evaluation:
  every: 0
