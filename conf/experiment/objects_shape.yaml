# @package _global_
# The approach chosen by the object's perceived shape (issue 21, beyond the paper: the paper's
# future work, "the pre-shape and approach from the object's perceived size and shape"):
# experiment=objects_practice, then practice_objects_shape (on 20 fresh "practice2" placements of
# each object, the grasp at C(g_f, o) = -1 and at 0, 20 trials each, the better kept for that
# object with its mean major axis o as seen; then practice and wrist sweeps with it) and
# grasp_objects_shape, the grasp, frozen, on the same 40 eval placements of each object, each
# target approached at the cosine learned on the object seen most like it.
#   pps-run experiment=objects_shape hydra.run.dir=<a run of experiment=objects_practice, or a finished default run>
defaults:
  - objects_practice
curriculum:
  stages:
    practice_objects_shape:
      type: objects
      params: {skill: practice, approach_by_shape_from: "", approach: cosine, preshape: true, wrist: true, offset: true, trials: 20, values: 9, cosines: [-1.0, 0.0], placements: practice2, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects]}
    grasp_objects_shape:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01, wrist_from: wrist_search, extra_examples_from: [practice_objects, practice_objects_shape]}
