# @package _global_
# The default protocol with the local Jacobians measured where blocks appear (beyond the paper),
# and the grasp stages on compare_approaches' learned approach (no tie-break comparison).
#   pps-run experiment=measured
curriculum:
  stages:
    measure_jacobians:
      type: measure_jacobians
      params: {delta: 0.03}
    wrist_search: {params: {from_stage: compare_approaches, approach_from: compare_approaches}}
    grasp_wrist: {params: {approach_from: compare_approaches}}
    fine_tune: {params: {approach_from: compare_approaches}}
    grasp_test: {params: {approach_from: compare_approaches}}
  order: [babble, observe_bumps, measure_jacobians, reach_random, learn_intersection, reach_candidates, learn_nearest, reach_nearest, reach_jacobian, push_sweep, reach_test, reach_methods, palmar_monitoring, aperture_sweep, learn_cosine, grasp_cosine, compare_approaches, approach_babble, wrist_search, grasp_wrist, fine_tune, grasp_test, grasp_methods]
