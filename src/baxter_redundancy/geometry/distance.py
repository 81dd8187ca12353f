"""Signed distances with closest points: capsule-capsule, capsule-sphere, capsule-box (oriented), batched.

A thin layer over the compiled kernels of :mod:`._distance_kernels` (whose docstring gives the maths).
Signed: the distance when apart, minus the penetration depth (the shortest separating translation) when
the shapes overlap. The closest points are surface points with ``p1 - p2 = d * normal``: ``normal`` is the
unit direction in which moving the first shape (the capsule) increases d, i.e. from ``p2`` to ``p1`` when
apart. The Jacobians of these distances with respect to an arm's joints are those of
:class:`~baxter_redundancy.geometry.proximity.ProximityModel`.

Shapes: the pair arguments broadcast over leading axes (...); points (..., 3), radii (...),
rotations (..., 3, 3).

Example:
    >>> from baxter_redundancy.geometry import Box, Capsule, Sphere, shape_distance
    >>> link = Capsule((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.1)
    >>> r = shape_distance(link, Sphere((0.5, 0.0, 0.5), 0.1))
    >>> round(float(r.d), 12), r.p1.tolist(), r.normal.tolist()
    (0.3, [0.1, 0.0, 0.5], [-1.0, 0.0, 0.0])
    >>> round(float(shape_distance(link, Box((0.15, 0.0, 0.5), (0.1, 0.1, 0.1))).d), 12)  # 5 cm overlap
    -0.05
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import _distance_kernels as _dk
from baxter_redundancy.geometry.shapes import Box, Capsule, Shape, Sphere

__all__ = ["PairDistance", "capsule_box", "capsule_capsule", "capsule_sphere", "shape_distance"]


class PairDistance(NamedTuple):
    """Signed distances of pairs (first shape: a capsule), batch shape (...).

    Attributes:
        d: signed distance (m), (...); negative = penetration depth.
        p1: closest point on the first shape's surface (m), (..., 3).
        p2: closest point on the second shape's surface (m), (..., 3).
        normal: unit vector (..., 3) with ``p1 - p2 = d * normal``: moving shape 1 along it increases d.
    """

    d: NDArray[np.float64]
    p1: NDArray[np.float64]
    p2: NDArray[np.float64]
    normal: NDArray[np.float64]


def _arrays(names: tuple[str, ...], values: tuple[ArrayLike, ...], tails: tuple[tuple[int, ...], ...]):
    arrs = []
    for name, v, tail in zip(names, values, tails, strict=True):
        x = np.asarray(v, dtype=np.float64)
        if x.shape[x.ndim - len(tail) :] != tail or not np.isfinite(x).all():
            raise InputError(
                f"{name} must be finite with shape (..., {', '.join(map(str, tail))}), got {x.shape}"
                if tail
                else f"{name} must be finite numbers, got {v!r}"
            )
        arrs.append(x)
    batch = np.broadcast_shapes(*(x.shape[: x.ndim - len(t)] for x, t in zip(arrs, tails, strict=True)))
    flat = [
        np.ascontiguousarray(np.broadcast_to(x, batch + t).reshape((-1, *t)))
        for x, t in zip(arrs, tails, strict=True)
    ]
    return batch, flat


def _radii(*pairs: tuple[str, NDArray[np.float64]]) -> None:
    for name, r in pairs:
        if not (r >= 0.0).all():
            raise InputError(f"{name} must be >= 0 (m), got {r.min()!r}")


def _result(out: NDArray[np.float64], batch: tuple[int, ...]) -> PairDistance:
    return PairDistance(
        out[:, 0].reshape(batch),
        out[:, 1:4].reshape(batch + (3,)),
        out[:, 4:7].reshape(batch + (3,)),
        out[:, 7:10].reshape(batch + (3,)),
    )


def capsule_capsule(
    a1: ArrayLike, b1: ArrayLike, r1: ArrayLike, a2: ArrayLike, b2: ArrayLike, r2: ArrayLike
) -> PairDistance:
    """Capsule (a1 -> b1, r1) against capsule (a2 -> b2, r2): ``|x1 - x2| - r1 - r2`` of the closest axis points."""
    batch, (A1, B1, R1, A2, B2, R2) = _arrays(
        ("a1", "b1", "r1", "a2", "b2", "r2"), (a1, b1, r1, a2, b2, r2), ((3,), (3,), (), (3,), (3,), ())
    )
    _radii(("r1", R1), ("r2", R2))
    out = np.empty((A1.shape[0], 11))
    _dk.capsule_capsule_many(A1, B1, R1, A2, B2, R2, out)
    return _result(out, batch)


def capsule_sphere(
    a: ArrayLike, b: ArrayLike, r: ArrayLike, center: ArrayLike, radius: ArrayLike
) -> PairDistance:
    """Capsule (a -> b, r) against the sphere (center, radius)."""
    batch, (A, B, R, C, RC) = _arrays(
        ("a", "b", "r", "center", "radius"), (a, b, r, center, radius), ((3,), (3,), (), (3,), ())
    )
    _radii(("r", R), ("radius", RC))
    out = np.empty((A.shape[0], 11))
    _dk.capsule_capsule_many(A, B, R, C, C, RC, out)
    return _result(out, batch)


def capsule_box(
    a: ArrayLike,
    b: ArrayLike,
    r: ArrayLike,
    center: ArrayLike,
    half_extents: ArrayLike,
    rotation: ArrayLike | None = None,
) -> PairDistance:
    """Capsule (a -> b, r) against the oriented box (centre, half extents > 0, rotation (3, 3); None: identity).

    Exact, apart and overlapping (see :mod:`._distance_kernels`).
    """
    R = np.eye(3) if rotation is None else rotation
    batch, (A, B, Rr, C, H, RR) = _arrays(
        ("a", "b", "r", "center", "half_extents", "rotation"), (a, b, r, center, half_extents, R),
        ((3,), (3,), (), (3,), (3,), (3, 3)),
    )  # fmt: skip
    _radii(("r", Rr))
    if not (H > 0.0).all():
        raise InputError(f"half_extents must be > 0 (m), got {H.min()!r}")
    out = np.empty((A.shape[0], 11))
    _dk.capsule_box_many(A, B, Rr, C, RR, H, out)
    return _result(out, batch)


def shape_distance(capsule: Capsule, other: Shape) -> PairDistance:
    """One capsule against any shape of :mod:`.shapes` (scalar ``d``, points (3,))."""
    if not isinstance(capsule, Capsule):
        raise InputError(f"the first shape must be a Capsule, got {type(capsule).__name__}")
    if isinstance(other, Sphere):
        return capsule_sphere(capsule.a, capsule.b, capsule.radius, other.center, other.radius)
    if isinstance(other, Capsule):
        return capsule_capsule(capsule.a, capsule.b, capsule.radius, other.a, other.b, other.radius)
    if isinstance(other, Box):
        return capsule_box(
            capsule.a, capsule.b, capsule.radius, other.center, other.half_extents, other.rotation
        )
    raise InputError(f"unknown shape {type(other).__name__}; expected a Sphere, Capsule or Box")
