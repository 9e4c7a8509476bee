# @package _global_
# A fifth round of practice chosen as the fourth was (issue 21, beyond the paper):
# experiment=practice_frontier, then, shown 400 fresh "practice5" placements, the 80 where the
# planned pose lies farthest from every past success (the fourth round's examples included),
# their failures swept over the wrist roll, and the frozen grasp on the test and eval placements.
#   pps-run experiment=practice_frontier2 hydra.run.dir=<a run of experiment=practice_frontier>
defaults:
  - practice_frontier
curriculum:
  stages:
    grasp_practice5:
      type: grasp
      params: {approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: practice5, choose_from: 400, keep_learning: true, trials: 80, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3, grasp_practice4, wrist_practice4]}
    wrist_practice5:
      type: wrist_search
      params: {fine_from: "", from_stage: grasp_practice5, placements: practice5, trials: 400, values: 17, near_examples: true, examples_from: failures}
    grasp_test_frontier2:
      type: grasp
      params: {approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3, grasp_practice4, wrist_practice4, grasp_practice5, wrist_practice5]}
    grasp_eval_frontier2:
      type: grasp
      params: {approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3, grasp_practice4, wrist_practice4, grasp_practice5, wrist_practice5]}
