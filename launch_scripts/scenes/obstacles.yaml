# A dam break against obstacles: a box (a step on the floor) and a sphere in the flow.
name: obstacles
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.0, 0.3, 0.6]
params:
  particle_spacing: 0.01
  solver: dfsph
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.25, 0.3, 0.4]
obstacles:
  - !box {min: [0.55, 0.0, 0.0], max: [0.65, 0.3, 0.08]}
  - !sphere {center: [0.8, 0.15, 0.12], radius: 0.07}
