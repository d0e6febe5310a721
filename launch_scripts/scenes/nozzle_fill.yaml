# A nozzle filling a box, with a drain in the far corner.
# Emission: a 2 cm nozzle at 1.5 m/s pointing down-and-along +x; the drain removes what reaches it.
name: nozzle_fill
domain:
  min: [0.0, 0.0, 0.0]
  max: [0.6, 0.3, 0.4]
capacity: 60000
params:
  particle_spacing: 0.01
  solver: dfsph
emitters:
  - name: nozzle
    position: [0.08, 0.15, 0.32]
    direction: [1.0, 0.0, -1.0]
    radius: 0.02
    speed: 1.5
    start: 0.0
    enabled: true
sinks:
  - name: drain
    min: [0.52, 0.0, 0.0]
    max: [0.6, 0.08, 0.05]
    enabled: true
