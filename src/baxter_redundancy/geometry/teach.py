"""Teach an obstacle-free posture theta_r by self-motion, for (4.1)-(4.2).

The thesis (chapter IV §2) teaches the arm "the posture theta_r at the same
end-effector position where the robot arm hits the object", chosen so that it does
not collide. :func:`teach_posture` does this in software: from the configuration
``q_hit`` it moves only in the null space of the Jacobian (the tool pose stays
fixed) up the gradient of the distance to the sphere,

    qdot = (I - J+ J) grad d_min(q),

integrated with steps of at most ``step`` rad per joint, each followed by Newton
steps ``dq = J+ e`` on the pose error e (position, and orientation from the log
map) so that the tool drifts by less than ``pose_tol``. J+ is applied through
``np.linalg.lstsq`` (SVD), never through an explicit inverse. Joints stay inside
their limits shrunk by ``joint_margin``.

If gradient ascent stalls below the clearance (a local maximum of the distance
along the self-motion, or a joint limit), the one-dimensional self-motion is swept
in both directions instead, by the package's self-motion walker
(:func:`~baxter_redundancy.kinematics.continuation.walk_self_motion`, steps of at most ``step``
rad of arc length, corrected to ``pose_tol``), and the clear posture nearest to ``q_hit`` is taken.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry.capsules import MinDistance, min_sphere_distance
from baxter_redundancy.kinematics.chain import PoseFrame
from baxter_redundancy.kinematics.continuation import walk_self_motion
from baxter_redundancy.kinematics.manipulability import null_direction
from baxter_redundancy.kinematics.so3 import pose_error
from baxter_redundancy.robots.arm import Arm

__all__ = ["TeachResult", "teach_posture"]


class TeachResult(NamedTuple):
    """Result of :func:`teach_posture`.

    Attributes:
        theta_r: the taught posture (rad), (7,): ``q_hit`` moved along its self-motion.
        path: the self-motion from ``q_hit`` to ``theta_r`` (rad), (M, 7).
        distance: minimum signed link-sphere distance along the path (m), (M,).
        success: True when ``distance[-1] >= clearance`` and the pose error is below ``pose_tol``.
        position_error: final tool position error |p(theta_r) - p(q_hit)| (m).
        orientation_error: final tool orientation error angle (rad).
        method: ``"gradient"`` (null-space gradient ascent) or ``"sweep"`` (fallback).
        message: why the search ended.
    """

    theta_r: NDArray[np.float64]
    path: NDArray[np.float64]
    distance: NDArray[np.float64]
    success: bool
    position_error: float
    orientation_error: float
    method: str
    message: str


def _null_step(J: NDArray[np.float64], g: NDArray[np.float64]) -> NDArray[np.float64]:
    """(I - J+ J) g with J+ applied by least squares (SVD)."""
    return g - np.linalg.lstsq(J, J @ g, rcond=None)[0]


class _Walker:
    """Steps along the self-motion at a fixed tool pose, inside the joint limits."""

    def __init__(
        self,
        arm: Arm,
        T_target: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        pose_tol: float,
    ) -> None:
        self.arm, self.T_target, self.lo, self.hi, self.pose_tol = arm, T_target, lo, hi, pose_tol

    def correct(
        self, q: NDArray[np.float64], iters: int = 20
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Newton steps dq = J+ e on the pose error; returns (q, final error)."""
        e = pose_error(self.T_target, self.arm.fk(q, check_limits=False))
        for _ in range(iters):
            if np.linalg.norm(e[:3]) < 0.01 * self.pose_tol and np.linalg.norm(e[3:]) < 0.01 * self.pose_tol:
                break
            J = self.arm.jacobian(q, check_limits=False)
            q = np.clip(q + np.linalg.lstsq(J, e, rcond=None)[0], self.lo, self.hi)
            e = pose_error(self.T_target, self.arm.fk(q, check_limits=False))
        return q, e

    def step(
        self, q: NDArray[np.float64], direction: NDArray[np.float64], step: float
    ) -> NDArray[np.float64] | None:
        """Move by at most ``step`` rad per joint along ``direction`` (a null-space vector)."""
        peak = float(np.max(np.abs(direction)))
        if peak < 1e-12:
            return None
        dq = direction * (step / peak)
        # shrink the step so that no joint crosses its (shrunk) limit
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.where(dq > 0, (self.hi - q) / dq, np.where(dq < 0, (self.lo - q) / dq, np.inf))
        scale = min(1.0, float(np.min(room)))
        if scale < 1e-3:
            return None
        q_new, e = self.correct(q + scale * dq)
        if np.linalg.norm(e[:3]) > self.pose_tol or np.linalg.norm(e[3:]) > self.pose_tol:
            return None
        return q_new


def teach_posture(
    arm: Arm,
    q_hit: ArrayLike,
    center: ArrayLike,
    radius: float,
    clearance: float = 0.05,
    frame: PoseFrame = "base",
    step: float = 0.01,
    max_steps: int = 2000,
    joint_margin: float = 0.02,
    pose_tol: float = 1e-9,
    sweep: bool = True,
    grad_tol: float = 1e-6,
) -> TeachResult:
    """Move the arm from ``q_hit`` in the null space until it clears a sphere.

    Args:
        arm: the arm.
        q_hit: the configuration where the arm hits the sphere (rad), (7,).
        center: sphere center (m) in ``frame``, (3,).
        radius: sphere radius (m).
        clearance: wanted minimum signed link-sphere distance (m) at theta_r.
        frame: ``"base"`` ({0}) or ``"body"`` ({B}): the frame of ``center``.
        step: largest joint change per integration step (rad).
        max_steps: largest number of integration steps (per direction when sweeping).
        joint_margin: keep every joint this far (rad) inside its limits.
        pose_tol: largest tool drift allowed after each step (m and rad).
        sweep: if gradient ascent stalls, sweep the self-motion both ways.
        grad_tol: a projected gradient smaller than this (m/rad, largest entry) counts as
            a stationary point, e.g. an arm in the plane of the sphere's center, where
            either way round is as good: then the sweep decides.

    Returns:
        A :class:`TeachResult`; ``theta_r`` keeps the tool pose of ``q_hit``.

    Raises:
        InputError: bad shapes or values; ``q_hit`` outside the joint limits.
    """
    q0 = arm.check(q_hit).astype(np.float64)
    if q0.shape != (arm.n,):
        raise InputError(f"q_hit must be a single configuration of shape ({arm.n},), got {q0.shape}")
    if not (np.isfinite(clearance) and step > 0 and max_steps > 0 and joint_margin >= 0 and pose_tol > 0):
        raise InputError(
            "teach_posture: need finite clearance, step > 0, max_steps > 0, joint_margin >= 0, pose_tol > 0"
        )
    lo = arm.lower + joint_margin
    hi = arm.upper - joint_margin
    q0 = np.clip(q0, lo, hi)
    T_target = arm.fk(q_hit)
    walker = _Walker(arm, T_target, lo, hi, pose_tol)
    q0, _ = walker.correct(q0)

    def dist(q: NDArray[np.float64], gradient: bool = False) -> MinDistance:
        return min_sphere_distance(arm, q, center, radius, frame=frame, gradient=gradient, check_limits=False)

    # 1. gradient ascent in the null space
    path = [q0]
    dists = [float(dist(q0).distance)]
    q = q0
    message = "stalled"
    for _ in range(max_steps):
        if dists[-1] >= clearance:
            message = "clear"
            break
        md = dist(q, gradient=True)
        assert md.gradient is not None
        J = arm.jacobian(q, check_limits=False)
        direction = _null_step(J, md.gradient)
        if np.max(np.abs(direction)) < grad_tol:
            message = "stalled: no null-space gradient (a stationary point of the distance)"
            break
        q_new = walker.step(q, direction, step)
        if q_new is None:
            message = "stalled: step blocked by a joint limit or by the pose correction"
            break
        d_new = float(dist(q_new).distance)
        if d_new <= dists[-1] - 1e-12:
            message = f"stalled at a local maximum of the distance ({dists[-1]:.4g} m)"
            break
        path.append(q_new)
        dists.append(d_new)
        q = q_new
    else:
        message = f"no clearance after {max_steps} steps"
    method = "gradient"

    if dists[-1] < clearance and sweep:
        # 2. sweep the one-dimensional self-motion both ways; keep the nearer clear posture
        best: tuple[list[NDArray[np.float64]], list[float]] | None = None
        J0 = arm.jacobian(q0, check_limits=False)
        T_walk = np.ascontiguousarray(T_target)
        for sign in (1.0, -1.0):
            sd = [dists[0]]

            def clear(q: NDArray[np.float64], sd: list[float] = sd) -> bool:
                sd.append(float(dist(q).distance))
                return sd[-1] >= clearance

            t0 = sign * null_direction(J0)[0]
            walked, _ = walk_self_motion(
                arm,
                T_walk,
                q0,
                t0,
                step=step,
                min_step=min(1e-5, 0.5 * step),
                max_steps=max_steps,
                tol=pose_tol,
                close_check=True,
                lower=lo,
                upper=hi,
                stop=clear,
            )
            sp = [q0, *walked]
            if sd[-1] >= clearance and (best is None or len(sp) < len(best[0])):
                best = (sp, sd)
        if best is not None:
            path, dists = best
            method = "sweep"
            message = "clear (by sweeping the self-motion)"
        else:
            message += "; the self-motion sweep found no clear posture either"

    theta_r = path[-1]
    e = pose_error(T_target, arm.fk(theta_r, check_limits=False))
    pos_err, rot_err = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
    success = dists[-1] >= clearance and pos_err <= pose_tol and rot_err <= pose_tol
    return TeachResult(
        theta_r=theta_r.copy(),
        path=np.array(path),
        distance=np.array(dists),
        success=bool(success),
        position_error=pos_err,
        orientation_error=rot_err,
        method=method,
        message=message,
    )
