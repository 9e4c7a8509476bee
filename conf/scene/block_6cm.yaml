# One green block 0.06 x 0.06 x 0.10 m (generalisation: grasp_objects, issue 21).
blocks:
  - {name: green, size: [0.06,0.06,0.10], rgb: [0.10, 0.70, 0.20]}
min_separation: 0.12
placement_margin_px: 4
