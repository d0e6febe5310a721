"""/clock driven by the node (started with --publish-clock): rosgraph_msgs/Clock reaches rclpy,
and under use_sim_time the cloud stamps are that sim time."""
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

from common import NODE, call, check, finish, spin_for, spin_until, start

node = start("clock_check")
clocks, clouds = [], []
node.create_subscription(Clock, "/clock", clocks.append, 10)
node.create_subscription(PointCloud2, f"{NODE}/particles", clouds.append, 10)
check(spin_until(node, lambda: len(clocks) >= 3), "rosgraph_msgs/Clock from the node on /clock")
if clocks:
    c = clocks[-1].clock
    check(c.sec < 100, f"clock is sim time since start ({c.sec}.{c.nanosec:09d})")

pc = AsyncParameterClient(node, NODE)
check(pc.wait_for_services(timeout_sec=10.0), "parameter services")
r = call(node, pc.set_parameters([Parameter("use_sim_time", value=True)]))
check(r is not None and r.results[0].successful, "use_sim_time := true accepted")
spin_for(node, 1.0)
clouds.clear()
spin_until(node, lambda: len(clouds) >= 3, timeout=5)
st = clouds[-1].header.stamp.sec if clouds else -1
check(0 <= st < 1000, f"stamps are the node's sim time under use_sim_time (sec={st})")
node.destroy_node()
finish()
