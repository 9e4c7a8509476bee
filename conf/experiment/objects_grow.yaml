# @package _global_
# Growing the graph where the plans lacked a pose (issue 21, beyond the paper): after
# experiment=objects_along, babbling toward the 5 cm block's practice targets whose grasp found no
# candidate within the band of the cosine it sought (from the nodes within 24 px that do approach
# them so, steered 8 px a step), then a sixth practice round on the 5 cm block (40 fresh "practice8"
# placements, each failure that bumped it swept over 33 rolls), then the grasp, frozen, on the same
# 40 eval placements of every object with all the examples, and the reach, unchanged, on the
# grown graph (the same placements).
#   pps-run experiment=objects_grow hydra.run.dir=<a run of experiment=objects_along>
defaults:
  - objects_along
curriculum:
  stages:
    target_babble:
      type: target_babble
      params: {nodes: 1000, sigma_fraction: 0.03, tolerance: 0.25, steer_px: 8.0, radius_px: 24.0, graph_from: [babble, approach_babble], approach_from: compare_tie_breaks, objects: [block_5cm], targets_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along]}
    practice_objects_grown:
      type: practice_objects
      params: {approach: cosine, preshape: true, wrist: true, offset: true, objects: [block_5cm], trials: 40, values: 33, placements: practice8, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_along, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along]}
    grasp_objects_grown:
      type: grasp_objects
      params: {approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, approach_by_shape_from: practice_objects_along, aperture_from: aperture_sweep, approach_from: compare_tie_breaks, wrist_from: wrist_search, fine_from: fine_tune, extra_examples_from: [practice_objects, practice_objects_shape, practice_objects_focus, practice_objects_fine, practice_objects_along, practice_objects_grown]}
    reach_objects_grown:
      type: reach_objects
      params: {trials: 40, placements: eval, intersection_from: learn_intersection, selection_from: learn_nearest, push_from: push_sweep}
