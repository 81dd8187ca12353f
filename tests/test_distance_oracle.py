"""Signed capsule-capsule, capsule-sphere and capsule-box distances against coal (the independent oracle).

coal (the successor of hpp-fcl, in the ``test`` extra) computes the signed distance of two convex shapes
(GJK apart, EPA in penetration) and witness points; we compare d on every pair, in penetration too, and
the closest points where they are unique (apart by more than 1 mm).
"""

from __future__ import annotations

import coal
import numpy as np
import pytest

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import (
    Box,
    Capsule,
    Sphere,
    capsule_box,
    capsule_capsule,
    capsule_sphere,
    shape_distance,
)
from baxter_redundancy.geometry.shapes import rotation_from_quaternion

SEED = 20261214
N = 2000


def _coal_capsule(a: np.ndarray, b: np.ndarray, r: float) -> tuple[object, object]:
    """A coal capsule (its axis along its local z, centred) and its placement."""
    L = float(np.linalg.norm(b - a))
    if L < 1e-12:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), a)
    z = (b - a) / L
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (a + b) / 2)


def _coal(g1: object, T1: object, g2: object, T2: object) -> tuple[float, np.ndarray, np.ndarray]:
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    coal.distance(g1, T1, g2, T2, req, res)
    return float(res.min_distance), np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())


def _check(ours, theirs: list[tuple[float, np.ndarray, np.ndarray]], pen_expected: int) -> None:
    d = np.array([t[0] for t in theirs])
    np.testing.assert_allclose(ours.d, d, atol=1e-9, rtol=0)
    assert (ours.d < 0).sum() >= pen_expected  # penetration is covered, not only the easy case
    apart = d > 1e-3
    p1 = np.array([t[1] for t in theirs])
    p2 = np.array([t[2] for t in theirs])
    np.testing.assert_allclose(ours.p1[apart], p1[apart], atol=1e-7)
    np.testing.assert_allclose(ours.p2[apart], p2[apart], atol=1e-7)
    # the invariants: p1 - p2 = d n with |n| = 1
    np.testing.assert_allclose(np.linalg.norm(ours.normal, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(ours.p1 - ours.p2, ours.d[:, None] * ours.normal, atol=1e-12)


def _segments(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(0.01, 0.2, n)


def test_capsule_capsule_matches_coal_on_random_pairs_with_penetration() -> None:
    rng = np.random.default_rng(SEED)
    A, B, r = _segments(rng, N)
    A2, B2, r2 = _segments(rng, N)
    ours = capsule_capsule(A, B, r, A2, B2, r2)
    theirs = [_coal(*_coal_capsule(A[k], B[k], r[k]), *_coal_capsule(A2[k], B2[k], r2[k])) for k in range(N)]
    _check(ours, theirs, pen_expected=N // 5)


def test_capsule_sphere_matches_coal_on_random_pairs() -> None:
    rng = np.random.default_rng(SEED + 1)
    A, B, r = _segments(rng, N)
    C, rc = rng.uniform(-0.5, 0.5, (N, 3)), rng.uniform(0.01, 0.3, N)
    ours = capsule_sphere(A, B, r, C, rc)
    theirs = [
        _coal(*_coal_capsule(A[k], B[k], r[k]), coal.Sphere(rc[k]), coal.Transform3s(np.eye(3), C[k]))
        for k in range(N)
    ]
    _check(ours, theirs, pen_expected=N // 10)


def test_capsule_box_matches_coal_apart_touching_and_deep_inside() -> None:
    rng = np.random.default_rng(SEED + 2)
    A, B, r = _segments(rng, N)
    C, H = rng.uniform(-0.5, 0.5, (N, 3)), rng.uniform(0.02, 0.3, (N, 3))
    R = np.array([rotation_from_quaternion(q) for q in rng.normal(size=(N, 4))])
    ours = capsule_box(A, B, r, C, H, R)
    theirs = [
        _coal(*_coal_capsule(A[k], B[k], r[k]), coal.Box(*(2 * H[k])), coal.Transform3s(R[k], C[k]))
        for k in range(N)
    ]
    _check(ours, theirs, pen_expected=N // 5)
    # the segment itself inside the box (the exact zonotope depth), not only the radius overlapping
    assert (ours.d < -r).sum() > N // 20


def test_capsule_box_special_cases() -> None:
    # a segment through the box along x: depth = the smallest way out sideways, h_y + r
    box = Box((0.0, 0.0, 0.0), (0.3, 0.1, 0.2))
    res = shape_distance(Capsule((-1.0, 0.02, 0.0), (1.0, 0.02, 0.0), 0.05), box)
    assert res.d == pytest.approx(-(0.1 - 0.02) - 0.05, abs=1e-12)
    np.testing.assert_allclose(res.normal, [0.0, 1.0, 0.0], atol=1e-12)
    # a point (zero-length capsule = sphere) beside a face
    res = shape_distance(Capsule((0.0, 0.5, 0.0), (0.0, 0.5, 0.0), 0.1), box)
    assert res.d == pytest.approx(0.3, abs=1e-12)
    # a sphere against a rotated box: by the box's own frame
    rot = Box((0.0, 0.0, 0.0), (0.3, 0.1, 0.2), rpy=(0.0, 0.0, np.pi / 2))
    assert float(shape_distance(Capsule((0.5, 0, 0), (0.5, 0, 0), 0.1), rot).d) == pytest.approx(
        0.3, abs=1e-12
    )
    assert float(shape_distance(Capsule((0, 0, 0), (0, 0, 0.4), 0.1), Sphere((0.5, 0, 0.2), 0.1)).d) == (
        pytest.approx(0.3, abs=1e-12)
    )


def test_distance_functions_refuse_bad_input() -> None:
    with pytest.raises(InputError, match="r1 must be >= 0"):
        capsule_capsule([0, 0, 0], [1, 0, 0], -0.1, [0, 1, 0], [1, 1, 0], 0.1)
    with pytest.raises(InputError, match="center must be finite"):
        capsule_sphere([0, 0, 0], [1, 0, 0], 0.1, [0, np.nan, 0], 0.1)
    with pytest.raises(InputError, match="half_extents must be > 0"):
        capsule_box([0, 0, 0], [1, 0, 0], 0.1, [0, 1, 0], [0.1, 0.0, 0.1])
    with pytest.raises(InputError, match="first shape must be a Capsule"):
        shape_distance(Sphere((0, 0, 0), 0.1), Sphere((1, 0, 0), 0.1))  # type: ignore[arg-type]
