# Three upright blocks (4 x 4 x 10 cm), one the table's colour, one the robot's red, one dark grey as
# its wrist: colour cannot find them (perception=pointcloud does).
blocks:
  - {name: tablecolour, size: [0.04, 0.04, 0.10], rgb: [0.62, 0.55, 0.45]}
  - {name: robotred, size: [0.04, 0.04, 0.10], rgb: [0.62, 0.08, 0.08]}
  - {name: darkgrey, size: [0.04, 0.04, 0.10], rgb: [0.25, 0.25, 0.27]}
min_separation: 0.12
placement_margin_px: 4
