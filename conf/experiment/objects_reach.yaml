# @package _global_
# The learned reach, unchanged, on the other objects (issue 21, beyond the paper): after
# experiment=objects_shape, the final reach skill (nearest candidate, Jacobian correction,
# push-through) on each object of grasp_objects' list, on the same 40 unseen (eval) placements.
# Nothing is learned from these trials.  On a finished objects_shape run only the new stage runs:
#   pps-run experiment=objects_reach hydra.run.dir=<the run>
# On any other finished run, append the stage alone:
#   pps-run hydra.run.dir=<the run> '+curriculum.stages.reach_objects={type: reach_objects}'
defaults:
  - objects_shape
curriculum:
  stages:
    reach_objects:
      type: objects
      params: {skill: reach, trials: 40, placements: eval}
