"""Helpers shared by the interop scripts (real rclpy peers of the Rust node).

Every script runs inside the private network namespace that tests/interop.rs (or run_one.sh)
creates, started by harness.sh with RMW_IMPLEMENTATION=rmw_fastrtps_cpp, a ROS_DOMAIN_ID of
its own and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Every wait polls with a timeout.
"""
import os
import signal
import sys
import time

import rclpy
from rclpy.node import Node

NODE = os.environ.get("SPH_NODE", "/sph_fluid")  # fully qualified name of the Rust node
TIMEOUT = float(os.environ.get("SPH_TIMEOUT", "20"))
# The default scene's domain (launch_scripts/scenes/dam_break.yaml)
DOMAIN = ((0.0, 0.0, 0.0), (1.0, 0.2, 0.6))

_failures = []


def check(cond, what):
    """Record one check; print PASS/FAIL."""
    print(("PASS " if cond else "FAIL ") + what, flush=True)
    if not cond:
        _failures.append(what)
    return cond


def finish():
    if _failures:
        print(f"{len(_failures)} check(s) failed: {_failures}", flush=True)
        sys.exit(1)
    print("all checks passed", flush=True)
    sys.exit(0)


def start(name):
    """rclpy.init + a node; refuses to run without the environment the harness promises."""
    for var, want in (("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"), ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")):
        if os.environ.get(var) != want:
            print(f"refusing to run: {var} must be {want}", flush=True)
            sys.exit(2)
    rclpy.init()
    return Node(name)


def spin_until(node, pred, timeout=TIMEOUT, step=0.02):
    """Spin until pred() is true or timeout; returns pred()."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        rclpy.spin_once(node, timeout_sec=step)
    return pred()


def spin_for(node, seconds, step=0.01):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=step)


def call(node, future, timeout=TIMEOUT):
    """Wait for a service future; returns the result or None on timeout."""
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    return future.result() if future.done() else None


def wait_service(node, client, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if client.wait_for_service(timeout_sec=0.2):
            return True
        rclpy.spin_once(node, timeout_sec=0.0)
    return False


def stop_node(timeout=10.0, sig=signal.SIGTERM):
    """Send `sig` to the Rust node (NODE_PID from the harness) and wait until it has exited."""
    pid = int(os.environ["NODE_PID"])
    os.kill(pid, sig)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # a zombie of the harness' shell still answers kill -0; read its state
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split()[2] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


def stamp_s(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9
