# The default protocol (default.yaml) small enough for a smoke run: the same stages, each with a
# handful of trials (a few minutes on two cores).
defaults:
  - default
  - _self_

stages:
  babble: {params: {nodes: 300, densify_factor: 1.5}}
  observe_bumps: {params: {min_rare: 5, max_trials: 8}}
  reach_random: {params: {trials: 6}}
  reach_candidates: {params: {trials: 6}}
  reach_nearest: {params: {trials: 6}}
  reach_jacobian: {params: {trials: 6}}
  push_sweep: {params: {trials: 6}}
  reach_test: {params: {trials: 6}}
  aperture_sweep: {params: {values: [0.0, 0.5, 1.0], trials: 6}}
  grasp_cosine: {params: {trials: 6}}
  compare_approaches: {params: {trials: 6}}
  approach_babble: {params: {nodes: 100, densify_factor: 1.5}}
  compare_tie_breaks: {params: {trials: 6}}
  wrist_search: {params: {values: 3}}
  grasp_wrist: {params: {trials: 6}}
  fine_tune: {params: {trials: 6}}
  grasp_test: {params: {trials: 6}}
  grasp_eval: {params: {trials: 12}}
  grasp_practice: {params: {trials: 6}}
  wrist_practice: {params: {trials: 6, values: 3}}
  grasp_practice2: {params: {trials: 6}}
  wrist_practice2: {params: {trials: 6, values: 3}}
  grasp_practice3: {params: {trials: 6}}
  wrist_practice3: {params: {trials: 6, values: 3}}
  grasp_practice4: {params: {trials: 6}}
  wrist_practice4: {params: {trials: 6, values: 3}}
  grasp_practice5: {params: {trials: 6}}
  wrist_practice5: {params: {trials: 6, values: 3}}
  grasp_practice6: {params: {trials: 6}}
  wrist_practice6: {params: {trials: 6, values: 3}}
  grasp_practice7: {params: {trials: 6}}
  wrist_practice7: {params: {trials: 6, values: 3}}
  grasp_practice8: {params: {trials: 6}}
  wrist_practice8: {params: {trials: 6, values: 3}}
  grasp_train_check: {params: {trials: 6}}
  wrist_train: {params: {trials: 6, values: 3}}
  grasp_train_practised: {params: {trials: 6}}
  grasp_test_practised: {params: {trials: 6}}
  grasp_eval_practised: {params: {trials: 12}}
