# @package _global_
# Practice on fresh placements, after the default protocol (beyond the paper), whose grasp_eval
# is the frozen grasp before any practice, on the 120 eval placements.  Then four rounds, each on 80
# fresh placements of its own stream: the grasp keeps learning (each success joins the wrist
# examples of every later stage: share_examples), and each practice trial that bumped the block
# without grasping it is repeated over 17 wrist rolls (wrist_practiceN, examples_from: failures),
# the centre of its longest run of grasps a new example.  From the third round the grasp chooses,
# among the candidates the cosine rule admits, the pose nearest a past success (near_examples);
# in the fourth it is shown 400 placements and practises on the 80 where its planned pose lies
# farthest from every past success (choose_from).  Last, the grasp, frozen, on the 40 test and
# 120 eval placements with every example: pps-seeds --stages grasp_test_practised,grasp_eval_practised
# pools them.  Each stage takes the wrist examples of every earlier one that has some, and each
# sweep the trials of the grasp stage before it (pps-run --validate prints the wiring).
#   pps-run experiment=practice                      (or on a finished default run: hydra.run.dir=<the run>)
curriculum:
  stages:
    grasp_practice:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: practice, trials: 80, share_examples: true}
    wrist_practice:
      type: sweep
      params: {choice: wrist, placements: practice, trials: 80, values: 17, examples_from: failures, fine_from: ""}
    grasp_practice2:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: practice2, trials: 80, share_examples: true}
    wrist_practice2:
      type: sweep
      params: {choice: wrist, placements: practice2, trials: 80, values: 17, examples_from: failures, fine_from: ""}
    grasp_practice3:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice3, trials: 80, share_examples: true}
    wrist_practice3:
      type: sweep
      params: {choice: wrist, near_examples: true, placements: practice3, trials: 80, values: 17, examples_from: failures, fine_from: ""}
    grasp_practice4:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice4, choose_from: 400, trials: 80, share_examples: true}
    wrist_practice4:
      type: sweep
      params: {choice: wrist, near_examples: true, placements: practice4, trials: 400, values: 17, examples_from: failures, fine_from: ""}
    grasp_test_practised:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40}
    grasp_eval_practised:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120}
