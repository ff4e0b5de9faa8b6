# A complete spec for the fake components of tests/conftest.py.
name: fake-line
seed: 3
iterations: 200
environment:
  type: line
  length: 2.5
inverse_model: {type: knn, k: 3}
planner:
  type: rrt
  max_nodes: 100
learner:
  p_random: 0.3
  hierarchy:
    beta: 0.1
evaluation:
  every: 50
  goals: 5
