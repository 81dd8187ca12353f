"""Collision primitives in Baxter's body frame {B}: :class:`Sphere`, :class:`Capsule` and an oriented :class:`Box`.

Each constructor validates its input and raises :class:`~baxter_redundancy.errors.InputError` naming the
argument, the value and the rule. Shapes are immutable; :meth:`translated` gives a moved copy (moving
obstacles translate, they do not turn). Every shape has a reference point ``center`` (the sphere's and the
box's centre, the capsule's mid-point): the point a moving obstacle's velocity or waypoints move.

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.geometry import Box, Capsule, Sphere
    >>> Sphere((0.5, 0.2, 0.3), 0.05).radius
    0.05
    >>> Capsule((0, 0, 0), (0, 0, 0.4), 0.1).center.tolist()
    [0.0, 0.0, 0.2]
    >>> box = Box((0.6, 0.0, -0.2), (0.3, 0.4, 0.02), rpy=(0.0, 0.0, np.pi / 2))
    >>> np.round(box.rotation @ [1.0, 0.0, 0.0], 12).tolist()   # its x axis along y of {B}
    [0.0, 1.0, 0.0]
    >>> Sphere((0.5, np.nan, 0.3), 0.05)
    Traceback (most recent call last):
    ...
    baxter_redundancy.errors.InputError: Sphere center must be 3 finite numbers (m), got [0.5, nan, 0.3]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError

__all__ = ["Box", "Capsule", "Shape", "Sphere", "rotation_from_quaternion", "rotation_from_rpy"]

# Largest size or coordinate (m) a shape accepts: a lab is a few metres; 1e300 is a mistake.
MAX_EXTENT = 1e3


def _point(value: Any, what: str) -> NDArray[np.float64]:
    try:
        p = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be 3 finite numbers (m), got {value!r}") from None
    if p.shape != (3,) or not np.isfinite(p).all() or np.abs(p).max() > MAX_EXTENT:
        shown = p.tolist() if p.ndim else value
        raise InputError(f"{what} must be 3 finite numbers (m), got {shown!r}")
    p.setflags(write=False)
    return p


def _positive(value: Any, what: str, allow_zero: bool = False) -> float:
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)
    x = float(value) if ok else math.nan
    if not (ok and math.isfinite(x) and (x >= 0.0 if allow_zero else x > 0.0) and x <= MAX_EXTENT):
        rule = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{what} must be a finite number {rule} and <= {MAX_EXTENT:g} (m), got {value!r}")
    return x


def rotation_from_rpy(rpy: ArrayLike) -> NDArray[np.float64]:
    """Rotation (3, 3) from roll, pitch, yaw (rad) as in a URDF ``<origin rpy>``: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(v) for v in np.asarray(rpy, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_from_quaternion(wxyz: ArrayLike) -> NDArray[np.float64]:
    """Rotation (3, 3) of a unit quaternion ``(w, x, y, z)`` (normalised first; it must not be zero)."""
    q = np.asarray(wxyz, dtype=np.float64)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True, eq=False)
class Sphere:
    """A ball: centre (m) in {B}, (3,), and radius (m), > 0."""

    center: NDArray[np.float64]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Sphere center"))
        object.__setattr__(self, "radius", _positive(self.radius, "Sphere radius"))

    def translated(self, offset: ArrayLike) -> Sphere:
        """The same sphere moved by ``offset`` (m), (3,)."""
        return Sphere(self.center + np.asarray(offset, dtype=np.float64), self.radius)

    def __repr__(self) -> str:
        return f"Sphere(center={self.center.tolist()}, radius={self.radius})"


@dataclass(frozen=True, eq=False)
class Capsule:
    """A segment ``a -> b`` (m, in {B}, each (3,)) swept by a ball of ``radius`` (m), > 0.

    ``a == b`` is allowed (a sphere); the reference point ``center`` is the mid-point.
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _point(self.a, "Capsule a"))
        object.__setattr__(self, "b", _point(self.b, "Capsule b"))
        object.__setattr__(self, "radius", _positive(self.radius, "Capsule radius"))

    @property
    def center(self) -> NDArray[np.float64]:
        """Mid-point of the segment (m), (3,)."""
        return 0.5 * (self.a + self.b)

    def translated(self, offset: ArrayLike) -> Capsule:
        """The same capsule moved by ``offset`` (m), (3,)."""
        o = np.asarray(offset, dtype=np.float64)
        return Capsule(self.a + o, self.b + o, self.radius)

    def __repr__(self) -> str:
        return f"Capsule(a={self.a.tolist()}, b={self.b.tolist()}, radius={self.radius})"


@dataclass(frozen=True, eq=False)
class Box:
    """An oriented box: centre (m) in {B}, half extents (m), all > 0, and its rotation in {B}.

    Args:
        center: (3,) in {B}.
        half_extents: half the side lengths along the box's own x, y, z, (3,), each > 0.
        rotation: the box axes in {B} as the columns of a rotation matrix (3, 3); or give
        rpy: roll, pitch, yaw (rad), URDF convention ``Rz(yaw) Ry(pitch) Rx(roll)``; or
        quaternion: ``(w, x, y, z)``, normalised (not zero). At most one of the three; none: axis-aligned.
    """

    center: NDArray[np.float64]
    half_extents: NDArray[np.float64]
    rotation: NDArray[np.float64] | None = None
    rpy: tuple[float, float, float] | None = None
    quaternion: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _point(self.center, "Box center"))
        h = _point(self.half_extents, "Box half_extents")
        if not (h > 0.0).all():
            raise InputError(f"Box half_extents must all be > 0 (m): a box needs a volume, got {h.tolist()}")
        object.__setattr__(self, "half_extents", h)
        given = [k for k in ("rotation", "rpy", "quaternion") if getattr(self, k) is not None]
        if len(given) > 1:
            raise InputError(f"Box takes one of rotation, rpy, quaternion; got {' and '.join(given)}")
        R = np.eye(3)
        if self.rotation is not None:
            R = np.array(self.rotation, dtype=np.float64)
            if R.shape != (3, 3) or not np.isfinite(R).all():
                raise InputError(f"Box rotation must be a finite 3x3 matrix, got {self.rotation!r}")
            if not (np.abs(R.T @ R - np.eye(3)).max() < 1e-9 and np.linalg.det(R) > 0):
                raise InputError("Box rotation must be a rotation matrix (orthonormal, det +1) to 1e-9")
        elif self.rpy is not None:
            v = np.asarray(self.rpy, dtype=np.float64)
            if v.shape != (3,) or not np.isfinite(v).all():
                raise InputError(f"Box rpy must be 3 finite angles (rad), got {self.rpy!r}")
            R = rotation_from_rpy(v)
        elif self.quaternion is not None:
            v = np.asarray(self.quaternion, dtype=np.float64)
            if v.shape != (4,) or not np.isfinite(v).all() or not np.linalg.norm(v) > 1e-9:
                raise InputError(
                    f"Box quaternion must be 4 finite numbers (w, x, y, z), not 0, got {self.quaternion!r}"
                )
            R = rotation_from_quaternion(v)
        R = np.ascontiguousarray(R)
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "rpy", None)
        object.__setattr__(self, "quaternion", None)

    def translated(self, offset: ArrayLike) -> Box:
        """The same box moved by ``offset`` (m), (3,)."""
        return Box(
            self.center + np.asarray(offset, dtype=np.float64), self.half_extents, rotation=self.rotation
        )

    def __repr__(self) -> str:
        return f"Box(center={self.center.tolist()}, half_extents={self.half_extents.tolist()})"


Shape = Sphere | Capsule | Box
