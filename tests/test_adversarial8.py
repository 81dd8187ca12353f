"""Eighth adversarial pass: the reactive self-motion scan (planning.SelfMotionScan, ``[controller] scan``).

Each test failed before its fix (the commit says how it was checked).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.experiments.config import validate
from baxter_redundancy.experiments.runner import build_controller
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


def _ref(q: NDArray[np.float64]) -> NDArray[np.float64]:
    T = ARM.fk(q)
    ref = np.zeros(18)
    ref[:3], ref[3:12] = T[:3, 3], T[:3, :3].ravel()
    return ref


def test_a_posture_a_rounding_error_past_a_limit_does_not_raise_in_the_step() -> None:
    """The scan took the present pose with ``arm.fk(q)`` (limits checked): a measured q 1e-12 rad past
    a joint limit (a real arm's encoders, a simulator's integration) raised JointLimitError inside the
    control step, where QP + clearance alone steps on."""
    q = ARM.pose("thesis_start").copy()
    for scan in (False, True):
        cfg = validate({"controller": {"resolver": "qp", "objective": "clearance", "k1": 30.0, "scan": scan}})
        ctl = build_controller(ARM, cfg)
        out = np.zeros(7 + 64)
        ctl.observe(0.0)
        ctl.step_into(q, _ref(q), out)  # traced at a posture within the limits
        q2 = q.copy()
        q2[0] = ARM.upper[0] + 1e-12
        ctl.observe(0.05)  # a scan is due
        ctl.step_into(q2, _ref(q), out)
        assert np.all(np.isfinite(out[:7])) and np.abs(out[:7]).max() < 2.0
