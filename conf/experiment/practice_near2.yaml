# @package _global_
# A third round of practice, with the policy it is tested with (issue 21, beyond the paper):
# experiment=practice_near, then 80 fresh placements ("practice3") grasped choosing the pose
# nearest a past success (near_examples), each success joining the examples, the failures among
# them swept over the wrist roll (choosing as the trial did: the one example a sweep trial has is
# the trial's own pose), and the grasp, frozen, on the test and eval placements with all
# the examples.
#   pps-run experiment=practice_near2 hydra.run.dir=<a run of experiment=practice_near, or a finished default run>
defaults:
  - practice_near
curriculum:
  stages:
    grasp_practice3:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: practice3, keep_learning: true, trials: 80, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2]}
    wrist_practice3:
      type: sweep
      params: {choice: wrist, fine_from: "", from_stage: grasp_practice3, placements: practice3, trials: 80, values: 17, near_examples: true, examples_from: failures}
    grasp_test_near2:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3]}
    grasp_eval_near2:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3]}
