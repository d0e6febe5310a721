# A dam break against a box and a sphere.
name: obstacles
domain:
  min: [0.0, 0.0, 0.0]
  max: [1.0, 0.3, 0.5]
params:
  particle_spacing: 0.0125
  solver: dfsph
fluid_blocks:
  - min: [0.0, 0.0, 0.0]
    max: [0.3, 0.3, 0.4]
obstacles:
  - {type: box, min: [0.55, 0.0, 0.0], max: [0.65, 0.12, 0.1]}
  - {type: sphere, center: [0.6, 0.2, 0.12], radius: 0.06}
