"""Emitters through parameters (the nav2 plugin-list pattern) and through our own services, seen
from rclpy: adding one raises the particle count in fluid/stats and in the cloud, removing it
stops the growth; reset restores the initial count; pause freezes simulated time.
Node: default scene at 2 cm spacing, cloud_max_points:=0 (every particle in the cloud)."""
import time

from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import SetBool, Trigger

from sph_fluid_msgs.msg import Emitter, FluidStats
from sph_fluid_msgs.srv import ListEmitters, RemoveEmitter, SetEmitter
from common import NODE, call, check, finish, spin_for, spin_until, start, wait_service

node = start("emitter_check")
client = AsyncParameterClient(node, NODE)
stats, clouds, events = [], [], []
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 50)
node.create_subscription(PointCloud2, "/fluid/particles", clouds.append, 5)
node.create_subscription(ParameterEvent, "/parameter_events", events.append, 100)
reset = node.create_client(Trigger, f"{NODE}/reset")
pause = node.create_client(SetBool, f"{NODE}/pause")
set_em = node.create_client(SetEmitter, f"{NODE}/set_emitter")
rm_em = node.create_client(RemoveEmitter, f"{NODE}/remove_emitter")
ls_em = node.create_client(ListEmitters, f"{NODE}/list_emitters")
check(client.wait_for_services(timeout_sec=20.0), "parameter services")
check(all(wait_service(node, c) for c in (reset, pause, set_em, rm_em, ls_em)), "reset, pause and emitter services")
check(spin_until(node, lambda: len(stats) >= 3 and len(clouds) >= 1), "stats and clouds flowing")
n0 = stats[-1].particle_count
check(n0 > 0 and clouds[-1].width == n0, f"cloud carries every particle with cloud_max_points 0 ({clouds[-1].width} = {n0})")

# add through parameters: the list declares emitters.nozzle.*, set in the same atomic batch
events.clear()
r = call(node, client.set_parameters_atomically([
    Parameter("emitters", value=["nozzle"]),
    Parameter("emitters.nozzle.position", value=[0.7, 0.1, 0.4]),
    Parameter("emitters.nozzle.direction", value=[0.0, 0.0, -1.0]),
    Parameter("emitters.nozzle.radius", value=0.05),
    Parameter("emitters.nozzle.speed", value=2),
]))
check(r is not None and r.result.successful, f"emitter added through parameters ({r and r.result.reason!r})")
check(spin_until(node, lambda: any(p.name == "emitters.nozzle.radius" for e in events for p in e.new_parameters), timeout=5),
      "ParameterEvent declares emitters.nozzle.* as new")
d = call(node, client.describe_parameters(["emitters.nozzle.radius"]))
check(d is not None and d.descriptors[0].type == ParameterType.PARAMETER_DOUBLE and "[m]" in d.descriptors[0].description,
      f"per-emitter descriptor ({d and d.descriptors[0].description!r})")
r = call(node, client.set_parameters([Parameter("emitters.nozzle.position", value=[5.0, 0.1, 0.4])]))
check(r is not None and not r.results[0].successful and "outside the domain" in r.results[0].reason,
      f"an emitter outside the domain is rejected ({r and r.results[0].reason!r})")
check(spin_until(node, lambda: stats[-1].particle_count >= n0 + 30, timeout=40),
      f"the count grows in the stats ({n0} -> {stats[-1].particle_count})")
check(spin_until(node, lambda: clouds[-1].width >= n0 + 30, timeout=5), f"and in the cloud ({clouds[-1].width})")

# remove through parameters: the growth stops while simulated time goes on
events.clear()
r = call(node, client.set_parameters([Parameter("emitters", Parameter.Type.STRING_ARRAY, [])]))
check(r is not None and r.results[0].successful, "emitter removed (emitters := [])")
check(spin_until(node, lambda: any(p.name == "emitters.nozzle.radius" for e in events for p in e.deleted_parameters), timeout=5),
      "ParameterEvent deletes emitters.nozzle.*")
g = call(node, client.get_parameters(["emitters.nozzle.radius"]))
check(g is not None and g.values[0].type == ParameterType.PARAMETER_NOT_SET, "emitters.nozzle.radius is gone")
spin_for(node, 1.0)  # the particles of the layers already planned settle in
c1, t1 = stats[-1].particle_count, stats[-1].sim_time
spin_until(node, lambda: stats[-1].sim_time >= t1 + 0.1, timeout=30)
c2, t2 = stats[-1].particle_count, stats[-1].sim_time
check(t2 > t1 and c2 == c1, f"no growth after removal: {c1} -> {c2} while sim time {t1:.3f} -> {t2:.3f} s")

# our own services: set (create), list, remove
e = Emitter(name="jet", position=[0.5, 0.1, 0.5], direction=[1.0, 0.0, 0.0], radius=0.04, speed=1.5, start=0.0, stop=-1.0, enabled=True)
r = call(node, set_em.call_async(SetEmitter.Request(emitter=e)))
check(r is not None and r.success and "created" in r.message, f"set_emitter creates ({r and r.message!r})")
l = call(node, ls_em.call_async(ListEmitters.Request()))
check(l is not None and [x.name for x in l.emitters] == ["jet"] and abs(l.emitters[0].radius - 0.04) < 1e-12,
      f"list_emitters ({l and [x.name for x in l.emitters]})")
v = call(node, client.get_parameters(["emitters", "emitters.jet.speed"]))
check(v is not None and list(v.values[0].string_array_value) == ["jet"] and v.values[1].double_value == 1.5,
      "the service's emitter is visible as parameters")
bad = Emitter(name="jet", position=[0.5, 0.1, 0.5], direction=[0.0, 0.0, 0.0], radius=0.04, speed=1.5, stop=-1.0, enabled=True)
r = call(node, set_em.call_async(SetEmitter.Request(emitter=bad)))
check(r is not None and not r.success and "zero length" in r.message, f"a zero direction is rejected ({r and r.message!r})")
r = call(node, rm_em.call_async(RemoveEmitter.Request(name="jet")))
check(r is not None and r.success, "remove_emitter")
r = call(node, rm_em.call_async(RemoveEmitter.Request(name="jet")))
check(r is not None and not r.success and "no emitter" in r.message, "removing it again says there is none")

# reset: back to the scene's initial count and time
r = call(node, reset.call_async(Trigger.Request()))
check(r is not None and r.success and r.message.startswith("reset after"), f"reset ({r and r.message!r})")
check(spin_until(node, lambda: stats[-1].particle_count == n0 and stats[-1].sim_time < 0.05, timeout=10),
      f"reset restores the initial count {n0} ({stats[-1].particle_count}, t = {stats[-1].sim_time:.3f})")

# pause: simulated time stands still while the stats keep coming
r = call(node, pause.call_async(SetBool.Request(data=True)))
check(r is not None and r.success and r.message == "paused", f"pause(true) ({r and r.message!r})")
spin_for(node, 0.3)
k, tp = len(stats), stats[-1].sim_time
spin_for(node, 1.5)
check(len(stats) > k + 20 and all(s.sim_time == tp and s.paused for s in stats[k:]),
      f"sim time frozen at {tp:.4f} s over 1.5 s ({len(stats) - k} stats)")
r = call(node, pause.call_async(SetBool.Request(data=True)))
check(r is not None and r.success and r.message == "already paused", "pause(true) again")
r = call(node, pause.call_async(SetBool.Request(data=False)))
check(r is not None and r.success and r.message == "resumed", "pause(false)")
check(spin_until(node, lambda: stats[-1].sim_time > tp and not stats[-1].paused, timeout=10), "sim time runs again")
node.destroy_node()
finish()
