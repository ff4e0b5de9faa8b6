# Random motor babbling baseline: only random primitive commands; the
# hierarchy update still watches the data, to show what babbling reveals.
name: paper-random
seed: 0
iterations: 5000
environment:
  type: room
  preset: paper
inverse_model:
  type: knn
competence:
  type: knn_gain
planner:
  type: straight_line
interest:
  type: random
learner:
  p_random: 1.0
  random_spaces: primitive
  curiosity: 0
evaluation:                      # the tests of paper-chime.yaml
  every: 500
  environment: {reset_every: 0}
