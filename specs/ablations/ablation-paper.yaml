# Ablation on the paper's benchmark room: CHIME against flat SAGG-RIAC, an RRT
# planner against straight lines, and Gaussian-process inverse models against
# k-NN. `chime ablate specs/ablations/ablation-paper.yaml --workers 2`; see docs/ablation.md.
#
# 20 runs; rrt and gp runs take 2-3x a k-NN straight-line run. Results: docs/ablation/summary.md.
name: ablation-paper
base: ../paper-chime.yaml
overrides: [iterations=2000]
seeds: {count: 5, root: 0}
variants:
  chime: []
  # What turns paper-chime.yaml into paper-sagg-riac.yaml: models only from
  # primitive spaces, no context planning, no chained search, no curiosity about unexplained changes.
  sagg_riac: [learner.hierarchy.policies=primitive, learner.execution.learning.contexts.planning=false,
              learner.execution.testing.contexts.planning=false, learner.execution.learning.chain.enabled=false,
              learner.curiosity=0]
  rrt: [planner.type=rrt]
  gp: [inverse_model.type=gp]
