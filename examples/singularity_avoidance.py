"""Singularity avoidance by null-space motion (thesis Figure 3.1).

The left arm starts at the thesis pose and moves its hand 0.44 m along Y of Baxter's body
frame {B} (0.1 m/s for 4.4 s). Plain pseudo-inverse control (k1 = 0) takes the arm towards
the edge of its workspace and its manipulability w falls; with the null-space term
k1 (I - J+ J) xi, xi = dw/dq (3.3), (3.5), the arm uses its redundant degree of freedom to
keep w higher while the hand follows the same line.

Run:  python examples/singularity_avoidance.py
"""

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.loop import Line, run
from baxter_redundancy.sim import SimulatedBaxter

arm = br.baxter.left_arm()  # the hand frame {7} is the tool
q0 = arm.pose("thesis_start")  # [-pi/4, -pi/4, 0, pi/2, 0, -pi/4, 0] rad

min_w = {}
for k1 in (0.0, 20.0):
    robot = SimulatedBaxter({"left": q0})  # a fresh simulated robot per run, at q0
    line = Line.along(arm, q0, axis="y", frame="body", speed=0.1, duration=4.4)
    ctl = Controller(arm, objective=Manipulability(), k1=k1, kp=10.0, ko=10.0, dt=0.01)
    res = run(robot, ctl, line)  # 100 Hz closed loop; a Result with w(t), errors, events
    assert res.stats["ok"], res.stats["reason"]  # the hand stayed on the line (within 1 cm, 0.05 rad)
    min_w[k1] = res.min_w
    print(
        f"k1 = {k1:4g}: w from {res.w[0]:.4f}, min w = {res.min_w:.4f}, "
        f"max path error = {1e3 * res.max_position_error:.3f} mm"
    )

gain = min_w[20.0] / min_w[0.0] - 1.0
print(f"min w grows by {100 * gain:.1f} % with k1 = 20")
assert min_w[20.0] > 1.05 * min_w[0.0]  # the null-space term keeps the arm away from the singularity
