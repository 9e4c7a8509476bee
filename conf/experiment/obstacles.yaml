# @package _global_
# Reaching among obstacles (issue 21, beyond the paper): three blocks on the table, the green one
# the target (the experimenter names it), the others obstacles.  The final reach as the default
# protocol learned it, once planning as before and once keeping the final hand and the path off
# the obstacles (avoid_obstacles), and that without the push-through (gently), on the same 40
# unseen (eval) three-block placements.  The
# summaries count the trials that moved an obstacle (ground truth).  On a finished default run:
#   pps-run experiment=obstacles hydra.run.dir=<the run>
curriculum:
  stages:
    reach_among_blocks:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: eval, trials: 40, n_blocks: 3, target: green}
    reach_avoiding_blocks:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: eval, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
    reach_avoiding_blocks_gently:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: false, placements: eval, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
