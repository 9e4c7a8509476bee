# One 4 x 4 x 10 cm block of the table's colour (generalisation with perception=pointcloud,
# issue 21: colour cannot find it).
blocks:
  - {name: tablecolour, size: [0.04, 0.04, 0.10], rgb: [0.62, 0.55, 0.45]}
min_separation: 0.12
placement_margin_px: 4
