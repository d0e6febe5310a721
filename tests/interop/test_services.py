"""std_srvs/Trigger <node>/reset and std_srvs/SetBool <node>/pause served by the Rust node;
plus the node's name/namespace in the ROS graph (from --ros-args -r __node:= -r __ns:=)."""
import time

from sensor_msgs.msg import PointCloud2
from std_srvs.srv import SetBool, Trigger

from common import NODE, call, check, finish, spin_for, spin_until, start, wait_service

node = start("service_check")
clouds = []
node.create_subscription(PointCloud2, f"{NODE}/particles", lambda m: clouds.append(time.monotonic()), 10)
reset = node.create_client(Trigger, f"{NODE}/reset")
pause = node.create_client(SetBool, f"{NODE}/pause")
check(wait_service(node, reset) and wait_service(node, pause), "reset and pause services found")

ns, base = NODE.rsplit("/", 1)
check(spin_until(node, lambda: (base, ns) in node.get_node_names_and_namespaces(), timeout=10),
      f"node graph has {base!r} in {ns!r} ({node.get_node_names_and_namespaces()})")
types = dict(node.get_service_names_and_types())
check(types.get(f"{NODE}/reset") == ["std_srvs/srv/Trigger"] and
      types.get(f"{NODE}/set_parameters") == ["rcl_interfaces/srv/SetParameters"],
      "service types in the graph")

check(spin_until(node, lambda: len(clouds) >= 3), "clouds flowing")
infos = node.get_publishers_info_by_topic(f"{NODE}/particles")
check(len(infos) == 1 and infos[0].node_name == base and infos[0].node_namespace == ns,
      f"publisher of particles attributed to the node ({[(i.node_name, i.node_namespace) for i in infos]})")
if infos:
    print(f"INFO type hash seen by rclpy: {infos[0].topic_type_hash} (ros2-client sends none)")
r = call(node, pause.call_async(SetBool.Request(data=True)))
check(r is not None and r.success and r.message == "paused", f"pause(true) -> {r and r.message!r}")
spin_for(node, 0.3)
n0 = len(clouds)
spin_for(node, 1.0)
check(len(clouds) == n0, f"no clouds while paused ({len(clouds) - n0})")
r = call(node, pause.call_async(SetBool.Request(data=True)))
check(r is not None and r.success and r.message == "already paused", "pause(true) again")
r = call(node, pause.call_async(SetBool.Request(data=False)))
check(r is not None and r.success and r.message == "resumed", "pause(false)")
check(spin_until(node, lambda: len(clouds) >= n0 + 3, timeout=3), "clouds resume")

r = call(node, reset.call_async(Trigger.Request()))
check(r is not None and r.success and r.message.startswith("reset after "), f"reset -> {r and r.message!r}")
for _ in range(3):  # repeated calls on one client
    r = call(node, reset.call_async(Trigger.Request()))
check(r is not None and r.success, "reset answers repeatedly")
node.destroy_node()
finish()
