# CHIME on the switch-and-lamp world (docs/environments/switch-lamp.md): a point agent, a switch set by
# two pads, a lamp that follows the switch in the same step, and 17 distractor spaces. The learner's
# components are paper-chime.yaml's; every learner setting is the default (see docs/spec-reference.md).
name: switch-lamp
seed: 0
iterations: 3000
environment:
  type: switch_lamp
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
  # no evaluation.environment: the world never resets by itself, so nothing can cut a test short
