"""Parameter services of the Rust node driven by rclpy's AsyncParameterClient (what `ros2 param`
uses), plus /parameter_events and fluid/stats. Node: default scene at 2 cm spacing, started with
`-p dfsph_max_iterations:=25 -p gravity:=[0,0,-9]` (an integer array for a double array)."""
import time

from rcl_interfaces.msg import Parameter as PMsg
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile

from sph_fluid_msgs.msg import FluidStats
from common import NODE, call, check, finish, spin_until, start

node = start("param_check")
client = AsyncParameterClient(node, NODE)
events, latched, stats = [], [], []
node.create_subscription(ParameterEvent, "/parameter_events", events.append, 100)
node.create_subscription(ParameterEvent, "/parameter_events", latched.append,
                         QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 10)

check(client.wait_for_services(timeout_sec=20.0), f"six parameter services under {NODE}")

# every parameter of the core's table and the node's own, served
FLUID = ["solver", "particle_spacing", "rest_density", "viscosity", "xsph", "surface_tension", "gravity", "cfl",
         "dt_min", "dt_max", "dfsph_max_density_error", "dfsph_max_divergence_error", "dfsph_linear_solver",
         "dfsph_chebyshev_rho", "dfsph_min_iterations", "dfsph_max_iterations", "wcsph_speed_of_sound", "seed_stiffness", "seed_neighbor_cap", "max_speed",
         "time_scale"]
NODE_OWN = ["scene", "publish_rate", "cloud_fields", "cloud_mode", "cloud_max_points", "cloud_tile_bytes", "voxel_size", "frame_id", "qos.reliability", "qos.depth",
            "use_sim_time", "publish_clock", "record", "backend", "solver_threads", "emitter_capacity", "emitters", "sinks"]
res = call(node, client.list_parameters())
names = set(res.result.names) if res else set()
check(set(FLUID + NODE_OWN) <= names, f"list_parameters has every parameter (missing {set(FLUID + NODE_OWN) - names})")
check(res is not None and "qos" in res.result.prefixes, f"list prefixes ({res and list(res.result.prefixes)})")
res = call(node, client.list_parameters(prefixes=["qos"], depth=0))
check(res is not None and sorted(res.result.names) == ["qos.depth", "qos.reliability"], "list with prefix")
check(spin_until(node, lambda: any(e.node == NODE and e.new_parameters for e in latched), timeout=5),
      "a late transient-local subscriber gets the start-up event")
news = {p.name for e in latched if e.node == NODE for p in e.new_parameters}
check(set(FLUID + NODE_OWN) <= news, f"start-up event lists every parameter as new ({len(news)})")


def get(*names):
    r = call(node, client.get_parameters(list(names)))
    return [Parameter.from_parameter_msg(PMsg(name=n, value=v)).value for n, v in zip(names, r.values)] if r else None


vals = get("publish_rate", "dfsph_max_iterations", "particle_spacing", "gravity", "cloud_fields", "use_sim_time")
check(vals is not None and vals[0] == 30.0, f"get publish_rate 30.0 ({vals and vals[0]})")
check(vals is not None and vals[1] == 25 and vals[2] == 0.02, f"-p overrides applied, read-only spacing too ({vals and vals[1:3]})")
check(vals is not None and list(vals[3]) == [0.0, 0.0, -9.0], f"-p integer array -> double array ({vals and vals[3]})")
check(vals is not None and list(vals[4]) == ["x", "y", "z", "speed"] and vals[5] is False, "string array, bool")
r = call(node, client.get_parameter_types(["viscosity", "dfsph_max_iterations", "cloud_fields", "nope"]))
check(r is not None and list(r.types) == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER,
                                          ParameterType.PARAMETER_STRING_ARRAY, ParameterType.PARAMETER_NOT_SET],
      f"get_parameter_types ({r and list(r.types)})")

# describe: descriptions with units, ranges, read-only
r = call(node, client.describe_parameters(["viscosity", "dfsph_max_iterations", "particle_spacing", "solver", "publish_rate"]))
d = r.descriptors if r else []
check(len(d) == 5, "describe returns 5 descriptors")
if len(d) == 5:
    fr = d[0].floating_point_range
    check(d[0].type == ParameterType.PARAMETER_DOUBLE and len(fr) == 1 and (fr[0].from_value, fr[0].to_value) == (0.0, 1.0),
          "viscosity floating_point_range [0, 1]")
    check("[m^2/s]" in d[0].description and "viscosity" in d[0].description.lower(), f"description with unit ({d[0].description})")
    ir = d[1].integer_range
    check(len(ir) == 1 and (ir[0].from_value, ir[0].to_value) == (1, 1000), "dfsph_max_iterations integer_range [1, 1000]")
    check(d[2].read_only and not d[0].read_only, "read_only = !runtime (particle_spacing read-only, viscosity not)")
    check("one of: dfsph, wcsph, seed" in d[3].additional_constraints, f"choices ({d[3].additional_constraints})")
    check("default: 30.0" in d[4].additional_constraints and "[Hz]" in d[4].description, "default and unit of publish_rate")

# an accepted viscosity change: in /parameter_events and in the stats (the solver got it)
events.clear()
r = call(node, client.set_parameters([Parameter("viscosity", value=0.001)]))
check(r is not None and r.results[0].successful, "set viscosity 0.001 accepted")
check(get("viscosity") == [0.001], "get shows 0.001")


def changed(name):
    return [p for e in events if e.node == NODE for p in e.changed_parameters if p.name == name]


check(spin_until(node, lambda: changed("viscosity"), timeout=5), "ParameterEvent for viscosity")
check(bool(changed("viscosity")) and changed("viscosity")[-1].value.double_value == 0.001, "event carries 0.001")
check(spin_until(node, lambda: stats and stats[-1].viscosity == 0.001, timeout=10),
      f"fluid/stats reports the solver's viscosity 0.001 ({stats and stats[-1].viscosity})")

# integer for a double (`ros2 param set /sph_fluid viscosity 1`)
r = call(node, client.set_parameters([Parameter("viscosity", Parameter.Type.INTEGER, 1)]))
check(r is not None and r.results[0].successful, "integer 1 accepted for double viscosity")
g = call(node, client.get_parameters(["viscosity"]))
check(g is not None and g.values[0].type == ParameterType.PARAMETER_DOUBLE and g.values[0].double_value == 1.0,
      "stored as double 1.0")
check(spin_until(node, lambda: stats and stats[-1].viscosity == 1.0, timeout=10), "stats follow (1.0)")

# rejected: out of range, wrong type, unknown name, read-only, cross-field; each with a reason
before = get("viscosity", "publish_rate", "particle_spacing", "dt_min", "dfsph_max_iterations")
events.clear()
cases = [
    (Parameter("viscosity", value=5.0), "out of range"),
    (Parameter("viscosity", value="thick"), "got string"),
    (Parameter("no_such_param", value=1), "not declared"),
    (Parameter("particle_spacing", value=0.05), "read-only while running"),
    (Parameter("cloud_fields", value=["x", "w"]), "not one of"),
    (Parameter("dt_min", value=0.01), "larger than dt_max"),
    (Parameter("dfsph_max_iterations", value=2.5), "has type integer, got double"),
]
r = call(node, client.set_parameters([p for p, _ in cases]))
for (p, want), res in zip(cases, r.results if r else []):
    check(not res.successful and want in res.reason, f"reject {p.name}={p.value!r}: {res.reason!r}")
check(r is not None and len(r.results) == len(cases), "one result per parameter")
check(get("viscosity", "publish_rate", "particle_spacing", "dt_min", "dfsph_max_iterations") == before,
      "a get shows nothing changed")
time.sleep(0.3)
check(not any(e.changed_parameters for e in events if e.node == NODE), "no ParameterEvent for rejected sets")

# atomic: all or nothing
r = call(node, client.set_parameters_atomically([Parameter("dt_min", value=0.01), Parameter("dt_max", value=0.05)]))
check(r is not None and r.result.successful, "atomic pair accepted (dt_min alone would exceed dt_max)")
r = call(node, client.set_parameters_atomically([Parameter("viscosity", value=0.002), Parameter("dt_min", value=0.09)]))
check(r is not None and not r.result.successful and "larger than dt_max" in r.result.reason,
      f"atomic batch rejected whole ({r and r.result.reason!r})")
r = call(node, client.set_parameters_atomically([Parameter("viscosity", value=0.003),
                                                 Parameter("cloud_fields", Parameter.Type.STRING_ARRAY, [])]))
check(r is not None and not r.result.successful, f"atomic batch across fluid and node parts rejected ({r and r.result.reason!r})")
check(get("viscosity", "dt_min", "dt_max") == [1.0, 0.01, 0.05], "nothing of the rejected batches applied")
node.destroy_node()
finish()
