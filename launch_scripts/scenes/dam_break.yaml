# The embedded default scene: a 3D dam break in a closed tank.
# A water column 0.25 m x 0.2 m x 0.5 m (25 000 particles at dp = 1 cm) collapses along +x.
name: dam_break
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.0, 0.2, 0.6]
params:
  particle_spacing: 0.01
  solver: dfsph
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.25, 0.2, 0.5]
    velocity: [0.0, 0.0, 0.0]
