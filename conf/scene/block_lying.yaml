# The 4 x 4 x 10 cm green block lying on its side, its long axis along the table's x
# (generalisation, issue 21).
blocks:
  - {name: green, size: [0.10, 0.04, 0.04], rgb: [0.10, 0.70, 0.20]}
min_separation: 0.12
placement_margin_px: 4
