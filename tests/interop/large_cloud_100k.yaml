# test_large_cloud.py: a resting tank of exactly 100 000 particles (100 x 40 x 25 at 5 mm).
name: large_cloud_100k
domain:
  min: [0.0, 0.0, 0.0]
  max: [0.5, 0.2, 0.3]
params:
  particle_spacing: 0.005
  solver: wcsph
fluid_blocks:
  - {min: [0.0, 0.0, 0.0], max: [0.5, 0.2, 0.125]}
