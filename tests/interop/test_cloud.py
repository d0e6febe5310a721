"""The default node (the embedded dam break at its full 1 cm, 25 000 particles) seen from rclpy:
PointCloud2 layout, point count = the published count in fluid/stats, every point inside the
domain, rate within 10 % of publish_rate (30 Hz), size under what a stock receiver takes,
typed, raw (CDR) and best-effort subscriptions."""
import struct
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2, PointField

from sph_fluid_msgs.msg import FluidStats
from common import DOMAIN, NODE, check, finish, spin_for, spin_until, stamp_s, start

node = start("cloud_check")
topic = "/fluid/particles"
got, raw, be, stats = [], [], [], []
node.create_subscription(PointCloud2, topic, lambda m: got.append((time.monotonic(), m)),
                         QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
node.create_subscription(PointCloud2, topic, raw.append, 10, raw=True)
node.create_subscription(PointCloud2, topic, be.append, qos_profile_sensor_data)
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 50)

check(spin_until(node, lambda: len(got) >= 3 and len(stats) >= 3), f"clouds on {topic} and stats on /fluid/stats")
spin_for(node, 1.0)  # past discovery
n0 = len(got)
t_start = time.monotonic()
spin_for(node, 5.0)
window = [t for t, _ in got[n0:]]
rate = (len(window) - 1) / (window[-1] - window[0]) if len(window) > 2 else 0.0
check(27.0 <= rate <= 33.0, f"rate within 10 % of publish_rate 30 Hz (got {rate:.2f} Hz over {len(window)} clouds)")

m = got[-1][1]
names = [f.name for f in m.fields]
check(names == ["x", "y", "z", "speed"], f"default fields x, y, z, speed (got {names})")
check([f.offset for f in m.fields] == [0, 4, 8, 12], "packed offsets 0, 4, 8, 12")
check(all(f.datatype == PointField.FLOAT32 and f.count == 1 for f in m.fields), "float32, count 1")
check(m.height == 1 and not m.is_bigendian and m.is_dense, "height 1, little-endian, dense")
check(m.point_step == 16 and m.row_step == 16 * m.width, f"point_step 16, row_step = 16 * width ({m.row_step})")
check(len(m.data) == m.row_step, "data length = row_step")
check(0 < m.width <= 4000, f"cloud_max_points caps 25 000 particles to <= 4000 (width {m.width})")
check(len(m.data) < 80_000, f"cloud under 80 KB for a stock receiver ({len(m.data)} B)")
check(m.header.frame_id == "world", f"frame_id world (got {m.header.frame_id!r})")
check(abs(stamp_s(m.header) - time.time()) < 5.0, "stamped with the node clock (wall time)")

# point count = the count the node says it published with that frame (same header stamp)
by_stamp = {(s.header.stamp.sec, s.header.stamp.nanosec): s for s in stats}
matched = [(c, by_stamp.get((c.header.stamp.sec, c.header.stamp.nanosec))) for _, c in got[-20:]]
matched = [(c, s) for c, s in matched if s is not None]
check(len(matched) >= 10, f"clouds paired with their stats by stamp ({len(matched)} of 20)")
check(all(c.width == s.published_points for c, s in matched), "width == stats.published_points for every pair")
s = matched[-1][1] if matched else None
check(s is not None and s.particle_count == 25000, f"stats: 25 000 particles ({s and s.particle_count})")

lo, hi = np.array(DOMAIN[0]), np.array(DOMAIN[1])
ok_inside, ok_finite = True, True
for c, _ in matched:
    pts = np.frombuffer(bytes(c.data), dtype=np.dtype([(n, "<f4") for n in names]))
    xyz = np.stack([pts["x"], pts["y"], pts["z"]], axis=1)
    ok_finite &= bool(np.all(np.isfinite(xyz)) and np.all(np.isfinite(pts["speed"])))
    ok_inside &= bool(np.all(xyz >= lo - 1e-4) and np.all(xyz <= hi + 1e-4))
check(ok_finite, "every value finite")
check(ok_inside, "every point inside the domain [0,1] x [0,0.2] x [0,0.6]")
stamps = [stamp_s(c.header) for _, c in got]
check(all(b > a for a, b in zip(stamps, stamps[1:])), "stamps increase")

check(len(raw) > 0 and isinstance(raw[-1], bytes), "raw=True subscription gets the CDR bytes")
if raw:
    b = raw[-1]
    check(b[:2] == b"\x00\x01", f"CDR little-endian encapsulation ({b[:4].hex()})")
    sec, nsec, flen = struct.unpack_from("<iII", b, 4)
    check(flen == 6 and b[16:22] == b"world\x00", "raw header.frame_id 'world'")
check(len(be) > 0, "a best-effort (sensor data QoS) subscriber also receives")
node.destroy_node()
finish()
