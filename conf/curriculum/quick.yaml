# The same stages as paper.yaml, small enough for tests and smoke runs.
stages:
  - name: babble
    type: babble
    params: {nodes: 300, sigma_fraction: 0.1}
  - name: observe_bumps
    type: observe_bumps
    params: {min_rare: 5, max_trials: 8, n_blocks: 3}
  - name: reach_random
    type: reach
    params: {selection: random, trials: 8}
  - name: learn_intersection
    type: learn_intersection
    params: {from_stage: observe_bumps}
  - name: reach_candidates
    type: reach
    params: {selection: candidates, trials: 8, intersection_from: learn_intersection}
  - name: learn_nearest
    type: learn_nearest
    params: {from_stage: reach_candidates}
  - name: reach_nearest
    type: reach
    params: {selection: nearest, trials: 8, intersection_from: learn_intersection, selection_from: learn_nearest}
  - name: reach_jacobian
    type: reach
    params: {selection: nearest, jacobian: true, trials: 8, intersection_from: learn_intersection, selection_from: learn_nearest}
  - name: reach_test
    type: reach
    params: {selection: nearest, jacobian: true, trials: 8, placements: test, intersection_from: learn_intersection, selection_from: learn_nearest}
  - name: reach_methods
    type: compare
    params:
      rows:
        - {stage: reach_random, label: "(1) random node", paper: 0.2}
        - {stage: reach_candidates, label: "(2) random candidate", paper: 0.525}
        - {stage: reach_nearest, label: "(3) nearest candidate", paper: 0.775}
        - {stage: reach_jacobian, label: "(4) local Jacobian", paper: 1.0}
        - {stage: reach_test, label: "(4) on test placements", paper: null}
