"""pause and reset answer within 100 ms while the solver is in the middle of a long step.

The node runs the default scene (25 000 particles) on the CPU backend, about a second per step
on 2 cores, so a call made at a random moment lands inside a step; without interruption its
answer would wait for the step's end (half a second on average). Each call is timed from the
request to the response, as the caller sees it.
"""
import os
import time

from std_srvs.srv import SetBool, Trigger

from sph_fluid_msgs.msg import FluidStats

from common import NODE, call, check, finish, spin_for, spin_until, start, wait_service

node = start("latency_check")
pause = node.create_client(SetBool, f"{NODE}/pause")
reset = node.create_client(Trigger, f"{NODE}/reset")
check(wait_service(node, pause, timeout=60) and wait_service(node, reset, timeout=60), "pause and reset are served")
spin_for(node, 2.0)  # the solver is stepping


def timed(client, req):
    t0 = time.monotonic()
    r = call(node, client.call_async(req), timeout=30)
    return r, time.monotonic() - t0


took = []
for k in range(4):
    r, dt = timed(pause, SetBool.Request(data=True))
    check(r is not None and r.success and r.message == "paused", f"pause {k}: {r and r.message!r} in {dt * 1e3:.0f} ms")
    took.append(dt)
    spin_for(node, 0.3)
    r, dt = timed(pause, SetBool.Request(data=False))
    check(r is not None and r.success and r.message == "resumed", f"resume {k}: {r and r.message!r} in {dt * 1e3:.0f} ms")
    took.append(dt)
    spin_for(node, 0.7 + 0.13 * k)  # a step is running again
r, dt = timed(reset, Trigger.Request())
check(r is not None and r.success and r.message.startswith("reset after"), f"reset: {r and r.message!r} in {dt * 1e3:.0f} ms")
took.append(dt)
check(max(took) <= 0.1, f"every answer within 100 ms (slowest {max(took) * 1e3:.0f} ms)")
# an interrupted step is taken again: left alone, the solver goes on stepping
stats = []
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 10)
check(spin_until(node, lambda: any(m.steps >= 2 for m in stats), timeout=30),
      f"the solver steps on after the commands ({stats[-1].steps if stats else 'no'} steps)")
with open(os.environ["NODE_LOG"]) as f:
    status = [line for line in f if "x real time, " in line and " particles on " in line]
check(len(status) >= 1, f"a status line on the console every 5 s ({len(status)}: {status[-1:]})")
node.destroy_node()
finish()
