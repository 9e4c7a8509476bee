# @package _global_
# Practice with exploration (issue 21, beyond the paper): experiment=practice's stages, then the
# practice trials that bumped the block without grasping it swept over the wrist roll
# (wrist_practice: wrist_search on the practice placements, examples_from: failures), and the
# grasp, frozen, on the test and eval placements with those examples too.  Practice alone copies
# the wrist values the agent already has; the sweep finds new ones where they did not serve.
#   pps-run experiment=practice_sweep hydra.run.dir=<a finished default run, or one of experiment=practice>
defaults:
  - practice
curriculum:
  stages:
    wrist_practice:
      type: sweep
      params: {choice: wrist, fine_from: "", from_stage: grasp_practice, placements: practice, trials: 80, values: 17, examples_from: failures}
    grasp_test_swept:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice]}
    grasp_eval_swept:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice]}
