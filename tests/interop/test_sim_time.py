"""use_sim_time with an external /clock (rosgraph_msgs/Clock from rclpy): after
`use_sim_time := true` at run time the node's stamps follow it (ros2-client 0.12.1's own sim time
subscribes /clock with the wrong type; the node keeps its own clock)."""
import time

from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

from common import NODE, call, check, finish, spin_for, spin_until, stamp_s, start

node = start("sim_time_check")
clouds = []
node.create_subscription(PointCloud2, "/fluid/particles", clouds.append, 10)
pc = AsyncParameterClient(node, NODE)
check(pc.wait_for_services(timeout_sec=20.0), "parameter services")
check(spin_until(node, lambda: len(clouds) >= 2), "clouds")
check(abs(stamp_s(clouds[-1].header) - time.time()) < 5, "wall-clock stamps before")
r = call(node, pc.set_parameters([Parameter("use_sim_time", value=True)]))
check(r is not None and r.results[0].successful, "use_sim_time := true accepted")
pub = node.create_publisher(Clock, "/clock", 10)
t_end = time.monotonic() + 3.0
while time.monotonic() < t_end:
    pub.publish(Clock(clock=Time(sec=4242, nanosec=0)))
    spin_for(node, 0.05)
clouds.clear()
spin_until(node, lambda: len(clouds) >= 2, timeout=5)
st = clouds[-1].header.stamp.sec if clouds else -1
check(st == 4242, f"cloud stamps follow the external /clock (sec={st})")
node.destroy_node()
finish()
