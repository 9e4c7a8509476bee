# The default protocol: the paper's (paper.yaml) and, beyond the paper, push_sweep (the reach's
# push-through), reach_test, compare_approaches, approach_babble and compare_tie_breaks (the
# learned approach), with the wrist sweeps on the kept approach's trials, and grasp_eval (the
# frozen grasp on 120 more unseen placements: with grasp_test, the unseen figure over 160 trials
# that pps-seeds pools); then up to eight rounds of practice on fresh placements (a grasp, then the
# wrist sweep of its failures; the agent stops when three rounds in a row grasp no more often than
# its best), the frozen grasp once more on the training placements with the wrist sweep of what it
# missed there (grasp_train_check, wrist_train), and the practised grasp, frozen, on the training,
# test and eval placements.  Stages by name, run in the order written; each: a registered type,
# its params, and the paper's figures where it has them.
stages:
  babble:
    type: babble
    params: {nodes: 3000, sigma_fraction: 0.1}
    paper: {nodes: 3000, chain_edges: 2999}
  observe_bumps:
    type: observe_bumps
    params: {min_rare: 20, max_trials: 1000, n_blocks: 3}
    paper: {trajectories: 102, iou_values: 306, rare_cluster: 21}
  reach_random:
    type: trials
    params: {skill: reach, selection: random, trials: 40}
    paper: {reliability_final: 0.2, reliability_true: null}
  learn_intersection:
    type: learn_intersection
    paper: {feature: p_f, best_group: mask and depth, best_p: 0.64}
  reach_candidates:
    type: trials
    params: {skill: reach, selection: candidates, trials: 40}
    paper: {reliability_final: 0.525, reliability_true: null}
  learn_nearest:
    type: learn_nearest
    paper: {feature: f_c}
  reach_nearest:
    type: trials
    params: {skill: reach, selection: nearest, trials: 40}
    paper: {reliability_final: 0.775, reliability_true: null}
  reach_jacobian:
    type: trials
    params: {skill: reach, selection: nearest, jacobian: true, trials: 40}
    paper: {reliability_final: 1.0, reliability_true: null}
  push_sweep:
    type: sweep
    params: {choice: push, trials: 40}
    paper: {reliability_final: null, reliability_true: null}
  reach_test:
    type: trials
    params: {skill: reach, selection: nearest, jacobian: true, trials: 40, placements: test, push: true}
    paper: {reliability_final: null, reliability_true: null}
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
    paper: {palmar_bumps_total: 12, grasp: 5}
  aperture_sweep:
    type: sweep
    params: {choice: aperture, values: [0.0, 0.25, 0.5, 0.75, 1.0], trials: 40}
    paper: {aperture: 1.0}
  learn_cosine:
    type: learn_cosine
    paper: {rule_gf_o: 0.0, rule_gf_mpf: 1.0, preshape_length: 21}
  grasp_cosine:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, trials: 40}
    paper: {grasp: 14, grasp_rate: 0.35, true_grasp_rate: null}
  compare_approaches:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 40, learned_trials_from: grasp_cosine}
  approach_babble:
    type: babble
    params: {seeding: approach, nodes: 1000, sigma_fraction: 0.02, tolerance: 0.25, steer_px: 8.0}
  compare_tie_breaks:
    type: sweep
    params: {choice: approach, approach: cosine, preshape: true, trials: 40, tie_breaks: [longest_g]}
  wrist_search:
    type: sweep
    params: {choice: wrist, values: 17, examples_from: bumps, refine: true}
  grasp_wrist:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, trials: 40}
    paper: {grasp: 20, grasp_rate: 0.5, true_grasp_rate: null}
  fine_tune:
    type: sweep
    params: {choice: fine_tune, wrist: true, trials: 40}
    paper: {grasp: 29, grasp_rate: 0.725, true_grasp_rate: null, final_motion_limit: 21, target_offset: [0.125, -0.25, -0.125]}
  grasp_test:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: test, keep_learning: false, trials: 40}
    paper: {grasp: 19, grasp_rate: 0.475, true_grasp_rate: null}
  grasp_eval:
    type: trials
    params: {skill: grasp, approach: cosine, preshape: true, wrist: true, offset: true, placements: eval, keep_learning: false, trials: 120}
  grasp_practice:
    type: trials
    round: 1
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice, trials: 80, share_examples: true}
  wrist_practice:
    type: sweep
    round: 1
    params: {choice: wrist, near_examples: true, placements: practice, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice2:
    type: trials
    round: 2
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice2, trials: 80, share_examples: true}
  wrist_practice2:
    type: sweep
    round: 2
    params: {choice: wrist, near_examples: true, placements: practice2, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice3:
    type: trials
    round: 3
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice3, trials: 80, share_examples: true}
  wrist_practice3:
    type: sweep
    round: 3
    params: {choice: wrist, near_examples: true, placements: practice3, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice4:
    type: trials
    round: 4
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice4, trials: 80, share_examples: true}
  wrist_practice4:
    type: sweep
    round: 4
    params: {choice: wrist, near_examples: true, placements: practice4, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice5:
    type: trials
    round: 5
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice5, trials: 80, share_examples: true}
  wrist_practice5:
    type: sweep
    round: 5
    params: {choice: wrist, near_examples: true, placements: practice5, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice6:
    type: trials
    round: 6
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice6, trials: 80, share_examples: true}
  wrist_practice6:
    type: sweep
    round: 6
    params: {choice: wrist, near_examples: true, placements: practice6, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice7:
    type: trials
    round: 7
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice7, trials: 80, share_examples: true}
  wrist_practice7:
    type: sweep
    round: 7
    params: {choice: wrist, near_examples: true, placements: practice7, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_practice8:
    type: trials
    round: 8
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: practice8, trials: 80, share_examples: true}
  wrist_practice8:
    type: sweep
    round: 8
    params: {choice: wrist, near_examples: true, placements: practice8, trials: 80, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_train_check:
    type: trials
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: train, keep_learning: false, trials: 40}
  wrist_train:
    type: sweep
    params: {choice: wrist, near_examples: true, placements: train, trials: 40, values: 17, examples_from: failures, refine: true, fine_from: ""}
  grasp_train_practised:
    type: trials
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: train, keep_learning: false, trials: 40}
  grasp_test_practised:
    type: trials
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: test, keep_learning: false, trials: 40}
  grasp_eval_practised:
    type: trials
    params: {skill: grasp, wrist: true, offset: true, near_examples: true, placements: eval, keep_learning: false, trials: 120}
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
        - {stage: grasp_practice, label: "practice round 1 (beyond the paper)", paper: null}
        - {stage: grasp_practice2, label: "practice round 2", paper: null}
        - {stage: grasp_practice3, label: "practice round 3", paper: null}
        - {stage: grasp_practice4, label: "practice round 4", paper: null}
        - {stage: grasp_practice5, label: "practice round 5", paper: null}
        - {stage: grasp_practice6, label: "practice round 6", paper: null}
        - {stage: grasp_practice7, label: "practice round 7", paper: null}
        - {stage: grasp_practice8, label: "practice round 8", paper: null}
        - {stage: grasp_train_check, label: "practised, training, before its sweep", paper: null}
        - {stage: grasp_train_practised, label: "practised, training", paper: null}
        - {stage: grasp_test_practised, label: "practised, test", paper: null}
        - {stage: grasp_eval_practised, label: "practised, eval", paper: null}
