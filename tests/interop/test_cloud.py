"""The default node (the embedded dam break at its full 1 cm, 25 000 particles) seen from rclpy:
PointCloud2 layout; every particle in each frame, sent as interleaved tiles (messages of at most
cloud_tile_bytes = 64000 bytes with the frame's header), whose points add up to the published
count in fluid/stats; every point inside the domain; frames within 10 % of publish_rate (30 Hz);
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
spin_for(node, 5.0)
frames = {}  # stamp -> [arrival of its first tile, tiles, points]
for t, c in got[n0:]:
    f = frames.setdefault((c.header.stamp.sec, c.header.stamp.nanosec), [t, 0, 0])
    f[1] += 1
    f[2] += c.width
starts = sorted(f[0] for f in frames.values())
rate = (len(starts) - 1) / (starts[-1] - starts[0]) if len(starts) > 2 else 0.0
check(27.0 <= rate <= 33.0, f"frames within 10 % of publish_rate 30 Hz (got {rate:.2f} Hz over {len(starts)} frames)")

m = got[-1][1]
names = [f.name for f in m.fields]
check(names == ["x", "y", "z", "speed"], f"default fields x, y, z, speed (got {names})")
check([f.offset for f in m.fields] == [0, 4, 8, 12], "packed offsets 0, 4, 8, 12")
check(all(f.datatype == PointField.FLOAT32 and f.count == 1 for f in m.fields), "float32, count 1")
check(m.height == 1 and not m.is_bigendian and m.is_dense, "height 1, little-endian, dense")
check(m.point_step == 16 and m.row_step == 16 * m.width, f"point_step 16, row_step = 16 * width ({m.row_step})")
check(len(m.data) == m.row_step, "data length = row_step")
check(all(len(c.data) <= 64000 for _, c in got), "every message within cloud_tile_bytes (64000 B)")
check(m.header.frame_id == "world", f"frame_id world (got {m.header.frame_id!r})")
check(abs(stamp_s(m.header) - time.time()) < 5.0, "stamped with the node clock (wall time)")
# the first frame may be cut by the start of the window, and a tile lost near its end may be
# repaired after it: judge the frames between
inner = list(frames.items())[1:-10]
tiles = sorted({f[1] for _, f in inner})
check(tiles == [7], f"25 000 points of 16 B go out as 7 tiles a frame (got {tiles})")

# the points of a frame = the count the node says it published with that frame (same stamp)
by_stamp = {(s.header.stamp.sec, s.header.stamp.nanosec): s for s in stats}
whole = [(k, f) for k, f in inner if k in by_stamp]
check(len(whole) >= 10, f"frames paired with their stats by stamp ({len(whole)})")
check(all(f[2] == by_stamp[k].published_points == 25000 for k, f in whole),
      "every frame: its tiles' points = stats.published_points = 25 000")
s = by_stamp[whole[-1][0]] if whole else None
check(s is not None and s.particle_count == 25000, f"stats: 25 000 particles ({s and s.particle_count})")
last = whole[-1][0] if whole else None
matched = [(c, s) for _, c in got if (c.header.stamp.sec, c.header.stamp.nanosec) == last]
# one tile alone is an even subsample: it spans the fluid as the whole frame does
xyz_of = lambda c: np.frombuffer(bytes(c.data), dtype="<f4").reshape(-1, 4)[:, :3]
if matched:
    whole_xyz = np.concatenate([xyz_of(c) for c, _ in matched])
    span, tile_span = np.ptp(whole_xyz, axis=0), np.ptp(xyz_of(matched[0][0]), axis=0)
    check(np.all(tile_span >= 0.9 * span), f"one tile spans the frame's fluid ({tile_span} of {span} m)")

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
check(all(b >= a for a, b in zip(stamps, stamps[1:])) and len(set(stamps)) >= len(frames),
      "stamps increase from frame to frame, the tiles of a frame share one")

check(len(raw) > 0 and isinstance(raw[-1], bytes), "raw=True subscription gets the CDR bytes")
if raw:
    b = raw[-1]
    check(b[:2] == b"\x00\x01", f"CDR little-endian encapsulation ({b[:4].hex()})")
    sec, nsec, flen = struct.unpack_from("<iII", b, 4)
    check(flen == 6 and b[16:22] == b"world\x00", "raw header.frame_id 'world'")
check(len(be) > 0, "a best-effort (sensor data QoS) subscriber also receives")
node.destroy_node()
finish()
