# @package _global_
# More practice where the grasp on other objects is weakest (issue 21, beyond the paper): after
# experiment=objects_reach, a third practice round on the two graspable objects the agent grasped
# least in its own practice (the 5 cm block and the block lying down): 40 fresh "practice3"
# placements each, at each object's approach chosen by its shape, each success an example, each
# failure that bumped it swept over the wrist roll; then the grasp, frozen, on the same 40 eval
# placements of every object with all the examples.
#   pps-run experiment=objects_focus hydra.run.dir=<a run of experiment=objects_reach>
defaults:
  - objects_reach
curriculum:
  stages:
    practice_objects_focus:
      type: objects
      params: {skill: practice, approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_5cm, block_lying], trials: 40, values: 9, placements: practice3, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape]}
    grasp_objects_focus:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_shape, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus]}
