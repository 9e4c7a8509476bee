# @package _global_
# A second round of practice with exploration (issue 21, beyond the paper): experiment=practice_sweep,
# then 80 more fresh placements ("practice2") grasped with everything learned so far (each success
# joining the examples), the failures among them swept over the wrist roll, and the grasp, frozen,
# on the test and eval placements with all of it.
#   pps-run experiment=practice_sweep2 hydra.run.dir=<a run of experiment=practice_sweep, or a finished default run>
defaults:
  - practice_sweep
curriculum:
  stages:
    grasp_practice2:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: practice2, keep_learning: true, trials: 80, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice]}
    wrist_practice2:
      type: sweep
      params: {choice: wrist, fine_from: "", from_stage: grasp_practice2, placements: practice2, trials: 80, values: 17, examples_from: failures}
    grasp_test_swept2:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2]}
    grasp_eval_swept2:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2]}
