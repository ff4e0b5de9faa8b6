# CHIME on the tool-use world: an arm with a gripper, a stick and a toy only the
# stick reaches, with useless primitives, noise and constant observables and two
# wandering cats. The component sections are those of paper-chime.yaml, unchanged:
# the default learner, not one tuned for this world. Its budget is the world's own:
# the stick's poses and the toy's moves lie three levels up, each a region of its
# own to cover, and a test is scored by how near the examples it can draw on came
# (docs/decisions/0131).
name: tool-use-chime
seed: 0
iterations: 100000
environment:
  type: tool_use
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
  every: 10000
  environment: {reset_every: 0}  # the stick and the toy go back every 20 steps: not in the middle of a test
