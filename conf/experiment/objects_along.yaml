# @package _global_
# Approaching along the direction the agent's grasps succeeded along (issue 21, beyond the paper):
# after experiment=objects_fine, a fifth practice round on the 5 cm block and the block lying
# down. Each compares, on 40 fresh "practice7" placements, the cosines C(g_f, o) = -1 and 0 with
# approaching along the mean gripper vector g_f of the practice grasps that held (the candidate
# whose g_f reaches furthest along it), keeps the best for that object, practises with it and
# sweeps each failure that bumped it over 33 rolls; then the grasp, frozen, on the same 40 eval
# placements of every object, each with its approach and all the examples.
#   pps-run experiment=objects_along hydra.run.dir=<a run of experiment=objects_fine>
defaults:
  - objects_fine
curriculum:
  stages:
    practice_objects_along:
      type: objects
      params: {skill: practice, approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_lying, block_5cm], trials: 40, values: 33, cosines: [-1.0, 0.0], along_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine], placements: practice7, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_shape, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine]}
    grasp_objects_along:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along]}
