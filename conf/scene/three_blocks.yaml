# Three upright blocks (4 x 4 x 10 cm) in colours distinct from the robot, table and marker.
blocks:
  - {name: green, size: [0.04, 0.04, 0.10], rgb: [0.10, 0.70, 0.20]}
  - {name: cyan, size: [0.04, 0.04, 0.10], rgb: [0.10, 0.75, 0.80]}
  - {name: purple, size: [0.04, 0.04, 0.10], rgb: [0.60, 0.20, 0.80]}
min_separation: 0.12
placement_margin_px: 4
