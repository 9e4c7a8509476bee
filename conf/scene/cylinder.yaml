# One green upright cylinder, 4 cm across and 10 cm tall (generalisation, issue 21).
blocks:
  - {name: green, shape: cylinder, size: [0.04, 0.04, 0.10], rgb: [0.10, 0.70, 0.20]}
min_separation: 0.12
placement_margin_px: 4
