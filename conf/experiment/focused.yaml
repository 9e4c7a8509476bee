# @package _global_
# The default protocol with one stage more, beyond the paper: after observe_bumps the agent
# babbles as many nodes again, in smaller steps, from the nodes whose palm is seen where blocks
# appeared (docs/results.md: "What limits reaching and grasping here"); the grasp stages on
# compare_approaches' learned approach (no tie-break comparison).
#   pps-run experiment=focused
curriculum:
  stages:
    focused_babble:
      type: focused_babble
      params: {nodes: 3000, sigma_fraction: 0.05}
    approach_babble: {params: {graph_from: [babble, focused_babble]}}
    wrist_search: {params: {from_stage: compare_approaches, approach_from: compare_approaches}}
    grasp_wrist: {params: {approach_from: compare_approaches}}
    fine_tune: {params: {approach_from: compare_approaches}}
    grasp_test: {params: {approach_from: compare_approaches}}
  order: [babble, observe_bumps, focused_babble, reach_random, learn_intersection, reach_candidates, learn_nearest, reach_nearest, reach_jacobian, push_sweep, reach_test, reach_methods, palmar_monitoring, aperture_sweep, learn_cosine, grasp_cosine, compare_approaches, approach_babble, wrist_search, grasp_wrist, fine_tune, grasp_test, grasp_methods]
