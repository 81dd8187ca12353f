"""Numba kernels for SO(3): the rotation log and exp maps and the pose error.

The one implementation used by the controller's error feedback (4.3), the IK
solver, the self-motion tracer and the posture teaching.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def log_entries(r00, r01, r02, r10, r11, r12, r20, r21, r22):  # pragma: no cover - compiled
    """Rotation vector (x, y, z) and angle theta in [0, pi] of a rotation given by entries.

    Stable near 0 (theta / sin(theta) -> 1) and near pi, where the axis comes from
    the symmetric part: (R + R^T) / 2 - cos(theta) I = (1 - cos(theta)) a a^T, with its
    sign from the skew part sin(theta) a whenever that is resolvable.
    """
    vx = 0.5 * (r21 - r12)
    vy = 0.5 * (r02 - r20)
    vz = 0.5 * (r10 - r01)
    sn = np.sqrt(vx * vx + vy * vy + vz * vz)  # sin(theta)
    cs = min(1.0, max(-1.0, 0.5 * (r00 + r11 + r22 - 1.0)))  # cos(theta)
    th = np.arctan2(sn, cs)
    if cs > -0.9:  # theta below ~154 deg: the skew part gives the axis accurately
        f = th / sn if sn > 1e-300 else 1.0
        return f * vx, f * vy, f * vz, th
    d0 = r00 - cs
    d1 = r11 - cs
    d2 = r22 - cs
    if d0 >= d1 and d0 >= d2:
        ax, ay, az, b = d0, 0.5 * (r01 + r10), 0.5 * (r02 + r20), d0
    elif d1 >= d2:
        ax, ay, az, b = 0.5 * (r01 + r10), d1, 0.5 * (r12 + r21), d1
    else:
        ax, ay, az, b = 0.5 * (r02 + r20), 0.5 * (r12 + r21), d2, d2
    scale = 1.0 / np.sqrt(max(b, 1e-300) * (1.0 - cs))
    ax *= scale
    ay *= scale
    az *= scale
    if ax * vx + ay * vy + az * vz < 0.0:
        ax, ay, az = -ax, -ay, -az
    return th * ax, th * ay, th * az, th


@njit(cache=True)
def so3_log(R, out):  # pragma: no cover - compiled
    """Rotation vector ``out`` (3,) with exp([out]x) = R (3, 3), |out| in [0, pi]."""
    x, y, z, _ = log_entries(R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2])
    out[0] = x
    out[1] = y
    out[2] = z


@njit(cache=True)
def so3_exp(phi, R):  # pragma: no cover - compiled
    """Rotation matrix R (3, 3) = exp([phi]x) of a rotation vector phi (3,) (Rodrigues)."""
    th = np.sqrt(phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2])
    if th < 1e-8:
        a = 1.0 - th * th / 6.0
        b = 0.5 - th * th / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / (th * th)
    x, y, z = phi[0], phi[1], phi[2]
    R[0, 0] = 1.0 - b * (y * y + z * z)
    R[1, 1] = 1.0 - b * (x * x + z * z)
    R[2, 2] = 1.0 - b * (x * x + y * y)
    R[0, 1] = -a * z + b * x * y
    R[1, 0] = a * z + b * x * y
    R[0, 2] = a * y + b * x * z
    R[2, 0] = -a * y + b * x * z
    R[1, 2] = -a * x + b * y * z
    R[2, 1] = a * x + b * y * z


@njit(cache=True)
def so3_log_many(Rs, out):  # pragma: no cover - compiled
    """Rotation vectors (N, 3) of rotations Rs (N, 3, 3)."""
    for k in range(Rs.shape[0]):
        so3_log(Rs[k], out[k])


@njit(cache=True)
def so3_exp_many(phis, out):  # pragma: no cover - compiled
    """Rotations (N, 3, 3) of rotation vectors phis (N, 3)."""
    for k in range(phis.shape[0]):
        so3_exp(phis[k], out[k])


@njit(cache=True)
def pose_error(T, Tt, e):  # pragma: no cover - compiled
    """Fill ``e`` (6,) with [p_t - p; log(R_t R^T)]; return (|p_t - p| (m), angle (rad)).

    The rotation part is expressed in the poses' parent frame, so ``J dq = e`` (J with
    rows [v; omega] in that frame) is the Newton step towards the target ``Tt``.
    """
    for r in range(3):
        e[r] = Tt[r, 3] - T[r, 3]
    # (R_t R^T)[r, c] = sum_k Tt[r, k] T[c, k]
    r00 = Tt[0, 0] * T[0, 0] + Tt[0, 1] * T[0, 1] + Tt[0, 2] * T[0, 2]
    r01 = Tt[0, 0] * T[1, 0] + Tt[0, 1] * T[1, 1] + Tt[0, 2] * T[1, 2]
    r02 = Tt[0, 0] * T[2, 0] + Tt[0, 1] * T[2, 1] + Tt[0, 2] * T[2, 2]
    r10 = Tt[1, 0] * T[0, 0] + Tt[1, 1] * T[0, 1] + Tt[1, 2] * T[0, 2]
    r11 = Tt[1, 0] * T[1, 0] + Tt[1, 1] * T[1, 1] + Tt[1, 2] * T[1, 2]
    r12 = Tt[1, 0] * T[2, 0] + Tt[1, 1] * T[2, 1] + Tt[1, 2] * T[2, 2]
    r20 = Tt[2, 0] * T[0, 0] + Tt[2, 1] * T[0, 1] + Tt[2, 2] * T[0, 2]
    r21 = Tt[2, 0] * T[1, 0] + Tt[2, 1] * T[1, 1] + Tt[2, 2] * T[1, 2]
    r22 = Tt[2, 0] * T[2, 0] + Tt[2, 1] * T[2, 1] + Tt[2, 2] * T[2, 2]
    x, y, z, th = log_entries(r00, r01, r02, r10, r11, r12, r20, r21, r22)
    e[3] = x
    e[4] = y
    e[5] = z
    s = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    if s < 1e300:
        dp = np.sqrt(s)
    else:  # |dp| beyond ~1e150 m: the squares overflow, hypot does not
        dp = math.hypot(math.hypot(e[0], e[1]), e[2])
    return dp, th


@njit(cache=True)
def pose_error_many(Ts, Tts, E):  # pragma: no cover - compiled
    """pose_error for batches: Ts, Tts (N, 4, 4) -> E (N, 6)."""
    for k in range(Ts.shape[0]):
        pose_error(Ts[k], Tts[k], E[k])
