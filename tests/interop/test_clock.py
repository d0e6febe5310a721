"""The node drives simulated time (publish_clock:=true, use_sim_time:=true): rosgraph_msgs/Clock
on /clock carries the solver's time, and clouds and stats are stamped with it."""
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

from sph_fluid_msgs.msg import FluidStats
from common import check, finish, spin_until, stamp_s, start

node = start("clock_check")
clocks, clouds, stats = [], [], []
node.create_subscription(Clock, "/clock", clocks.append, 10)
node.create_subscription(PointCloud2, "/fluid/particles", clouds.append, 10)
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 10)
check(spin_until(node, lambda: len(clocks) >= 5 and len(stats) >= 5 and len(clouds) >= 3), "/clock, clouds and stats")
c = [x.clock.sec + x.clock.nanosec * 1e-9 for x in clocks]
check(c[-1] < 100 and all(b >= a for a, b in zip(c, c[1:])), f"/clock is simulated time since start ({c[-1]:.3f} s), never back")
check(spin_until(node, lambda: clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9 > c[0], timeout=15), "/clock advances")
s = stats[-1]
check(abs(stamp_s(s.header) - s.sim_time) < 1e-6, f"stats stamped with sim time ({stamp_s(s.header):.6f} vs {s.sim_time:.6f})")
check(stamp_s(clouds[-1].header) < 100, f"clouds stamped with sim time ({stamp_s(clouds[-1].header):.3f})")
node.destroy_node()
finish()
