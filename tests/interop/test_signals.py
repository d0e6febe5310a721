"""SIGINT and SIGTERM each end the node within 1 s while a long step runs.

The node runs the default scene (25 000 particles) on the CPU backend, about a second per step
on 2 cores; the signal comes 1 s after the node is up, while it steps. The CPU step is
interrupted at its next pass, and shutdown waits at most 300 ms for the solver thread in any
case. The node's name (`sig_int` or `sig_term`, from tests/interop.rs) picks the signal, so one
script serves both cases.
"""
import os
import signal
import time

from common import NODE, check, finish, stop_node

log = os.environ["NODE_LOG"]
sig = signal.SIGINT if NODE.endswith("int") else signal.SIGTERM


def up():
    with open(log) as f:
        return " up: " in f.read()


deadline = time.monotonic() + 60
while not up() and time.monotonic() < deadline:
    time.sleep(0.05)
check(up(), "the node is up")
time.sleep(1.0)
with open(log) as f:
    text = f.read()
check("shutting down" not in text, "the node is still running")
t0 = time.monotonic()
gone = stop_node(timeout=10.0, sig=sig)
took = time.monotonic() - t0
check(gone and took <= 1.0, f"{sig.name} ends the node in {took:.2f} s (at most 1 s)")
with open(log) as f:
    text = f.read()
check("shutting down" in text, "the node logs its shutdown")
finish()
