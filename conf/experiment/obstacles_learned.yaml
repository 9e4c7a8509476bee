# @package _global_
# Reaching and grasping among obstacles with a learned rule of what to keep off (issue 21, beyond
# the paper): experiment=obstacles, then 40 reaches among three blocks on fresh "practice"
# placements planned as before, learn_obstacles on their records (which intersections of a motion
# with an obstacle the agent saw bump it), the avoiding reach with that rule, and the learned grasp
# among the blocks: as before, avoiding by the default rule (mask and depth), and by the learned one.
# Every evaluation is on the same 40 unseen (eval) three-block placements.  On a finished default run:
#   pps-run experiment=obstacles_learned hydra.run.dir=<the run>
defaults:
  - obstacles
curriculum:
  stages:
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
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green}
    grasp_avoiding_blocks:
      type: trials
      params: {skill: grasp, obstacles_from: "", approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
    grasp_avoiding_learned:
      type: trials
      params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 40, n_blocks: 3, target: green, avoid_obstacles: true}
