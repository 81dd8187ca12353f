"""Self-motion trajectory experiments (thesis Figures 2.2 and 2.3): the same tool line from several postures.

The postures come from :mod:`baxter_redundancy.analysis.selfmotion` (one tool pose, many
postures); here each is driven along the same straight tool line, by the package's
controller on the simulated Baxter (:func:`baxter_redundancy.loop.run`) or by a plain
resolved-rate loop, to show how the posture decides how w evolves along the way.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.analysis.selfmotion import Posture, TrajectoryRun, joint_limit_margin
from baxter_redundancy.control import Controller
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.so3 import pose_error
from baxter_redundancy.loop import Line, run
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim import SimulatedBaxter

__all__ = ["line_trajectory", "run_same_trajectory"]


def line_trajectory(
    T0: NDArray[np.float64], displacement: ArrayLike, duration: float, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Straight-line tool motion at constant speed with the orientation held (as ``loop.Line``).

    Returns:
        t (N,), desired poses (N, 4, 4), desired twists (N, 6) in {0}.
    """
    d = np.asarray(displacement, dtype=np.float64)
    t = np.arange(round(duration / dt) + 1) * dt
    s = np.clip(t / duration, 0.0, 1.0)
    Ts = np.broadcast_to(T0, (len(t), 4, 4)).copy()
    Ts[:, :3, 3] = T0[:3, 3] + s[:, None] * d
    V = np.zeros((len(t), 6))
    V[t < duration, :3] = d / duration
    return t, Ts, V


def _run_lstsq(
    arm: Arm,
    q0: NDArray[np.float64],
    displacement: NDArray[np.float64],
    duration: float,
    dt: float,
    gain: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], bool]:
    """Resolved-rate loop qdot = J^+ (V_d + gain e) (np.linalg.lstsq), speeds scaled, Euler, clipped."""
    t, Ts, V = line_trajectory(arm.fk(q0), displacement, duration, dt)
    q = q0.copy()
    Q = np.empty((len(t), arm.n))
    hit = False
    for k in range(len(t)):
        Q[k] = q
        st = arm.state(q, check_limits=False)
        e = pose_error(Ts[k], st.T)
        qd = np.linalg.lstsq(st.J, V[k] + gain * e, rcond=None)[0]
        scale = np.max(np.abs(qd) / arm.velocity_limits)
        if scale > 1.0:
            qd /= scale
        qn = q + dt * qd
        if np.any(qn < arm.lower) or np.any(qn > arm.upper):
            hit = True
        q = np.clip(qn, arm.lower, arm.upper)
    return t, Q, Ts[:, :3, 3].copy(), hit


def run_same_trajectory(
    arm: Arm,
    starts: Sequence[Posture] | Sequence[NDArray[np.float64]],
    displacement: ArrayLike = (0.0, 0.0, 0.2),
    duration: float = 4.0,
    dt: float = 0.01,
    gain: float = 5.0,
    labels: Sequence[str] | None = None,
    controller: Literal["auto", "sim", "lstsq"] = "auto",
) -> list[TrajectoryRun]:
    """Track the same straight tool line (orientation held) from several start postures of
    one pose (Figures 2.2 and 2.3): the posture decides how w evolves along the way.

    Args:
        arm: the arm.
        starts: start postures (all with the same tool pose).
        displacement: the line (m) in {0}, covered at constant speed in ``duration`` s.
        dt: control period (s). gain: error feedback (1/s).
        labels: names of the runs.
        controller: ``"sim"``: the package's :class:`~baxter_redundancy.control.Controller`
            (minimum-norm J+, no null-space term, Baxter's speed and joint limits) driving a
            :class:`~baxter_redundancy.sim.SimulatedBaxter` through ``loop.run``;
            ``"lstsq"``: a plain resolved-rate loop here, ``qdot = J^+ (V_d + gain e)``
            by ``np.linalg.lstsq``, speeds scaled into the limits, joints clipped;
            ``"auto"``: ``"sim"`` (the control, loop and sim layers are always installed), or
            ``"lstsq"`` for an arm without a finite speed limit on every joint (a URDF without
            ``<limit velocity>``), which no velocity-mode robot takes.
    """
    if controller not in ("auto", "sim", "lstsq"):
        raise InputError(f"controller must be 'auto', 'sim' or 'lstsq', got {controller!r}")
    d = np.asarray(displacement, dtype=np.float64)
    if d.shape != (3,) or not np.isfinite(d).all() or not np.linalg.norm(d) > 0:
        raise InputError(f"displacement must be a non-zero 3-vector (m), got {displacement!r}")
    if not (duration > 0 and dt > 0):
        raise InputError("duration and dt must be > 0 s")
    qs = [arm.check(p.q if isinstance(p, Posture) else p) for p in starts]
    if controller == "auto":
        controller = "sim" if bool(np.all(np.isfinite(arm.velocity_limits))) else "lstsq"
    runs: list[TrajectoryRun] = []
    for i, q0 in enumerate(qs):
        if controller == "sim":
            robot = SimulatedBaxter({arm.name: q0}, arms={arm.name: arm})
            # no acceleration bound: the same kinematic resolution as the lstsq integration
            ctl = Controller(arm, objective=None, k1=0.0, kp=gain, ko=gain, dt=dt, max_acceleration=np.inf)
            line = Line(arm.fk(q0), d, float(np.linalg.norm(d)) / duration, duration)
            res = run(robot, ctl, line, name=f"selfmotion-{i}")
            t, Q, p_des = res.t, res.q, res.T_des[:, :3, 3].copy()
            hit = res.event_counts().get("rejected", 0) > 0  # a command past a joint limit
            how = "control.Controller (J+, no null-space term) + sim.SimulatedBaxter"
        else:
            t, Q, p_des, hit = _run_lstsq(arm, q0, d, duration, dt, gain)
            how = "resolved-rate lstsq loop (experiments.selfmotion)"
        hit = hit or bool(joint_limit_margin(arm, Q).min() < 1e-4)
        w = arm.manipulability(Q, check_limits=False)
        T = arm.fk(Q, check_limits=False)
        dp = np.linalg.norm(T[:, :3, 3] - p_des, axis=1)
        lab = labels[i] if labels else f"posture {i + 1} (w0 = {w[0]:.3f})"
        runs.append(TrajectoryRun(lab, t, Q, w, dp, p_des, how, bool(hit)))
    return runs
