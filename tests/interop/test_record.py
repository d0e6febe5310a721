"""Recording. (1) An rclpy raw subscriber records the node's clouds and stats into a rosbag2 bag
with rosbags, which reads back and decodes as PointCloud2. (2) The node's built-in recorder
(`--record DIR`) writes a rosbag2 MCAP bag that rosbags reads back with every frame present:
stats frame numbers 1..N without a gap and one cloud per frame. Node: 2 cm spacing."""
import os
import time
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2

from sph_fluid_msgs.msg import FluidStats
from common import check, finish, spin_until, start, stop_node

work = Path(os.environ["SPH_WORK"])
ts = get_typestore(Stores.ROS2_KILTED)
node = start("record_check")
raw = []
node.create_subscription(PointCloud2, "/fluid/particles", lambda b: raw.append((time.time_ns(), b)), 10, raw=True)
check(spin_until(node, lambda: len(raw) >= 30), "raw clouds arrive")

# (1) rosbags writer, fed with the exact CDR bytes
bag = work / "rclpy_bag"
with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
    conn = w.add_connection("/fluid/particles", "sensor_msgs/msg/PointCloud2", typestore=ts)
    for t, b in raw:
        w.write(conn, t, b)
with AnyReader([bag], default_typestore=ts) as r:
    msgs = [r.deserialize(data, c.msgtype) for c, _, data in r.messages()]
check(len(msgs) == len(raw), f"rosbags bag reads back {len(msgs)} of {len(raw)}")
m = msgs[-1] if msgs else None
check(m is not None and m.height == 1 and m.width > 0 and [f.name for f in m.fields] == ["x", "y", "z", "speed"]
      and len(m.data) == m.row_step and m.header.frame_id == "world", "decodes as PointCloud2 with our layout")
node.destroy_node()

# (2) the node's own bag, complete once the node has shut down cleanly
check(stop_node(), "node stops on SIGTERM")
own = work / "bag"
check((own / "metadata.yaml").exists() and (own / "bag_0.mcap").exists(), f"bag directory layout ({sorted(os.listdir(own)) if own.exists() else None})")
with AnyReader([own], default_typestore=ts) as r:
    conns = {c.topic: c for c in r.connections}
    check(set(conns) == {"/fluid/particles", "/fluid/stats"}, f"two topics ({sorted(conns)})")
    check(conns.get("/fluid/stats") is not None and conns["/fluid/stats"].msgtype == "sph_fluid_msgs/msg/FluidStats", "stats type")
    clouds, stats = [], []
    for c, t, data in r.messages():
        msg = r.deserialize(data, c.msgtype)
        (clouds if c.topic == "/fluid/particles" else stats).append(msg)
    meta_count = sum(c.msgcount for c in r.connections)
print(f"INFO built-in bag: {len(clouds)} clouds, {len(stats)} stats")
check(len(clouds) > 20 and len(clouds) == len(stats) == meta_count // 2, f"one cloud per stats message ({len(clouds)}, {len(stats)}, metadata {meta_count})")
frames = [s.frame for s in stats]
check(frames == list(range(1, len(frames) + 1)), f"every frame present: 1..{len(frames)} ({frames[:3]}...{frames[-3:]})")
check(all(c.width == s.published_points and c.header.stamp == s.header.stamp for c, s in zip(clouds, stats)),
      "each cloud matches its stats (width, stamp)")
finish()
