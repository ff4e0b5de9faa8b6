# CHIME on the paper's benchmark room (§IV): 9 useless primitive spaces,
# 94 noise/constant observables, periodic resets. The main job of README.md.
name: paper-chime
seed: 0
iterations: 5000
environment:
  type: room
  preset: paper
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
  progress_noise: 2  # progress must stand out of the competence noise (flat noisy models drew the episodes)
learner:
  p_random: 0.2
  curiosity: 0.8  # most goal episodes re-enact what went with unexplained changes (the reward), once there are some
  hierarchy:
    every: 50
  execution:
    step_budget: 10
    context_noise: 0.01  # about 5 cm around the pose a push was made from: pushes go new ways (docs/engine.md)
    chain_learning: true  # pushes chosen through the robot, offset and object models together (docs/engine.md)
    chain_samples: 64     # a lighter search while learning: runs take 3x a run without it, not 9x
    chain_horizon: 6
    chain_refinements: 2
evaluation:
  every: 500
  step_budget: 20                # two reset periods: in one, even a hand-written pusher scores 0.80 and 0.70
  environment: {reset_every: 0}  # no reset in the middle of a test (the testbench's own room only)
  execution:                     # the testbench's full search, pursued to 5 cm, never re-approaching,
    {chain_samples: 256, chain_horizon: 8, chain_refinements: 3, tolerance: 0.02, chain_fallback: false,
     chain_step_cost: 0.01, chain_spread: 1}  # and no push the evidence is split on (docs/engine.md)
