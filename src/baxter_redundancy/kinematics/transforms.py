"""Small homogeneous-transform helpers (numpy, 4x4)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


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
