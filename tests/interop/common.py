"""Helpers shared by the interop scripts (rclpy peers of the Rust node).

Every script runs inside the private network namespace set up by interop/run.sh, with
RMW_IMPLEMENTATION=rmw_fastrtps_cpp, a private ROS_DOMAIN_ID and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Every wait is bounded.
"""
import os
import sys
import time

import rclpy
from rclpy.node import Node

NODE = os.environ.get("PROBE_NODE", "/sim/fluid")  # fully qualified name of the Rust node
POINTS = int(os.environ.get("PROBE_POINTS", "1000"))
TIMEOUT = float(os.environ.get("PROBE_TIMEOUT", "15"))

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
    """rclpy.init + a node; asserts the environment the harness promises."""
    for var, want in (("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
                      ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")):
        if os.environ.get(var) != want:
            print(f"refusing to run: {var} must be {want}", flush=True)
            sys.exit(2)
    rclpy.init()
    return Node(name)


def spin_until(node, pred, timeout=TIMEOUT, step=0.05):
    """Spin until pred() is true or timeout; returns pred()."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        rclpy.spin_once(node, timeout_sec=step)
    return pred()


def spin_for(node, seconds, step=0.02):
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
