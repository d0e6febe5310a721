"""Parameter services served by the Rust node, driven by rclpy's AsyncParameterClient (what
`ros2 param` uses), plus /parameter_events. The harness starts the node with
`-p dfsph_max_iterations:=25 -p particle_spacing:=0.02 -p gravity:=[0,0,-9]`.
The served table is the core's fluid table (stand-in DemoFluid) + the node's own (TableStore)."""
import time

from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import PointCloud2

from common import NODE, call, check, finish, spin_for, spin_until, start

node = start("param_check")
client = AsyncParameterClient(node, NODE)
events = []
node.create_subscription(ParameterEvent, "/parameter_events", events.append, 100)
latched = []
node.create_subscription(ParameterEvent, "/parameter_events", latched.append,
                         QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
clouds = []
node.create_subscription(PointCloud2, f"{NODE}/particles", lambda m: clouds.append(time.monotonic()), 10)

check(client.wait_for_services(timeout_sec=15.0), f"six parameter services under {NODE}")

# start-up event: every parameter as new (kept for late joiners: transient-local, depth 1)
check(spin_until(node, lambda: any(e.node == NODE and e.new_parameters for e in latched), timeout=5),
      "late-joining transient-local subscriber gets the start-up event")
news = {p.name for e in latched if e.node == NODE for p in e.new_parameters}
check("publish_rate" in news and "use_sim_time" in news and len(news) == 12, f"start-up event lists all 12 ({len(news)})")

# list ------------------------------------------------------------------------------------------
res = call(node, client.list_parameters())
names = list(res.result.names) if res else []
want = {"solver", "particle_spacing", "viscosity", "gravity", "dt_min", "dt_max", "dfsph_max_iterations",
        "publish_rate", "cloud_fields", "frame_id", "limits.max_cloud_bytes", "use_sim_time"}
check(set(names) == want, f"list_parameters names ({sorted(names)})")
check(res is not None and list(res.result.prefixes) == ["limits"], "list prefixes")
res = call(node, client.list_parameters(prefixes=["limits"], depth=0))
check(res is not None and list(res.result.names) == ["limits.max_cloud_bytes"], "list with prefix")

# get / types ------------------------------------------------------------------------------------
def get(*names):
    r = call(node, client.get_parameters(list(names)))
    return [Parameter.from_parameter_msg(_msg(n, v)).value for n, v in zip(names, r.values)] if r else None


def _msg(name, value):
    from rcl_interfaces.msg import Parameter as PMsg
    return PMsg(name=name, value=value)


vals = get("publish_rate", "dfsph_max_iterations", "particle_spacing", "gravity", "cloud_fields", "use_sim_time")
check(vals is not None and vals[0] == 10.0, f"get publish_rate 10.0 ({vals and vals[0]})")
check(vals is not None and vals[1] == 25 and vals[2] == 0.02,
      f"-p overrides applied, incl. start-up-only particle_spacing ({vals and vals[1:3]})")
check(vals is not None and list(vals[3]) == [0.0, 0.0, -9.0], f"-p int array -> double array ({vals and vals[3]})")
check(vals is not None and list(vals[4]) == ["x", "y", "z", "density"] and vals[5] is False, "string array, bool")
r = call(node, client.get_parameter_types(["publish_rate", "dfsph_max_iterations", "cloud_fields", "nope"]))
check(r is not None and list(r.types) == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER,
                                          ParameterType.PARAMETER_STRING_ARRAY, ParameterType.PARAMETER_NOT_SET],
      f"get_parameter_types ({r and list(r.types)})")

# describe ---------------------------------------------------------------------------------------
r = call(node, client.describe_parameters(["publish_rate", "dfsph_max_iterations", "particle_spacing", "cloud_fields"]))
d = r.descriptors if r else []
check(len(d) == 4, "describe returns 4 descriptors")
if len(d) == 4:
    fr = d[0].floating_point_range
    check(d[0].type == ParameterType.PARAMETER_DOUBLE and len(fr) == 1 and fr[0].from_value == 0.1
          and fr[0].to_value == 120.0, "publish_rate floating_point_range [0.1, 120]")
    check("[Hz]" in d[0].description and "PointCloud2" in d[0].description, f"description ({d[0].description})")
    check("default: 10.0" in d[0].additional_constraints, f"default in constraints ({d[0].additional_constraints})")
    ir = d[1].integer_range
    check(len(ir) == 1 and (ir[0].from_value, ir[0].to_value) == (1, 1000), "dfsph_max_iterations integer_range [1, 1000]")
    check(d[2].read_only and not d[0].read_only, "read_only = !runtime (particle_spacing)")
    check("[m]" in d[2].description, f"unit in description ({d[2].description})")
    check("one of" in d[3].additional_constraints, f"choices in additional_constraints ({d[3].additional_constraints})")

# set: accepted, event, rate change ------------------------------------------------------------
spin_until(node, lambda: len(clouds) >= 3)
events.clear()
r = call(node, client.set_parameters([Parameter("publish_rate", value=20.0)]))
check(r is not None and r.results[0].successful, "set publish_rate 20.0 accepted")
check(get("publish_rate") == [20.0], "publish_rate now 20.0")


def changed(name):
    return [p for e in events if e.node == NODE for p in e.changed_parameters if p.name == name]


check(spin_until(node, lambda: changed("publish_rate"), timeout=5), "ParameterEvent for publish_rate")
if changed("publish_rate"):
    check(changed("publish_rate")[-1].value.double_value == 20.0, "event carries the new value")
spin_for(node, 0.5)
n0 = len(clouds)
t0 = time.monotonic()
spin_for(node, 3.0)
rate = (len(clouds) - n0) / (time.monotonic() - t0)
check(16.0 <= rate <= 24.0, f"cloud rate follows publish_rate (got {rate:.1f} Hz)")

# set: rejected, with reasons, state unchanged ----------------------------------------------
cases = [
    (Parameter("publish_rate", value=1000.0), "out of range"),
    (Parameter("publish_rate", value="fast"), "got string"),
    (Parameter("particle_spacing", value=0.05), "read-only while running"),
    (Parameter("no_such_param", value=1), "not declared"),
    (Parameter("cloud_fields", value=["x", "w"]), "not one of"),
    (Parameter("dt_min", value=0.01), "larger than dt_max"),
    (Parameter("dfsph_max_iterations", value=2.5), "has type integer, got double"),
]
r = call(node, client.set_parameters([p for p, _ in cases]))
for (p, want_reason), res in zip(cases, r.results if r else []):
    check(not res.successful and want_reason in res.reason, f"reject {p.name}={p.value!r}: {res.reason!r}")
check(get("publish_rate", "particle_spacing", "dt_min", "dfsph_max_iterations") == [20.0, 0.02, 1e-6, 25],
      "rejected sets changed nothing")

# integer for a double ----------------------------------------------------------------------
r = call(node, client.set_parameters([Parameter("publish_rate", Parameter.Type.INTEGER, 15)]))
check(r is not None and r.results[0].successful, "integer 15 accepted for double publish_rate")
g = call(node, client.get_parameters(["publish_rate"]))
check(g is not None and g.values[0].type == ParameterType.PARAMETER_DOUBLE and g.values[0].double_value == 15.0,
      "stored as double 15.0")

# atomically ----------------------------------------------------------------------------------
events.clear()
r = call(node, client.set_parameters_atomically([Parameter("dt_min", value=0.01),
                                                 Parameter("dt_max", value=0.05)]))
check(r is not None and r.result.successful, "atomic pair accepted (dt_min alone would exceed dt_max)")
check(spin_until(node, lambda: changed("dt_min") and changed("dt_max"), timeout=5), "ParameterEvent for the atomic set")
r = call(node, client.set_parameters_atomically([Parameter("publish_rate", value=30.0),
                                                 Parameter("dt_min", value=0.09)]))
check(r is not None and not r.result.successful and "larger than dt_max" in r.result.reason,
      f"atomic batch rejected whole ({r and r.result.reason!r})")
r = call(node, client.set_parameters_atomically([Parameter("dt_max", value=0.06),
                                                 Parameter("cloud_fields", Parameter.Type.STRING_ARRAY, [])]))
check(r is not None and not r.result.successful, f"atomic batch across both tables rejected ({r and r.result.reason!r})")
check(get("publish_rate", "dt_min", "dt_max") == [15.0, 0.01, 0.05], "nothing of the rejected batches applied")

node.destroy_node()
finish()
