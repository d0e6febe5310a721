# --params-file for test_names.py: the node runs as /sim/fluid.
/**:
  ros__parameters:
    frame_id: map
    publish_rate: 20.0
    robot_radius: 0.3   # another node's key in a shared file: warned about and ignored
/sim/fluid:
  ros__parameters:
    viscosity: 0.002
    cloud_fields: [x, y, z, pressure]
sph_fluid:            # the default name: a renamed node must not take this
  ros__parameters:
    viscosity: 0.5
other_node:
  ros__parameters:
    publish_rate: 5.0
