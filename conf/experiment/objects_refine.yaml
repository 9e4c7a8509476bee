# @package _global_
# The wrist rolls it has, measured again more finely where it practised (issue 21, beyond the
# paper): after experiment=objects_fine, refine_rolls grasps the 5 cm block again on each of the
# 120 placements its four practice rounds used, at the roll its policy chooses there, then over 7
# rolls 10 degrees apart about it; the centre of the rolls that held is a new example with that
# spacing.  grasp_objects_refined is then the grasp, frozen, on the same 40 eval placements of every
# object with all the examples, each example's distance adding wrist_precision times its roll's
# uncertainty (half its sweep's spacing; a success never swept, pi / 4).
#   pps-run experiment=objects_refine hydra.run.dir=<a run of experiment=objects_fine>
defaults:
  - objects_fine
curriculum:
  stages:
    refine_rolls:
      type: refine_rolls
      params: {approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_5cm], revisit: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine], span: 30.0, values: 7, wrist_by_shape: 0.01, wrist_precision: 0.5, approach_by_shape_from: practice_objects_shape, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine]}
    grasp_objects_refined:
      type: grasp_objects
      params: {approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, wrist_precision: 0.5, approach_by_shape_from: practice_objects_shape, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, refine_rolls]}
