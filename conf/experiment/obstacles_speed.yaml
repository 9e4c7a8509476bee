# @package _global_
# The pace of a reach among obstacles, learned (issue 21, beyond the paper): experiment=
# obstacles_learned, then the avoiding reach with the learned rule on 40 fresh "practice2"
# three-block placements at each of three paces (1, 0.7 and 0.4 of the body's own), the pace
# kept whose reaches the agent saw bump the target with no obstacle seen bumped most often, and
# the avoiding reach at that pace on the same 40 unseen (eval) placements as the others.
# On a finished default run (or one of experiment=obstacles_learned):
#   pps-run experiment=obstacles_speed hydra.run.dir=<the run>
defaults:
  - obstacles_learned
curriculum:
  stages:
    speed_sweep_among_blocks:
      type: sweep
      params: {choice: pace, selection: nearest, jacobian: true, push: true, placements: practice2, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true, values: [1.0, 0.7, 0.4]}
    reach_avoiding_learned_paced:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: eval, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
