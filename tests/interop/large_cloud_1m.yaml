# test_large_cloud.py with LARGE_POINTS=1000000: a resting tank of exactly 1 000 000 particles
# (200 x 100 x 50 at 2.5 mm).
name: large_cloud_1m
domain:
  min: [0.0, 0.0, 0.0]
  max: [0.5, 0.25, 0.3]
params:
  particle_spacing: 0.0025
  solver: wcsph
fluid_blocks:
  - {min: [0.0, 0.0, 0.0], max: [0.5, 0.25, 0.125]}
