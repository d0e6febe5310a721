# A box held fixed under water: the fluid's force on it is published on
# fluid/bodies/box/wrench (about rho g V = 3.77 N upwards at rest).
# A 0.2 m tank, the box 8 x 8 x 6 cm at mid depth; the fluid fills the rest in five blocks.
name: buoyancy
domain:
  min: [0.0, 0.0, 0.0]
  max: [0.2, 0.2, 0.25]
params:
  particle_spacing: 0.01
  solver: dfsph
fluid_blocks:
  - {min: [0.0, 0.0, 0.0], max: [0.2, 0.2, 0.06]}    # under the box
  - {min: [0.0, 0.0, 0.12], max: [0.2, 0.2, 0.2]}    # over it
  - {min: [0.0, 0.0, 0.06], max: [0.06, 0.2, 0.12]}  # beside it: -x
  - {min: [0.14, 0.0, 0.06], max: [0.2, 0.2, 0.12]}  # +x
  - {min: [0.06, 0.0, 0.06], max: [0.14, 0.06, 0.12]}  # -y
  - {min: [0.06, 0.14, 0.06], max: [0.14, 0.2, 0.12]}  # +y
obstacles:
  - {type: box, name: box, min: [0.06, 0.06, 0.06], max: [0.14, 0.14, 0.12]}
