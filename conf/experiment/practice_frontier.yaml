# @package _global_
# A fourth round of practice, where the agent's experience is thinnest (issue 21, beyond the
# paper): experiment=practice_near2, then, shown 400 fresh "practice4" placements, the agent
# plans each grasp at home and practises on the 80 whose planned pose lies farthest from every
# past success (choose_from), each success joining the examples, the failures among them swept
# over the wrist roll; then the grasp, frozen, on the test and eval placements with all the
# examples.
#   pps-run experiment=practice_frontier hydra.run.dir=<a run of experiment=practice_near2>
defaults:
  - practice_near2
curriculum:
  stages:
    grasp_practice4:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: practice4, choose_from: 400, keep_learning: true, trials: 80, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3]}
    wrist_practice4:
      type: sweep
      params: {choice: wrist, fine_from: "", from_stage: grasp_practice4, placements: practice4, trials: 400, values: 17, near_examples: true, examples_from: failures}
    grasp_test_frontier:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3, grasp_practice4, wrist_practice4]}
    grasp_eval_frontier:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120, wrist_from: wrist_search, extra_examples_from: [grasp_practice, wrist_practice, grasp_practice2, wrist_practice2, grasp_practice3, wrist_practice3, grasp_practice4, wrist_practice4]}
