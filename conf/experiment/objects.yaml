# @package _global_
# Other objects, after the default protocol (beyond the paper: the paper's future work).  The
# objects are conf/scene/'s scenes of one object: 3, 4, 5 and 6 cm blocks, a cylinder, a block
# lying on its side and one turned 30 degrees; every evaluation is on the same 40 unseen (eval)
# placements of each.
# - grasp_objects, reach_objects: the grasp and the reach learned on one block, unchanged.
# - practice_objects: 20 fresh placements of each object, each success a wrist example keeping
#   the target's major axis o as seen, each failure that bumped it swept over 9 wrist rolls; the
#   grasps after it take the roll from the examples nearest in the joints and in o (wrist_by_shape).
# - practice_objects_shape: on each object C(g_f, o) = -1 and 0 compared first, the better kept
#   for it with its mean o; later grasps approach each target at the cosine of the object seen
#   most like it (approach_by_shape_from is wired to the latest stage that compared cosines).
# - practice_objects_focus, _fine: more practice on the two objects grasped least (the 5 cm block
#   and the lying one), the second with 33 wrist rolls instead of 9.
# - practice_objects_along: also approaching along the mean gripper vector of the earlier
#   practice grasps (along).
# - learn_gripper_length: the gripper length seen below which the practice grasps held at most 5%
#   of the time; grasp_objects_length leaves shorter candidates out, with every example.
#   pps-run experiment=objects                       (or on a finished default run: hydra.run.dir=<the run>)
curriculum:
  stages:
    grasp_objects:
      type: objects
      params: {skill: grasp, wrist: true, offset: true, trials: 40}
    practice_objects:
      type: objects
      params: {skill: practice, wrist: true, offset: true, trials: 20, values: 9, placements: objects, wrist_by_shape: 0.01}
    practice_objects_shape:
      type: objects
      params: {skill: practice, wrist: true, offset: true, trials: 20, values: 9, cosines: [-1.0, 0.0], placements: objects2, wrist_by_shape: 0.01}
    reach_objects:
      type: objects
      params: {skill: reach, trials: 40}
    practice_objects_focus:
      type: objects
      params: {skill: practice, wrist: true, offset: true, objects: [block_5cm, block_lying], trials: 40, values: 9, placements: objects3, wrist_by_shape: 0.01}
    practice_objects_fine:
      type: objects
      params: {skill: practice, wrist: true, offset: true, objects: [block_5cm, block_lying], trials: 40, values: 33, placements: objects4, wrist_by_shape: 0.01}
    practice_objects_along:  # its stream, practice7, is also the default's round 7: after a run that
      # practised that long it practises these objects at that round's placements (never evaluated on)
      type: objects
      params: {skill: practice, wrist: true, offset: true, objects: [block_lying, block_5cm], trials: 40, values: 33, cosines: [-1.0, 0.0], along: true, placements: practice7, wrist_by_shape: 0.01}
    learn_gripper_length:
      type: learn_gripper_length
      params: {max_rate: 0.05, min_trials: 20}
    grasp_objects_length:
      type: objects
      params: {skill: grasp, wrist: true, offset: true, trials: 40, wrist_by_shape: 0.01}
