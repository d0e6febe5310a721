"""sph_fluid_msgs/FluidStats from the Rust node: raw CDR bytes decoded by hand (proves the wire
layout of the Rust serde twin against the .msg), cross-checked with rclpy's deserializer and a
typed subscription; `reset` restarts the step count."""
import struct

from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from sph_fluid_msgs.msg import FluidStats  # built by interop/build_msgs.sh

from common import NODE, POINTS, call, check, finish, spin_until, start, wait_service

node = start("stats_check")
raw, typed = [], []
node.create_subscription(FluidStats, f"{NODE}/stats", raw.append, 10, raw=True)
node.create_subscription(FluidStats, f"{NODE}/stats", typed.append, 10)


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

    def string(self):
        n = self.u32()
        s = self.b[self.o:self.o + n]
        self.o += n
        assert s.endswith(b"\x00")
        return s[:-1].decode()


def decode(b):
    c = Cdr(b)
    d = {"sec": c.i32(), "nanosec": c.u32(), "frame_id": c.string(), "sim_time": c.f64(), "dt": c.f64(),
         "steps": c.u64(), "iterations": c.u32(), "density_error": c.f32(), "particle_count": c.u32(),
         "step_time_ms": c.f32(), "backend": c.string()}
    d["_consumed"], d["_len"] = c.o, len(c.b)
    return d


check(spin_until(node, lambda: len(raw) >= 3 and len(typed) >= 3), f"FluidStats on {NODE}/stats (raw and typed)")
d = decode(raw[-1])
print("decoded:", d)
check(d["_len"] - d["_consumed"] < 4, f"decoder consumed the sample ({d['_consumed']}/{d['_len']} bytes)")
check(d["frame_id"] == "world" and d["backend"] == "cpu" and d["particle_count"] == POINTS,
      "frame_id, backend, particle_count")
check(abs(d["dt"] - 0.1) < 1e-9 and d["iterations"] == 100 and abs(d["density_error"] - 0.05) < 1e-6
      and abs(d["step_time_ms"] - 1.25) < 1e-6, "dt, iterations, density_error, step_time_ms")
m = deserialize_message(raw[-1], FluidStats)
check((m.steps, m.sim_time, m.backend, m.header.stamp.sec) == (d["steps"], d["sim_time"], d["backend"], d["sec"]),
      "hand decoding == rclpy deserialize_message")
steps = [decode(b)["steps"] for b in raw]
check(all(b == a + 1 for a, b in zip(steps, steps[1:])), f"steps count up by one ({steps[:5]}...)")

reset = node.create_client(Trigger, f"{NODE}/reset")
check(wait_service(node, reset), "reset service")
spin_until(node, lambda: len(raw) >= 20, timeout=5)  # let the count grow past the post-reset window
before = decode(raw[-1])["steps"]
r = call(node, reset.call_async(Trigger.Request()))
check(r is not None and r.success and r.message.startswith("reset after"),
      f"reset ok ({r and r.message!r}, last seen step {before})")
low = lambda: any(decode(b)["steps"] <= 3 for b in raw[-5:])  # noqa: E731
check(spin_until(node, low, timeout=5), "steps restart from 1 after reset")
node.destroy_node()
finish()
