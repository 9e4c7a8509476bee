# The same stages as default.yaml, small enough for a smoke run (about a minute on two cores).
stages:
  babble:
    type: babble
    params: {nodes: 300, sigma_fraction: 0.1, densify_factor: 1.5}
  observe_bumps:
    type: observe_bumps
    params: {min_rare: 5, max_trials: 8, n_blocks: 3}
  reach_random:
    type: trials
    params: {skill: reach, selection: random, trials: 6}
  learn_intersection:
    type: learn_intersection
  reach_candidates:
    type: trials
    params: {skill: reach, selection: candidates, trials: 6}
  learn_nearest:
    type: learn_nearest
  reach_nearest:
    type: trials
    params: {skill: reach, selection: nearest, trials: 6}
  reach_jacobian:
    type: trials
    params: {skill: reach, selection: nearest, jacobian: true, trials: 6}
  push_sweep:
    type: sweep
    params: {choice: push, trials: 6}
  reach_test:
    type: trials
    params: {skill: reach, selection: nearest, jacobian: true, trials: 6, placements: test, push: true}
  reach_methods:
    type: compare
    params:
      rows:
        - {stage: reach_random, label: "(1) random node", paper: 0.2}
        - {stage: reach_candidates, label: "(2) random candidate", paper: 0.525}
        - {stage: reach_nearest, label: "(3) nearest candidate", paper: 0.775}
        - {stage: reach_jacobian, label: "(4) local Jacobian", paper: 1.0}
        - {stage: push_sweep, label: "(5) + push-through (beyond the paper)", paper: null}
        - {stage: reach_test, label: "(5) on test placements", paper: null}
  palmar_monitoring:
    type: palmar_monitoring
  aperture_sweep:
    type: sweep
    params: {choice: aperture, values: [0.0, 0.5, 1.0], trials: 6}
  learn_cosine:
    type: learn_cosine
  grasp_cosine:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, trials: 6}
  compare_approaches:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 6, learned_trials_from: grasp_cosine}
  approach_babble:
    type: babble
    params: {seeding: approach, nodes: 100, sigma_fraction: 0.02, tolerance: 0.25, steer_px: 8.0, densify_factor: 1.5}
  compare_tie_breaks:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 6, tie_breaks: [longest_g]}
  wrist_search:
    type: sweep
    params: {choice: wrist, values: 3, examples_from: bumps}
  grasp_wrist:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, trials: 6}
  fine_tune:
    type: sweep
    params: {choice: fine_tune, wrist: true, trials: 6}
  grasp_test:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 6}
  grasp_eval:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 12}
  grasp_methods:
    type: compare
    params:
      columns: [grasp, palmar_bump, true_grasp]
      labels: [grasp (agent), Palmar bump without grasp, held (ground truth)]
      title: Grasp reliability by method
      rows:
        - {stage: reach_jacobian, label: "final reach", paper: 0.125}
        - {stage: grasp_cosine, label: "cosine approach", paper: 0.35}
        - {stage: grasp_wrist, label: "+ wrist", paper: 0.5}
        - {stage: fine_tune, label: "fine-tuned", paper: 0.725}
        - {stage: grasp_test, label: "fine-tuned, test", paper: 0.475}
        - {stage: grasp_eval, label: "fine-tuned, eval (beyond the paper)", paper: null}
