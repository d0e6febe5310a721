"""The baseline: an rclpy publisher of PointCloud2 (Fast DDS, whatever transport the
environment picks; test_large_cloud.py forces UDPv4) sending POINTS points (x, y, z, speed) at
RATE Hz, reliable, depth 5, until SIGTERM.

    cloud_source.py TOPIC POINTS RATE
"""
import signal
import sys

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2, PointField

topic, points, rate = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = Node("cloud_source")
pub = node.create_publisher(PointCloud2, topic, QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
m = PointCloud2()
m.header.frame_id = "world"
m.height, m.width = 1, points
m.fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
            for k, n in enumerate(["x", "y", "z", "speed"])]
m.point_step, m.row_step, m.is_dense = 16, 16 * points, True
m.data = np.random.default_rng(0).random(4 * points, dtype=np.float32).tobytes()


def tick():
    m.header.stamp = node.get_clock().now().to_msg()
    pub.publish(m)


node.create_timer(1.0 / rate, tick)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
rclpy.spin(node)
