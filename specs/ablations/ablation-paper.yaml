# Ablation on the paper's benchmark room: CHIME against flat SAGG-RIAC, an RRT
# planner against straight lines, and Gaussian-process inverse models against
# k-NN. `chime ablate specs/ablations/ablation-paper.yaml --workers 2`; see docs/ablation.md.
#
# 3 seeds x 1500 iterations keeps the whole ablation under ~10 min on 2 cores
# (the gp variant dominates: ~10x a k-NN run). Use {count: 5} and
# iterations=2000 for the intended size (~25 min on 2 busy cores).
name: ablation-paper
base: ../paper-chime.yaml
overrides: [iterations=1500]
seeds: {count: 3, root: 0}
variants:
  chime: []
  # What turns paper-chime.yaml into paper-sagg-riac.yaml: models only from
  # primitive spaces, and no context planning.
  sagg_riac: [learner.hierarchy.policies=primitive, learner.execution.context_planning=false]
  rrt: [planner.type=rrt]
  gp: [inverse_model.type=gp]
