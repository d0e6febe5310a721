"""fluid/stats (sph_fluid_msgs/FluidStats) from raw CDR decoded by hand against the .msg (proves
the Rust serde twin's wire layout), cross-checked with rclpy's deserializer; /diagnostics at
about 1 Hz with the solver status. Node: default scene at particle_spacing 0.02."""
import struct
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message

from sph_fluid_msgs.msg import FluidStats
from common import NODE, check, finish, spin_for, spin_until, start

node = start("stats_check")
raw, typed, diags = [], [], []
node.create_subscription(FluidStats, "/fluid/stats", raw.append, 50, raw=True)
node.create_subscription(FluidStats, "/fluid/stats", typed.append, 50)
node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diags.append((time.monotonic(), m)), 10)


class Cdr:
    """Minimal XCDR1 little-endian reader; alignment is relative to the payload start."""

    def __init__(self, b):
        assert b[:2] == b"\x00\x01", b[:4].hex()
        self.b, self.o = b[4:], 0

    def _get(self, fmt, size):
        self.o = (self.o + size - 1) // size * size
        (v,) = struct.unpack_from("<" + fmt, self.b, self.o)
        self.o += size
        return v

    def i32(self): return self._get("i", 4)
    def u32(self): return self._get("I", 4)
    def u64(self): return self._get("Q", 8)
    def f32(self): return self._get("f", 4)
    def f64(self): return self._get("d", 8)
    def boolean(self): return self._get("?", 1)

    def string(self):
        n = self.u32()
        s = self.b[self.o:self.o + n]
        self.o += n
        assert s.endswith(b"\x00")
        return s[:-1].decode()


def decode(b):
    """Field by field in the order of msg/msg/FluidStats.msg."""
    c = Cdr(b)
    d = {"sec": c.i32(), "nanosec": c.u32(), "frame_id": c.string(), "frame": c.u64(), "sim_time": c.f64(),
         "dt": c.f64(), "steps": c.u64(), "divergence_iterations": c.u32(), "density_iterations": c.u32(),
         "density_error": c.f32(), "measured_density_error": c.f32(), "measured_density_error_max": c.f32(),
         "cap_hits": c.u64(), "particle_count": c.u32(), "capacity": c.u32(), "published_points": c.u32(),
         "step_time_ms": c.f32(), "time_scale": c.f32(), "realtime_factor": c.f32(), "keeping_up": c.boolean(),
         "paused": c.boolean(), "emitted": c.u64(), "sunk": c.u64(), "viscosity": c.f64(), "solver": c.string(),
         "backend": c.string()}
    d["_consumed"], d["_len"] = c.o, len(c.b)
    return d


check(spin_until(node, lambda: len(raw) >= 10 and len(typed) >= 10), "FluidStats raw and typed")
d = decode(raw[-1])
print("decoded:", d)
check(d["_len"] - d["_consumed"] < 4, f"hand decoder consumed the sample ({d['_consumed']}/{d['_len']} bytes)")
check(d["frame_id"] == "world" and d["backend"] == "cpu" and d["solver"] == "dfsph", "frame_id, backend, solver")
check(d["particle_count"] >= 3000 and d["capacity"] >= d["particle_count"] + 50000,
      f"particle_count {d['particle_count']}, capacity {d['capacity']} (room for emitters)")
check(0 < d["dt"] <= 5e-3 and d["steps"] > 0 and d["density_iterations"] >= 1, "dt, steps, iterations")
check(d["time_scale"] == 1.0 and d["viscosity"] == 1e-6 and not d["paused"], "time_scale, viscosity, paused")
m = deserialize_message(raw[-1], FluidStats)
check(0 <= d["measured_density_error"] <= d["measured_density_error_max"] < 100,
      f"measured density error {d['measured_density_error']} % <= its max {d['measured_density_error_max']} %")
check((m.frame, m.steps, m.sim_time, m.cap_hits, m.backend, m.published_points, m.measured_density_error_max) ==
      (d["frame"], d["steps"], d["sim_time"], d["cap_hits"], d["backend"], d["published_points"],
       d["measured_density_error_max"]),
      "hand decoding == rclpy deserialize_message")
frames = [decode(b)["frame"] for b in raw]
check(all(b == a + 1 for a, b in zip(frames, frames[1:])), f"frame numbers count up by one ({frames[:4]}...)")
t_first = decode(raw[0])["sim_time"]
check(spin_until(node, lambda: decode(raw[-1])["sim_time"] > t_first, timeout=10), "sim time advances")
sims = [decode(b)["sim_time"] for b in raw]
check(all(b >= a for a, b in zip(sims, sims[1:])), "sim time never goes back")
# realtime_factor is that of the last completed frame: the samples sent before the first step
# ended (the first DFSPH solve can take a second on a loaded 2-core box) have none to report
stepped = lambda: [x for x in map(decode, raw) if x["steps"] > 0]
check(spin_until(node, lambda: len(stepped()) >= 10, timeout=30), "10 samples after the first step")
rtf = [x["realtime_factor"] for x in stepped()[-10:]]
keeping = [x["keeping_up"] for x in stepped()[-10:]]
print(f"INFO realtime_factor {rtf}, keeping_up {keeping}, step_time_ms {d['step_time_ms']:.2f}")
check(all(k == (r >= 0.9 * d["time_scale"]) or not k for k, r in zip(keeping, rtf)),
      "keeping_up is only claimed when the achieved factor is near time_scale")

check(spin_until(node, lambda: len(diags) >= 3, timeout=10), "/diagnostics arrives")
ts = [t for t, _ in diags]
if len(ts) >= 3:
    period = (ts[-1] - ts[0]) / (len(ts) - 1)
    check(0.8 <= period <= 1.25, f"/diagnostics at about 1 Hz (period {period:.2f} s)")
st = diags[-1][1].status[0] if diags and diags[-1][1].status else None
check(st is not None and st.name == f"{NODE.strip('/')}: solver" and st.hardware_id == "cpu",
      f"diagnostic status name/hardware ({st and st.name!r})")
keys = {kv.key: kv.value for kv in st.values} if st else {}
check({"sim_time_s", "steps", "particles", "realtime_factor", "cap_hits", "escapes", "wall_contacts",
       "measured_density_error_pct",
       "measured_density_error_max_pct"} <= set(keys), f"diagnostic values ({sorted(keys)})")
check(st is not None and st.level in (b"\x00", b"\x01", 0, 1), f"level OK or WARN ({st and st.level!r}: {st and st.message})")
cl = diags[-1][1].status[1] if diags and len(diags[-1][1].status) > 1 else None
cvals = {kv.key: kv.value for kv in cl.values} if cl else {}
check(cl is not None and cl.name == f"{NODE.strip('/')}: cloud" and int(cvals.get("frames", "0")) > 0
      and {"points_per_frame", "messages_per_frame", "frames_skipped", "messages_sent",
           "messages_failed"} <= set(cvals),
      f"the cloud's diagnostic status ({cl and cl.name!r}: {cl and cl.message}, {sorted(cvals)})")
node.destroy_node()
finish()
