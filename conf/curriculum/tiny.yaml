# Every reach stage with a handful of trials: for the resume and determinism tests.
stages:
  babble:
    type: babble
    params: {nodes: 120, sigma_fraction: 0.1, densify_factor: 1.5}
  observe_bumps:
    type: observe_bumps
    params: {min_rare: 3, max_trials: 6, min_trials: 6, n_blocks: 3}
  focused_babble:
    type: babble
    params: {seeding: focused, nodes: 60, densify_factor: 1.5}
  measure_jacobians:
    type: babble
    params: {seeding: jacobians, delta: 0.03}
  reach_random:
    type: trials
    params: {skill: reach, selection: random, trials: 3}
  learn_intersection:
    type: learn_intersection
    params: {min_trials: 1}
  reach_candidates:
    type: trials
    params: {skill: reach, selection: candidates, trials: 4}
  learn_nearest:
    type: learn_nearest
    params: {min_trials: 1}
  reach_jacobian:
    type: trials
    params: {skill: reach, selection: nearest, jacobian: true, trials: 3}
  push_sweep:
    type: sweep
    params: {choice: push, trials: 2, values: [0.0, 0.5]}
  palmar_monitoring:
    type: palmar_monitoring
  aperture_sweep:
    type: sweep
    params: {choice: aperture, values: [0.5, 1.0], trials: 2}
  learn_cosine:
    type: learn_cosine
    params: {from_stages: [reach_candidates, reach_jacobian, aperture_sweep], min_trials: 1}
  grasp_cosine:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, trials: 3}
  compare_approaches:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 2, min_trials: 1, learned_trials_from: grasp_cosine}
  approach_babble:
    type: babble
    params: {seeding: approach, nodes: 20, tolerance: 1.0, steer_px: 8.0, sigma_fraction: 0.02, densify_factor: 1.5}
  compare_tie_breaks:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 2, tie_breaks: [longest_g]}
  wrist_search:
    type: sweep
    params: {choice: wrist, values: 3, examples_from: bumps}
  fine_tune:
    type: sweep
    params: {choice: fine_tune, from_stages: [grasp_cosine], wrist: true, trials: 2, offsets_v: [-0.25], offsets_u: [], offsets_d: []}
  grasp_test:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 2}
