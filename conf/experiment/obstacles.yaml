# @package _global_
# Among obstacles, after the default protocol (beyond the paper): three blocks on the table, the
# green one the target (the experimenter names it), the others obstacles.  Every evaluation is on
# the same 40 unseen (eval) three-block placements, and each summary counts the trials that moved
# an obstacle (ground truth).
# - reach_among_blocks: the final reach planning as before; reach_avoiding_blocks keeping the
#   final hand and the path off the obstacles (avoid_obstacles, by mask and depth), and _gently
#   that without the push-through.
# - reach_among_blocks_practice, learn_obstacles: 40 reaches on fresh placements planned as
#   before, and from the agent's own obstacle bumps the intersections a plan keeps off;
#   reach_avoiding_learned avoids by that rule.
# - grasp_among_blocks, grasp_avoiding_blocks (by mask and depth), grasp_avoiding_learned: the
#   learned grasp likewise.
# - speed_sweep_among_blocks: the avoiding reach at 1, 0.7 and 0.4 of the body's pace on fresh
#   placements, the pace kept whose reaches the agent saw bump the target with no obstacle seen
#   bumped most often; reach_avoiding_learned_paced reaches at it.
#   pps-run experiment=obstacles                     (or on a finished default run: hydra.run.dir=<the run>)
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
    reach_among_blocks_practice:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: practice, trials: 40, n_blocks: 3, target: green}
    learn_obstacles:
      type: learn_obstacles
      params: {from_stage: reach_among_blocks_practice}
    reach_avoiding_learned:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: eval, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
    grasp_among_blocks:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green}
    grasp_avoiding_blocks:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true, obstacles_from: ""}
    grasp_avoiding_learned:
      type: trials
      params: {skill: grasp, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
    speed_sweep_among_blocks:
      type: sweep
      params: {choice: pace, selection: nearest, jacobian: true, push: true, placements: practice2, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true, values: [1.0, 0.7, 0.4]}
    reach_avoiding_learned_paced:
      type: trials
      params: {skill: reach, selection: nearest, jacobian: true, push: true, placements: eval, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
