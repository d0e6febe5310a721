"""/rosout from the Rust node: rcl_interfaces/Log with rcl's logger name (ns.node), levels,
source file; --log-level filtering (node started with the default, info)."""
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool

from common import NODE, call, check, finish, spin_for, spin_until, start, wait_service

node = start("rosout_check")
logs = []
node.create_subscription(Log, "/rosout", logs.append,
                         QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL))
pause = node.create_client(SetBool, f"{NODE}/pause")
check(wait_service(node, pause), "pause service found")
logger = NODE.strip("/").replace("/", ".")
ours = lambda: [m for m in logs if m.name == logger]  # noqa: E731
check(spin_until(node, lambda: ours(), timeout=10), f"a Log from {logger!r} (transient-local start-up line)")
call(node, pause.call_async(SetBool.Request(data=True)))
check(spin_until(node, lambda: any("pause = true" in m.msg for m in ours()), timeout=5), "log line for pause")
m = [m for m in ours() if "pause = true" in m.msg][-1]
check(m.level == Log.INFO, f"level INFO ({m.level})")
check(m.file.endswith(".rs") and m.line > 0, f"source location ({m.file}:{m.line})")
check(m.stamp.sec > 0, "stamped")
spin_for(node, 0.5)
check(not any(x.level == Log.DEBUG for x in ours()), "no DEBUG lines at the default level")
node.destroy_node()
finish()
