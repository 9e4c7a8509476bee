# The real Baxter (example-robot-data URDF and meshes) in SAPIEN 3; parameters: BaxterParams.
name: baxter
params:
  mesh_ratio: 0.1
  stiffness: 1000.0
  damping: 100.0
  reflex_stops_arm: true
  free_motion: true  # segments that can touch nothing are driven kinematically; false: all simulated
