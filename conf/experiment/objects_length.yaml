# @package _global_
# The shortest gripper vector worth choosing (issue 21, beyond the paper): after
# experiment=objects_along, the agent's practice grasps that bumped their target, by how long the
# gripper vector was seen at their final node in (u, v, d), give the longest length below which
# they held at most 5% of the time (a gripper seen along the line of sight is seen short, and its
# cosine with o is noise); then the grasp, frozen, on the same 40 eval placements of every object
# with all the examples, leaving out the candidates seen shorter while a longer one remains.
#   pps-run experiment=objects_length hydra.run.dir=<a run of experiment=objects_along>
defaults:
  - objects_along
curriculum:
  stages:
    learn_gripper_length:
      type: learn_gripper_length
      params: {from_stages: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along], max_rate: 0.05, min_trials: 20}
    grasp_objects_length:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along]}
