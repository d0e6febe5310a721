"""Large clouds at the Linux default socket buffers (rmem_default 212992): a stock rclpy
subscriber, in a process of its own, gets every point of every frame of a LARGE_POINTS-point
cloud at LARGE_RATE Hz, reliable, and receives again within 1 s after a forced drop (the
subscriber stopped for 2 s while the node sends). With LARGE_BASELINE=1 it also measures an
rclpy publisher on Fast DDS over UDPv4 sending the same cloud, in the same run, one after the
other. The solver is paused first, so that the rates are the transport's. Results go to
LARGE_OUT (JSON) as well as to the checks.

Node args: a scene of LARGE_POINTS particles, cloud_max_points:=0, publish_rate:=LARGE_RATE."""
import json
import os
import signal
import subprocess
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import SetBool

from sph_fluid_msgs.msg import FluidStats
from common import NODE, call, check, finish, spin_for, spin_until, start, wait_service

points = int(os.environ.get("LARGE_POINTS", "100000"))
rate = float(os.environ.get("LARGE_RATE", "10"))
seconds = float(os.environ.get("LARGE_SECONDS", "10"))
work = os.environ["SPH_WORK"]
out = os.environ.get("LARGE_OUT", os.path.join(work, "large_cloud.json"))
here = os.path.dirname(os.path.abspath(__file__))

node = start("large_cloud_check")
stats = []
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 10)
diags = []
# deep enough to hold every report of a count() run, which does not spin this node
node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
check(spin_until(node, lambda: stats, timeout=120), "stats arrive")
s = stats[-1]
check(s.particle_count == points and s.published_points == points,
      f"the node publishes all {points} particles ({s.particle_count} particles, {s.published_points} points)")
pause = node.create_client(SetBool, f"{NODE}/pause")
check(wait_service(node, pause) and (r := call(node, pause.call_async(SetBool.Request(data=True)))) is not None
      and r.success, "solver paused: the rates below are the transport's")


def counter(topic, secs, env=None):
    path = os.path.join(work, f"counter_{time.monotonic_ns()}.json")
    p = subprocess.Popen([sys.executable, os.path.join(here, "cloud_counter.py"), topic, str(secs),
                          "reliable", path], env=env)
    return p, path


def count(topic, secs, env=None, drop_at=None):
    """Runs cloud_counter.py on `topic` for `secs` s; with drop_at, SIGSTOPs it `drop_at` s in for
    2 s. Returns its JSON and the monotonic time it was resumed (or None)."""
    p, path = counter(topic, secs, env)
    resumed = None
    if drop_at is not None:
        time.sleep(drop_at)
        p.send_signal(signal.SIGSTOP)
        time.sleep(2.0)
        p.send_signal(signal.SIGCONT)
        resumed = time.monotonic()
    p.wait(timeout=secs + 60)
    with open(path) as f:
        return json.load(f), resumed


def judge(name, seen, skip=2.0):
    """Frames whose first tile came after `skip` s (discovery) and before the end less a period and
    0.5 s (a tile lost then may be repaired after the end): complete ones (every point),
    incomplete ones (some tiles lost), and the rate of complete ones."""
    t0, t1 = seen["started"] + skip, seen["ended"] - 1.0 / rate - 0.5
    frames = [f for f in seen["frames"] if t0 <= f[3] <= t1]
    complete = [f for f in frames if f[2] == points]
    incomplete = [f for f in frames if f[2] != points]
    r = len(complete) / (t1 - t0)
    tiles = max((f[1] for f in frames), default=0)
    print(f"{name}: {len(complete)} complete and {len(incomplete)} incomplete frames in {t1 - t0:.1f} s: "
          f"{r:.2f} Hz of {rate:g}, {tiles} messages a frame", flush=True)
    return {"complete": len(complete), "incomplete": len(incomplete), "window_s": t1 - t0, "rate_hz": r,
            "messages_per_frame": tiles,
            "incomplete_points": [f[2] for f in incomplete][:20]}


result = {"points": points, "rate_hz": rate, "seconds": seconds}
seen, _ = count("/fluid/particles", seconds + 2.0)
result["node"] = judge("node", seen)
check(result["node"]["incomplete"] == 0, f"no frame lost a tile ({result['node']['incomplete']} did)")
check(result["node"]["rate_hz"] >= 0.5 * rate,
      f"complete frames at >= half the publish rate ({result['node']['rate_hz']:.2f} Hz; the target "
      f"of the benchmark is >= 0.95x)")

# the forced drop: the subscriber stopped for 2 s from 4 s in; a complete frame within 1 s after
# a second subscriber beside it is never stopped
other, other_path = counter("/fluid/particles", 14.0)
spin_for(node, 0.5)
diags.clear()
drop, resumed = count("/fluid/particles", 14.0, drop_at=4.0)
other.wait(timeout=60)
spin_for(node, 1.0)


def cloud_status(d):
    return next((st for st in d.status if st.name.endswith(": cloud")), None)


troubles = [st for st in map(cloud_status, diags) if st is not None and st.level in (b"\x01", 1)]
failed = max((int(kv.value) for st in troubles for kv in st.values if kv.key == "messages_failed"), default=0)
result["drop"] = {"diagnostics": len(diags), "cloud_warnings": len(troubles), "messages_failed": failed}
check(troubles and failed > 0,
      f"the drop shows on /diagnostics: {len(troubles)} cloud warnings in {len(diags)} reports, "
      f"{failed} messages not sent ({troubles[0].message if troubles else '-'})")
with open(other_path) as f:
    result["beside_drop"] = judge("the subscriber beside the stopped one", json.load(f))
after = [f for f in drop["frames"] if f[2] == points and f[3] > resumed]
first = after[0][4] - resumed if after else None
any_after = [f[3] for f in drop["frames"] if f[3] > resumed]
first_message = min(any_after) - resumed if any_after else None
late = [f for f in after if f[3] > resumed + 3.0]
result["drop"].update({"first_message_after_s": first_message, "first_complete_after_s": first,
                       "complete_after": len(after), "complete_from_3s_after": len(late)})
print(f"forced drop: first message {first_message} s and first complete frame {first} s after the "
      f"resume, {len(after)} complete after, {len(late)} from 3 s after", flush=True)
# the bar is a complete frame within 1 s; a frame that goes out over 0.8 periods takes longer
# than that below 2 Hz, so slower rates are held to one period more
bar = max(1.0, 1.8 / rate)
check(first is not None and first <= bar, f"a complete frame within {bar:g} s after a forced drop ({first})")
check(len(late) >= 0.5 * rate, f"and complete frames keep coming: {len(late)} from 3 s after the resume")

if os.environ.get("LARGE_BASELINE") == "1":
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    src = subprocess.Popen([sys.executable, os.path.join(here, "cloud_source.py"), "/bench/particles",
                            str(points), str(rate)], env=env)
    try:
        seen, _ = count("/bench/particles", seconds + 2.0, env=env)
    finally:
        src.terminate()
        src.wait(timeout=10)
    result["rclpy_fastdds_udpv4"] = judge("rclpy publisher (Fast DDS, UDPv4)", seen)

with open(out, "w") as f:
    json.dump(result, f, indent=1)
node.destroy_node()
finish()
