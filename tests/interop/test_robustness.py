"""Robustness: 50 parameter sets per second for 10 s (viscosity, cloud fields, an emitter's speed)
while an rclpy subscriber checks that the cloud rate holds within 10 % of publish_rate (30 Hz);
the harness fails the case if the node log shows a panic. Node: 2 cm spacing."""
import os
import time

from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import qos_profile_parameters
from sensor_msgs.msg import PointCloud2

from common import NODE, call, check, finish, spin_until, start

import rclpy

node = start("robustness_check")
# rclcpp serves and calls parameters with rmw_qos_profile_parameters (keep-last 1000); rclpy's
# client default keeps 10 responses, which a 50 Hz burst overflows on this 2-core machine.
client = AsyncParameterClient(node, NODE, qos_profile=qos_profile_parameters)
clouds = []
node.create_subscription(PointCloud2, "/fluid/particles", lambda m: clouds.append(time.monotonic()), 10)
check(client.wait_for_services(timeout_sec=20.0), "parameter services")
check(spin_until(node, lambda: len(clouds) >= 10), "clouds flowing")
r = call(node, client.set_parameters_atomically([Parameter("emitters", value=["n"]),
                                                 Parameter("emitters.n.position", value=[0.7, 0.1, 0.4])]))
check(r is not None and r.result.successful, "an emitter to change")
sets = [
    lambda i: [Parameter("viscosity", value=1e-6 * (1 + i % 7))],
    lambda i: [Parameter("cloud_fields", value=["x", "y", "z"] + (["speed"] if i % 2 else ["density"]))],
    lambda i: [Parameter("emitters.n.speed", value=0.5 + 0.1 * (i % 5))],
    lambda i: [Parameter("viscosity", value=-1.0)],  # rejected: out of range
]
futures, sent = [], 0
t0 = time.monotonic()
k0 = len(clouds)
while time.monotonic() - t0 < 10.0:
    target = t0 + sent / 50.0
    while time.monotonic() < target:
        rclpy.spin_once(node, timeout_sec=max(0.0, target - time.monotonic()))
    futures.append(client.set_parameters(sets[sent % len(sets)](sent)))
    sent += 1
t1 = time.monotonic()
window = [t for t in clouds[k0:] if t0 <= t <= t1]
rate = (len(window) - 1) / (window[-1] - window[0]) if len(window) > 2 else 0.0
spin_until(node, lambda: all(f.done() for f in futures), timeout=15)
done = [f.result() for f in futures if f.done() and f.result() is not None]
ok = sum(1 for d in done for x in d.results if x.successful)
rejected = sum(1 for d in done for x in d.results if not x.successful)
lost = [i for i, f in enumerate(futures) if not (f.done() and f.result() is not None)]
print(f"INFO unanswered: {lost[:40]}")
print(f"INFO sent {sent} sets in {t1 - t0:.2f} s, {len(done)} answered ({ok} accepted, {rejected} rejected), cloud rate {rate:.2f} Hz")
check(sent >= 495, f"50 sets/s for 10 s ({sent})")
check(len(done) == sent, f"every set answered ({len(done)}/{sent})")
check(rejected == sent // 4, f"exactly the out-of-range sets rejected ({rejected})")
check(27.0 <= rate <= 33.0, f"cloud rate within 10 % of 30 Hz during the load ({rate:.2f} Hz)")
pid = int(os.environ["NODE_PID"])
check(os.path.exists(f"/proc/{pid}"), "node still running")
node.destroy_node()
finish()
