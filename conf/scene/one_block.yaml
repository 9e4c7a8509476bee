# A single target block, as in the reach and grasp trials.
blocks:
  - {name: green, size: [0.04, 0.04, 0.10], rgb: [0.10, 0.70, 0.20]}
min_separation: 0.12
placement_margin_px: 4
