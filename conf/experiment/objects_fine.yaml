# @package _global_
# A finer wrist sweep on the objects whose grasp needs the roll most exactly (issue 21, beyond the
# paper): after experiment=objects_focus, a fourth practice round on the 5 cm block (3.9 mm to
# spare each side of the open gap) and the block lying down (the fingers must cross its 4 cm
# width, not its 10 cm length): 40 fresh "practice6" placements each, each failure that bumped it
# swept over 33 rolls (11 degrees apart, against 9 rolls 43 degrees apart before); then the grasp,
# frozen, on the same 40 eval placements of every object with all the examples.
#   pps-run experiment=objects_fine hydra.run.dir=<a run of experiment=objects_focus>
defaults:
  - objects_focus
curriculum:
  stages:
    practice_objects_fine:
      type: objects
      params: {skill: practice, approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_5cm, block_lying], trials: 40, values: 33, placements: practice6, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_shape, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus]}
    grasp_objects_fine:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_shape, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine]}
