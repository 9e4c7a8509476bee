# @package _global_
# The default protocol, then the learned grasp, unchanged, on other objects (issue 21): each scene
# of grasp_objects' list (conf/scene/: 3, 4, 5 and 6 cm blocks, a cylinder, a block lying on its
# side, a block turned 30 degrees) on 40 unseen (eval) placements.  On a finished default run
# only the new stage runs:
#   pps-run experiment=objects hydra.run.dir=<the run>
curriculum:
  stages:
    grasp_objects:
      type: objects
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, trials: 40}
