"""Small homogeneous-transform helpers (numpy, 4x4), and the body {B} <-> base {0} conversion.

An arm's chain is mounted at ``T_body_base`` (4, 4): the pose of its base frame {0} in
the body (torso) frame {B}. These two functions are the one place that applies it (or its
rigid inverse) to data; everything else (runner, geometry, plots, CLI, analysis) calls them.

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.kinematics.transforms import to_base, to_body
    >>> T = np.eye(4)
    >>> T[:3, 3] = [0.1, 0.2, 0.3]
    >>> to_body(T, [0.0, 0.0, 1.0]).tolist()
    [0.1, 0.2, 1.3]
    >>> to_body(T, [0.0, 0.0, 1.0], point=False).tolist()
    [0.0, 0.0, 1.0]
    >>> bool(np.allclose(to_base(T, to_body(T, [0.5, 0.0, 0.0])), [0.5, 0.0, 0.0]))
    True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError

__all__ = ["rot_x", "rot_z", "to_base", "to_body", "transform", "translation"]


def rot_z(theta: float) -> NDArray[np.float64]:
    """4x4 rotation about z by ``theta`` (rad)."""
    c, s = np.cos(theta), np.sin(theta)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def rot_x(alpha: float) -> NDArray[np.float64]:
    """4x4 rotation about x by ``alpha`` (rad)."""
    c, s = np.cos(alpha), np.sin(alpha)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def translation(xyz: ArrayLike) -> NDArray[np.float64]:
    """4x4 pure translation by ``xyz`` (m)."""
    T = np.eye(4)
    T[:3, 3] = np.asarray(xyz, dtype=np.float64)
    return T


def transform(rotation: ArrayLike | None = None, xyz: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """4x4 transform from a 3x3 rotation (identity when None) and a translation (m)."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=np.float64)
    T[:3, 3] = np.asarray(xyz, dtype=np.float64)
    return T


def _parts(T_body_base: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    T = np.asarray(T_body_base, dtype=np.float64)
    if T.shape != (4, 4):
        raise InputError(f"T_body_base must be one pose of shape (4, 4), got shape {T.shape}")
    return T[:3, :3], T[:3, 3]


def _data(x: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    """x as float64 and whether it holds poses (..., 4, 4) rather than vectors (..., 3)."""
    v = np.asarray(x, dtype=np.float64)
    if v.ndim >= 2 and v.shape[-2:] == (4, 4):
        return v, True
    if v.ndim >= 1 and v.shape[-1] == 3:
        return v, False
    raise InputError(f"x must be points or directions (..., 3) or poses (..., 4, 4), got shape {v.shape}")


def to_body(T_body_base: ArrayLike, x: ArrayLike, point: bool = True) -> NDArray[np.float64]:
    """Points (``point=True``) or directions (..., 3), or poses (..., 4, 4), given in {0}, expressed in {B}.

    Args:
        T_body_base: the chain's mount, pose of {0} in {B} (4, 4).
        x: points or directions (..., 3) (m), or poses ``T_base_*`` (..., 4, 4).
        point: for vectors: apply the translation (a point) or not (a direction).
            Ignored for poses.

    Returns:
        The same shape as ``x``: ``R x + t`` for points, ``R x`` for directions,
        ``T_body_base @ x`` for poses.
    """
    R, t = _parts(T_body_base)
    v, pose = _data(x)
    if pose:
        return np.asarray(T_body_base, dtype=np.float64) @ v
    return v @ R.T + t if point else v @ R.T


def to_base(T_body_base: ArrayLike, x: ArrayLike, point: bool = True) -> NDArray[np.float64]:
    """Points (``point=True``) or directions (..., 3), or poses (..., 4, 4), given in {B}, expressed in {0}.

    The inverse of :func:`to_body`: vectors by the rigid inverse ``R^T (x - t)``, poses by
    ``np.linalg.inv(T_body_base) @ x`` (bit for bit what the callers did before this was one
    function; the obstacle demo is sensitive to the last bit of the sphere center).

    Args:
        T_body_base: the chain's mount, pose of {0} in {B} (4, 4).
        x: points or directions (..., 3) (m), or poses ``T_body_*`` (..., 4, 4).
        point: for vectors: apply the translation (a point) or not (a direction).
            Ignored for poses.

    Returns:
        The same shape as ``x``: ``R^T (x - t)`` for points, ``R^T x`` for directions,
        ``T_body_base^-1 @ x`` for poses (C-contiguous).
    """
    R, t = _parts(T_body_base)
    v, pose = _data(x)
    if pose:
        return np.ascontiguousarray(np.linalg.inv(np.asarray(T_body_base, dtype=np.float64)) @ v)
    return (v - t) @ R if point else v @ R
