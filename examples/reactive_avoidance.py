"""Reactive avoidance: what is there is avoided, nothing is taught (NEO's QP on Baxter).

The same line as the thesis's Figure 3.2, in a cluttered scene: the thesis's ball beside the forearm,
a ball falling onto the elbow and a pole beside the hand's path. Along the line the QP resolver keeps every link at
least d_s = 5 cm from everything (NEO's velocity dampers, Haviland & Corke 2021), with the clearance
gradient in its cost so that it moves away before a damper has to stop it; the uncontrolled arm
(k1 = 0) goes through the ball.

Then both arms carry a box: the right hand keeps its pose relative to the left hand (loop.Relative)
while the left one moves it; each arm is a moving obstacle of the other.

Run:  python examples/reactive_avoidance.py
"""

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Clearance, Controller
from baxter_redundancy.geometry import Capsule, Obstacle, ProximityModel, Scene, Sphere
from baxter_redundancy.loop import ArmPlan, Line, PointToPoint, Relative, run, run_arms
from baxter_redundancy.sim import SimulatedBaxter

left, right = br.baxter.left_arm(), br.baxter.right_arm()
q0 = left.pose("thesis_start")
scene = Scene(
    [
        Obstacle("ball", Sphere([0.50, 0.45, 0.52], 0.05)),  # in {B} (m)
        Obstacle("falling", Sphere([0.44, 0.34, 1.06], 0.05), velocity=[0.0, 0.0, -0.12]),
        Obstacle("pole", Capsule([0.60, 0.62, -0.20], [0.60, 0.62, 0.25], 0.03)),
    ]
)
line = Line.along(left, q0, axis="y", frame="body", speed=0.05, duration=4.0)
recorder = ProximityModel(left, scene, body=False, self_collision=False, influence=10.0)


def clearance(arm, Q, t):
    """Smallest distance (m) of the links to the scene at each sample's time, (N,)."""
    return np.array([recorder.compute(q, ti).d.min() for q, ti in zip(Q, t, strict=True)])


def drive(**kw):
    ctl = Controller(left, kp=5.0, ko=5.0, dt=0.01, **kw)
    return run(SimulatedBaxter({"left": q0}), ctl, line, obstacle_distance=clearance)


plain = drive()
prox = ProximityModel(left, scene)  # the scene, Baxter's body and the arm's own links, within 0.3 m
qp = drive(resolver="qp", proximity=prox, objective=Clearance(prox), k1=30.0)
for name, r in (("k1 = 0", plain), ("QP", qp)):
    print(
        f"{name:7s} min clearance {np.min(r.obstacle_distance) * 1e3:+6.1f} mm, path error {r.max_position_error * 1e3:.2f} mm"
    )
# d_s holds along the line; after it the arm holds its pose with the QP's collision rows while the
# ball keeps falling (up to 2 s), then comes to rest: the ball gets closer than d_s, never touches
during = np.asarray(qp.t) <= line.duration
assert np.min(plain.obstacle_distance) < 0 < 0.049 < np.min(np.asarray(qp.obstacle_distance)[during])
assert np.min(qp.obstacle_distance) > 0
assert qp.max_position_error < 5e-3  # the benchmark's success bound

# carrying a box: the left hand moves it 15 cm forward and 10 cm up, the right hand keeps the grasp
qr0 = np.radians([45.0, -45.0, 0.0, 90.0, 0.0, -45.0, 0.0])  # the mirror of the thesis start
T_goal = left.fk(q0, frame="body")
T_goal[:3, 3] += [0.15, 0.0, 0.10]
T_goal = np.linalg.solve(left.T_body_base, T_goal)  # in the left arm's {0}
carry = Relative.hold("left", left, q0, right, qr0, duration=3.0)
res = run_arms(
    SimulatedBaxter({"left": q0, "right": qr0}),
    [
        ArmPlan("left", Controller(left, kp=5.0, ko=5.0, dt=0.01), PointToPoint(left.fk(q0), T_goal, 3.0)),
        ArmPlan("right", Controller(right, kp=5.0, ko=5.0, dt=0.01), carry),
    ],
)
err = res["right"].stats["max_relative_position_error_m"]
print(f"carry   the hands' relative position held within {err * 1e3:.2f} mm")
assert err < 1e-3
