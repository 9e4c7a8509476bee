# @package _global_
# Practice on fresh placements (issue 21, beyond the paper): after the default protocol the
# learned grasp runs on 80 "practice" placements (never training, test or eval ones), each
# success joining the wrist examples as the paper proposes ("any time new successes are achieved,
# they can be treated as new example grasps"); then the grasp, frozen, on the test and eval
# placements with the practised examples.  grasp_eval (the frozen policy without practice, on
# the same eval placements) is the figure to compare with.  On a finished default run:
#   pps-run experiment=practice hydra.run.dir=<the run>
curriculum:
  stages:
    grasp_eval:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120}
    grasp_practice:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: practice, keep_learning: true, trials: 80}
    grasp_test_practised:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 40, extra_examples_from: [grasp_practice]}
    grasp_eval_practised:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120, extra_examples_from: [grasp_practice]}
