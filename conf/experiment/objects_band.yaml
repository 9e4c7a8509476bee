# @package _global_
# Approaching along, as a tie-break inside the cosine's band (issue 21, beyond the paper): as
# experiment=objects_along, after experiment=objects_fine, a fifth practice round on the block
# lying down and the 5 cm block, comparing on 40 fresh "practice7" placements C(g_f, o) = -1,
# C = 0, approaching along the mean gripper vector of the grasps that held, and a fourth way:
# among the candidates within the rule's band of C = -1, the one reaching furthest along that
# vector (none inside: the one nearest -1). Each object keeps the best, practises with it and
# sweeps each failure that bumped it over 33 rolls; then the frozen grasp on the 40 eval
# placements of every object.
#   pps-run experiment=objects_band hydra.run.dir=<a run of experiment=objects_fine>
defaults:
  - objects_fine
curriculum:
  stages:
    practice_objects_band:
      type: practice_objects
      params: {approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_lying, block_5cm], trials: 40, values: 33, cosines: [-1.0, 0.0], along_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine], along_within: [-1.0], placements: practice7, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_shape, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine]}
    grasp_objects_band:
      type: grasp_objects
      params: {approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_band, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_band]}
