"""The node on the GPU backend (`-p backend:=gpu`; lavapipe in CI, so the wgpu compute stages run
for real): fluid/stats and /diagnostics name the GPU, the cloud is finite, inside the domain and
moving (the dam collapses), `backend` is a read-only parameter, and a reset keeps the GPU.
Node: default scene at 2 cm spacing."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from sph_fluid_msgs.msg import FluidStats
from common import DOMAIN, NODE, call, check, finish, spin_until, start, wait_service

node = start("gpu_node_check")
clouds, stats, diags = [], [], []
node.create_subscription(PointCloud2, "/fluid/particles", clouds.append, 10)
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 50)
node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
params = AsyncParameterClient(node, NODE)
reset = node.create_client(Trigger, f"{NODE}/reset")


def points(m):
    a = np.frombuffer(bytes(m.data), dtype=np.float32).reshape(m.width, m.point_step // 4)
    return a[:, :3]


check(spin_until(node, lambda: len(stats) >= 3 and len(clouds) >= 3, timeout=60), "stats and clouds")
check(stats and stats[-1].backend == "gpu", f"fluid/stats backend = gpu ({stats and stats[-1].backend!r})")
check(spin_until(node, lambda: stats[-1].steps >= 20, timeout=90), f"the GPU steps ({stats[-1].steps} steps)")
s = stats[-1]
check(s.particle_count >= 3000 and s.density_iterations >= 1 and 0 < s.dt <= 5e-3,
      f"{s.particle_count} particles, {s.density_iterations} density iterations, dt {s.dt:.2e} s")
check(0 <= s.density_error <= 0.0501,
      f"density error {s.density_error:.4f} % within the DFSPH tolerance 0.05 % (the solve converged)")
check(spin_until(node, lambda: any(st.hardware_id == "gpu" for d in diags for st in d.status), timeout=10),
      "/diagnostics hardware_id = gpu")

first, last = points(clouds[0]), points(clouds[-1])
lo, hi = np.array(DOMAIN[0]) - 1e-4, np.array(DOMAIN[1]) + 1e-4
check(bool(np.isfinite(last).all()), "every point finite")
check(bool(((last >= lo) & (last <= hi)).all()), "every point inside the domain")
check(last[:, 0].max() > first[:, 0].max() + 0.01,
      f"the dam collapses: front {first[:, 0].max():.3f} -> {last[:, 0].max():.3f} m")

check(params.wait_for_services(timeout_sec=20.0), "parameter services")
r = call(node, params.get_parameters(["backend"]))
check(r is not None and r.values[0].string_value == "gpu", f"get backend = gpu ({r and r.values[0].string_value!r})")
r = call(node, params.describe_parameters(["backend"]))
d = r.descriptors[0] if r else None
check(d is not None and d.read_only and "one of: auto, gpu, cpu" in d.additional_constraints,
      f"backend is read-only, one of auto, gpu, cpu ({d and d.additional_constraints!r})")
r = call(node, params.set_parameters([Parameter("backend", value="cpu")]))
check(r is not None and not r.results[0].successful and "read-only" in r.results[0].reason,
      f"setting backend at run time is refused ({r and r.results[0].reason!r})")

steps_before = stats[-1].steps
check(wait_service(node, reset), "reset service")
r = call(node, reset.call_async(Trigger.Request()), timeout=60)
check(r is not None and r.success, f"reset ({r and r.message!r})")
n = len(stats)
check(spin_until(node, lambda: len(stats) > n + 2 and stats[-1].steps < steps_before, timeout=30),
      "stats after the reset start over")
check(stats[-1].backend == "gpu", f"a reset keeps the GPU ({stats[-1].backend!r})")
check(spin_until(node, lambda: stats[-1].steps >= 5, timeout=60), "the rebuilt GPU backend steps")
finish()
