"""PointCloud2 from the Rust node: layout, count, data, rate; typed and raw (CDR) subscriptions."""
import struct
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, qos_profile_sensor_data
from sensor_msgs.msg import PointCloud2, PointField

from common import NODE, POINTS, check, finish, spin_until, start

node = start("cloud_check")
topic = f"{NODE}/particles"
got, raw, be = [], [], []
node.create_subscription(PointCloud2, topic, lambda m: got.append((time.monotonic(), m)),
                         QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
node.create_subscription(PointCloud2, topic, lambda m: raw.append(m), 10, raw=True)
node.create_subscription(PointCloud2, topic, lambda m: be.append(m), qos_profile_sensor_data)

check(spin_until(node, lambda: len(got) >= 1), f"first cloud on {topic}")
n0 = len(got)
spin_until(node, lambda: len(got) >= n0 + 31, timeout=6)
m = got[-1][1]
check(m.height == 1 and m.width == POINTS, f"height 1, width {POINTS} (got {m.height}x{m.width})")
names = [f.name for f in m.fields]
check(names == ["x", "y", "z", "density"], f"fields x,y,z,density (got {names})")
check([f.offset for f in m.fields] == [0, 4, 8, 12], "packed offsets 0,4,8,12")
check(all(f.datatype == PointField.FLOAT32 and f.count == 1 for f in m.fields), "float32, count 1")
check(not m.is_bigendian and m.is_dense, "little-endian, dense")
check(m.point_step == 16 and m.row_step == 16 * POINTS, f"point_step 16, row_step {16 * POINTS}")
check(len(m.data) == m.row_step * m.height, "data length = row_step * height")
check(m.header.frame_id == "world", f"frame_id world (got {m.header.frame_id!r})")
stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
check(abs(stamp - time.time()) < 5.0, f"stamp is wall time ({stamp:.3f})")
pts = np.frombuffer(bytes(m.data), dtype=np.dtype([(n, "<f4") for n in names]))
check(np.all(np.isfinite(pts["z"])) and abs(float(pts["density"].mean()) - 1000.0) < 10.0,
      f"data decodes (density mean {float(pts['density'].mean()):.2f})")

# rate over the received window (skip the first: discovery)
ts = [t for t, _ in got[n0:]]
if len(ts) >= 2:
    rate = (len(ts) - 1) / (ts[-1] - ts[0])
    check(8.0 <= rate <= 12.0, f"rate ~10 Hz (got {rate:.2f})")
    stamps = [g[1].header.stamp.sec + g[1].header.stamp.nanosec * 1e-9 for g in got]
    check(all(b > a for a, b in zip(stamps, stamps[1:])), "stamps increase")
else:
    check(False, "enough clouds for a rate")

check(len(raw) > 0 and isinstance(raw[-1], bytes), "raw=True subscription gets bytes")
if raw:
    b = raw[-1]
    check(b[:2] == b"\x00\x01", f"CDR little-endian encapsulation (got {b[:4].hex()})")
    # header.stamp.sec, nanosec, frame_id length
    sec, nsec, flen = struct.unpack_from("<iII", b, 4)
    check(flen == 6 and b[16:22] == b"world\x00", "raw frame_id 'world'")
check(len(be) > 0, "best-effort (sensor data QoS) subscriber also receives")

# size limit: limits.max_cloud_bytes decimates (every k-th point), layout unchanged
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from common import call  # noqa: E402
pc = AsyncParameterClient(node, NODE)
check(pc.wait_for_services(timeout_sec=10.0), "parameter services")
r = call(node, pc.set_parameters([Parameter("limits.max_cloud_bytes", value=4096),
                                  Parameter("cloud_fields", value=["x", "y", "z", "speed", "pressure"])]))
check(r is not None and all(x.successful for x in r.results), "set max_cloud_bytes=4096 and 5 fields")
step = -(-POINTS * 20 // 4096)
want = -(-POINTS // step)
got.clear()
spin_until(node, lambda: any(g[1].width == want for g in got), timeout=5)
m = got[-1][1] if got else None
check(m is not None and m.width == want and len(m.data) <= 4096 and m.point_step == 20
      and [f.name for f in m.fields] == ["x", "y", "z", "speed", "pressure"],
      f"decimated to {want} points of 5 fields ({m and m.width}, {m and len(m.data)} B)")
node.destroy_node()
finish()
