"""A stock rclpy subscriber of one cloud topic, in a process of its own with the default socket
buffers: for every header stamp it counts the messages (tiles) and points that came and when,
and writes that as JSON when its time is up or on SIGTERM. Started by test_large_cloud.py.

    cloud_counter.py TOPIC SECONDS reliable|best_effort OUT.json

COUNTER_DEPTH sets its queue (default 10, what a user writes).
"""
import json
import os
import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2

topic, seconds, reliability, out = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
rclpy.init()
node = Node(f"cloud_counter_{os.getpid()}")
frames = {}  # stamp (ns) -> [tiles, points, first arrival, last arrival] (time.monotonic)


def on_cloud(m):
    now = time.monotonic()
    k = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
    f = frames.setdefault(k, [0, 0, now, now])
    f[0] += 1
    f[1] += m.width
    f[3] = now


policy = ReliabilityPolicy.RELIABLE if reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT
# what a user writes: depth 10
node.create_subscription(PointCloud2, topic, on_cloud, QoSProfile(depth=int(os.environ.get("COUNTER_DEPTH", "10")), reliability=policy))
stop = []
signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
started = time.monotonic()
end = started + seconds
while time.monotonic() < end and not stop:
    rclpy.spin_once(node, timeout_sec=0.05)
with open(out + ".tmp", "w") as f:
    json.dump({"topic": topic, "started": started, "ended": time.monotonic(),
               "frames": [[k, *v] for k, v in sorted(frames.items())]}, f)
os.replace(out + ".tmp", out)
