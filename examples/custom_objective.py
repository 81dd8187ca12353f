"""A null-space objective of your own: keep the elbow high.

Any scalar p(q) with its gradient xi = dp/dq can drive the null-space term of (3.3),
qdot = J+ rdot_M + (I - J+ J) k1 xi: subclass ``control.Objective`` with ``value`` and
``gradient`` (numpy, batched over configurations (..., 7)) and pass it to the Controller.
Here p is the height (m) of the elbow, the origin of frame {4} on the e1 axis, above the
body frame {B}: a posture objective that keeps the elbow up and out of the way, e.g. of a
table under the arm, while the hand follows its path. Built-in objectives run inside the
compiled control step; a Python one is evaluated at every step (slower, still real time).

Run:  python examples/custom_objective.py
"""

import numpy as np
from numpy.typing import ArrayLike, NDArray

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Objective
from baxter_redundancy.loop import Line, run
from baxter_redundancy.sim import SimulatedBaxter
from baxter_redundancy.testing import check_objective

ELBOW = 4  # frame {4}: its origin lies on the e1 (elbow) axis


class ElbowHeight(Objective):
    """p(q) = z of the elbow (m) in {B}; xi = dp/dq (rad^-1 m)."""

    name = "elbow_height"

    def value(self, arm: br.Arm, q: ArrayLike) -> NDArray[np.float64]:
        F = arm.frames(q, frame="body", check_limits=False)  # (..., 8, 4, 4): frames {0}..{7}
        return F[..., ELBOW, 2, 3]  # (...)

    def gradient(self, arm: br.Arm, q: ArrayLike) -> NDArray[np.float64]:
        # A revolute joint i turns every frame after it about its axis z_i (through p_i), so the
        # point p of {4} moves at z_i x (p - p_i) per rad of joint i (i = 1..3; joints 4..7 are
        # beyond the elbow and do not move it). The height's derivative is that velocity's z.
        F = arm.frames(q, frame="body", check_limits=False)
        z = F[..., 1:ELBOW, :3, 2]  # (..., 3, 3) joint axes z_1..z_3
        r = F[..., ELBOW, None, :3, 3] - F[..., 1:ELBOW, :3, 3]  # (..., 3, 3) p - p_i
        xi = np.zeros(np.shape(q))  # (..., 7)
        xi[..., : ELBOW - 1] = np.cross(z, r)[..., 2]
        return xi


arm = br.baxter.left_arm()
elbow = ElbowHeight()
# The contract every objective must pass (baxter_redundancy.testing): the gradient against
# finite differences at random configurations, batched = one at a time, finite at singular
# and at-limit configurations. It raises ContractError naming what failed.
report = check_objective(elbow, arm)
print(
    f"gradient check: |xi - finite differences| <= {report.max_gradient_error:.1e} "
    f"at {report.configurations} configurations"
)

# The thesis line, 0.2 m along Y of {B} at 0.05 m/s, from a posture with the elbow rolled
# down: the hand (to 1 mm) where the thesis start posture puts it, found on its self-motion
# (see ik_self_motion.py). The thesis start posture itself has its elbow at the top already.
q0 = np.radians([-87.4, -8.1, 74.7, 85.2, -6.6, -42.6, -68.4])
line = Line.along(arm, q0, axis="y", frame="body", speed=0.05, duration=4.0)
height = {}
for k1 in (0.0, 2.0):
    ctl = Controller(arm, objective=elbow, k1=k1, kp=5.0, ko=5.0, dt=0.01)
    res = run(SimulatedBaxter({"left": q0}), ctl, line)
    assert res.stats["ok"], res.stats["reason"]  # the hand stays on the line either way
    height[k1] = res.objective  # p(q) at every sample: the elbow height (m)
    print(
        f"k1 = {k1:g}: elbow height {res.objective[0]:.3f} m -> {res.objective[-1]:.3f} m "
        f"(min {res.objective.min():.3f} m), max path error = {1e3 * res.max_position_error:.3f} mm"
    )

assert height[0.0][-1] < height[0.0][0]  # without it the elbow sinks as the hand moves out
assert height[2.0].min() >= height[2.0][0] - 1e-6  # with it the elbow never sinks below its start
assert height[2.0][-1] > height[0.0][-1] + 0.05  # and ends more than 5 cm higher
