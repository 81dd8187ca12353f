"""Eighth adversarial pass: the reactive self-motion scan (planning.SelfMotionScan, ``[controller] scan``).

Each test failed before its fix (the commit says how it was checked).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.experiments.config import validate
from baxter_redundancy.experiments.runner import build_controller
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.kinematics.ik import pose_errors
from baxter_redundancy.planning import SelfMotionScan
from baxter_redundancy.robots import baxter, xarm7

ARM = baxter.left_arm()


class _Rigged(SelfMotionScan):
    """A scan whose distances are set per sample relative to the arm's nearest sample j:
    ``layout(j, M) -> d (M,)`` (m); the walk and the waypoint are the code under test."""

    layout: object = None
    q_arm: NDArray[np.float64] | None = None

    def _distances(self, Q: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        j = int(np.argmin(np.sum((Q - self.q_arm) ** 2, axis=1)))
        return self.layout(j, Q.shape[0])  # type: ignore[operator]


def _nearest(Q: NDArray[np.float64], x: NDArray[np.float64]) -> int:
    return int(np.argmin(np.sum((Q - x) ** 2, axis=1)))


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


# A posture of xArm7 whose self-motion is a closed loop (traced: closed, closing gap 0.06 rad).
XARM_LOOP = np.array([-1.27668433, -1.05614443, -1.2302437, 2.69302598, 0.05342498, -0.35306898, 0.07498395])


def test_on_a_closed_loop_the_waypoint_follows_the_walk_not_the_short_way_round() -> None:
    """On a closed self-motion the walk reached the clearest sample the long way round (40 samples back,
    the near side blocked), but the waypoint was put on the short way (index difference taken modulo M):
    3 samples forward, into the samples that are not clear (d < d_clear: inside an obstacle)."""
    arm = xarm7.arm()
    model = ProximityModel(arm, influence=0.3, body=False, self_collision=False)
    scan = _Rigged(arm, model, lead=0.0, hop=3)
    scan.q_arm = XARM_LOOP

    def layout(j: int, M: int) -> NDArray[np.float64]:
        d = np.full(M, 0.05)
        d[[(j + k) % M for k in range(1, 6)]] = 0.0  # blocked just ahead
        d[(j - 40) % M] = 0.25  # clear, the long way round
        return d

    scan.layout = layout
    scan.observe(0.0)
    scan.update(XARM_LOOP)
    assert scan._closed and scan._Q is not None
    Q, M = scan._Q, scan.samples
    j = _nearest(Q, XARM_LOOP)
    assert scan.target is not None and _nearest(Q, scan.target) == (j - 40) % M
    w = scan.waypoint
    assert w is not None
    assert _nearest(Q, w) == (j - 3) % M  # hop samples along the way walked (was (j + 3) % M)
    assert layout(j, M)[_nearest(Q, w)] >= scan.d_clear


def test_a_new_run_forgets_the_last_runs_waypoint_and_samples() -> None:
    """The scan's state (its samples, the waypoint, the next scan's time) outlived a run: a Controller
    used for a second run (its time back at 0) pulled towards the first run's last waypoint, a posture
    of another pose, until the next scan came due by count (5 steps), and went on carrying the old
    samples (traced at the first run's start) to the new pose."""
    model = ProximityModel(ARM, influence=0.3, body=False, self_collision=False)
    scan = _Rigged(ARM, model, lead=0.0)

    def layout(j: int, M: int) -> NDArray[np.float64]:
        d = np.full(M, 0.05)
        d[j + 10 if j + 10 < M else j - 10] = 0.25
        return d

    scan.layout = layout
    qa = ARM.pose("thesis_start")
    scan.q_arm = qa
    for k in range(3):  # the first run, to t = 1 s
        scan.observe(0.5 * k)
        scan.update(qa)
    assert scan.waypoint is not None
    qb = ARM.pose("neutral")
    scan.q_arm = qb
    scan.observe(0.0)  # the second run
    scan.update(qb)
    w = scan.waypoint
    assert w is not None
    dp, ang = pose_errors(ARM, w, ARM.fk(qb))
    assert dp < 1e-8 and ang < 1e-8  # on the present pose's self-motion (was the first run's: 0.65 m off)
    assert scan._Q is not None and np.abs(scan._Q - qb).sum(axis=1).min() < 1e-12  # traced at qb
