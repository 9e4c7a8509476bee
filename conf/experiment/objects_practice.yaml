# @package _global_
# Learning on a mix of objects (issue 21, beyond the paper: the paper's future work), then the
# grasp on each object again: experiment=objects, then practice_objects (20 fresh "practice"
# placements of each object, each success a wrist example keeping the target's major axis as seen,
# the failures swept over 9 wrist rolls) and grasp_objects_practised, the grasp, frozen, on the
# same 40 eval placements of each object with those examples, each roll taken from the examples
# nearest in the joints and in the target's axis (wrist_by_shape).
#   pps-run experiment=objects_practice hydra.run.dir=<a run of experiment=objects, or a finished default run>
defaults:
  - objects
curriculum:
  stages:
    practice_objects:
      type: objects
      params: {skill: practice, approach: cosine, preshape: true, wrist: true, offset: true, trials: 20, values: 9, wrist_by_shape: 0.01}
    grasp_objects_practised:
      type: objects
      params: {skill: grasp, approach_by_shape_from: "", approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects]}
