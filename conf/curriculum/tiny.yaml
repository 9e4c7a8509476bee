# Every reach stage with a handful of trials: for the resume and determinism tests.
stages:
  - name: babble
    type: babble
    params: {nodes: 120, sigma_fraction: 0.1}
  - name: observe_bumps
    type: observe_bumps
    params: {min_rare: 3, max_trials: 6, min_trials: 6, n_blocks: 3}
  - name: reach_random
    type: reach
    params: {selection: random, trials: 3}
  - name: learn_intersection
    type: learn_intersection
    params: {from_stage: observe_bumps, min_trials: 1}
  - name: reach_candidates
    type: reach
    params: {selection: candidates, trials: 4, intersection_from: learn_intersection}
  - name: learn_nearest
    type: learn_nearest
    params: {from_stage: reach_candidates, min_trials: 1}
  - name: reach_jacobian
    type: reach
    params: {selection: nearest, jacobian: true, trials: 3, intersection_from: learn_intersection, selection_from: learn_nearest}
