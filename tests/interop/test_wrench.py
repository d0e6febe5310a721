"""What a controller reads for a body in the liquid, for buoyancy.yaml at 2 cm: a box held fixed
under water. fluid/bodies/box/wrench (geometry_msgs/WrenchStamped, the obstacle's name) arrives with each
cloud, with the cloud's frame and stamp. Once the tank has settled, the force is the box's
buoyancy, rho g V upwards, with no sideways part, and the torque is the one about the frame's
origin (c x F, c the box's centre). A scene has one wrench topic per obstacle and no more."""
from geometry_msgs.msg import WrenchStamped

from sph_fluid_msgs.msg import FluidStats
from common import check, finish, spin_until, stamp_s, start

BOX = ((0.06, 0.06, 0.06), (0.14, 0.14, 0.12))
C = [0.5 * (BOX[0][a] + BOX[1][a]) for a in range(3)]
V = (BOX[1][0] - BOX[0][0]) * (BOX[1][1] - BOX[0][1]) * (BOX[1][2] - BOX[0][2])
RHO_G_V = 1000.0 * 9.81 * V
SETTLED = 1.0  # simulated seconds before the force is averaged

node = start("wrench_check")
wrenches, stats = [], []
topic = "/fluid/bodies/box/wrench"
node.create_subscription(WrenchStamped, topic, wrenches.append, 10)
node.create_subscription(FluidStats, "/fluid/stats", stats.append, 10)
ok = spin_until(node, lambda: len(stats) >= 2 and stats[-1].sim_time > SETTLED + 0.5, timeout=240)
check(ok, f"the tank runs past {SETTLED + 0.5} s ({stats[-1].sim_time if stats else None} s)")
topics = dict(node.get_topic_names_and_types())
check(topics.get(topic) == ["geometry_msgs/msg/WrenchStamped"], f"{topic} is a WrenchStamped ({topics.get(topic)})")
others = sorted(t for t in topics if t.startswith("/fluid/bodies/") and t != topic)
check(not others, f"one obstacle, one wrench topic ({others})")
by_stamp = {stamp_s(s.header): s for s in stats}
late = [(w, by_stamp[stamp_s(w.header)]) for w in wrenches if stamp_s(w.header) in by_stamp]
check(len(late) >= 3, f"wrenches carry their cloud's stamp ({len(late)} of {len(wrenches)} matched)")
check(all(w.header.frame_id == s.header.frame_id for w, s in late), "and its frame_id")
late = [w.wrench for w, s in late if s.sim_time >= SETTLED]
check(len(late) >= 3, f"wrenches after {SETTLED} s ({len(late)})")
if late:
    mean = lambda f: sum(f(w) for w in late) / len(late)
    fx, fy, fz = mean(lambda w: w.force.x), mean(lambda w: w.force.y), mean(lambda w: w.force.z)
    check(abs(fz - RHO_G_V) <= 0.1 * RHO_G_V, f"buoyancy rho g V within 10 % ({fz:.3f} N vs {RHO_G_V:.3f} N)")
    check(abs(fx) <= 0.03 * RHO_G_V and abs(fy) <= 0.03 * RHO_G_V, f"no sideways force ({fx:.4f}, {fy:.4f} N)")
    tx, ty = mean(lambda w: w.torque.x), mean(lambda w: w.torque.y)
    want = (C[1] * fz - C[2] * fy, C[2] * fx - C[0] * fz)
    check(abs(tx - want[0]) <= 0.05 * abs(want[0]) and abs(ty - want[1]) <= 0.05 * abs(want[1]),
          f"torque about the frame's origin, c x F ({tx:.4f}, {ty:.4f} vs {want[0]:.4f}, {want[1]:.4f} N m)")
node.destroy_node()
finish()
