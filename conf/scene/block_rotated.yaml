# The 4 x 4 x 10 cm green block upright, turned 30 degrees about the vertical (generalisation,
# issue 21; the training blocks all stand square to the table).
blocks:
  - {name: green, size: [0.04, 0.04, 0.10], rgb: [0.10, 0.70, 0.20], yaw_deg: 30.0}
min_separation: 0.12
placement_margin_px: 4
