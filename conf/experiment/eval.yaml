# @package _global_
# The default protocol, then the learned grasp, unchanged, on the seed's 120 eval placements
# (unseen, never used for learning; issue 21): grasp_eval.  With grasp_test's 40 they are the
# "unseen" figure pps-seeds pools with its 95% interval.  On a finished default run only the
# new stage runs:
#   pps-run experiment=eval hydra.run.dir=<the run>
curriculum:
  stages:
    grasp_eval:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120}
