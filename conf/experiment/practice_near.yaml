# @package _global_
# The grasp, frozen, choosing among the candidates the cosine rule admits the pose nearest a past
# success (near_examples; issue 21, beyond the paper), on the test and eval placements, with every
# example of experiment=practice_sweep2.
#   pps-run experiment=practice_near hydra.run.dir=<a run of experiment=practice_sweep2, or a finished default run>
defaults:
  - practice_sweep2
curriculum:
  stages:
    grasp_test_near:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2]}
    grasp_eval_near:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2]}
