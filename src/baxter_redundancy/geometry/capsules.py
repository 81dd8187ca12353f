"""An arm's links as capsules, and their signed distance to a sphere obstacle.

A capsule is a segment ``a -> b`` swept by a ball of radius ``r``. The capsules are the arm's
model (:func:`baxter_redundancy.robots.capsules.model_of`): each end point fixed in one frame of
:meth:`Arm.frames` or the tool frame. Baxter's run between the modified-DH frame origins
o_0..o_7 (the wrist split at the w2 joint) with the URDF's collision radii; other arms' are
fitted to their links' collision meshes. An arm without a model is refused (never given
another arm's shapes).

The signed distance between capsule k and a sphere (c, R) is
``d_k = |c - p_k| - r_k - R`` with p_k the point of segment k closest to c:
positive when clear, negative when the two overlap (then -d_k is the depth).
Its gradient with respect to q is analytic: with n = (p_k - c)/|p_k - c| and
p_k = (1 - t) a_k + t b_k, ``dd_k/dq = n^T ((1 - t) J_a + t J_b)`` where J_a, J_b
are the linear Jacobians of the end points, column i = z_i x (x - o_i) for the
joints i that move the end point x (t needs no derivative: it is optimal or at a
bound, so its variation does not change the distance to first order).

Shapes: ``q`` (..., n); K capsules (the model's; 7 for Baxter); distances (..., K); gradients (..., K, n).

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.geometry import link_capsules, min_sphere_distance
    >>> arm = br.baxter.left_arm()
    >>> caps = link_capsules(arm, arm.pose("thesis_start"), frame="body")
    >>> caps.a.shape, caps.names[2]
    ((7, 3), 'upper_arm')
    >>> md = min_sphere_distance(arm, arm.pose("thesis_start"), [0.4, 0.26, 0.8], 0.05, frame="body")
    >>> caps.names[int(md.index)], round(float(md.distance), 3)
    ('upper_arm', 0.033)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import _kernels
from baxter_redundancy.kinematics.chain import PoseFrame
from baxter_redundancy.kinematics.transforms import to_base, to_body
from baxter_redundancy.robots import capsules as _models
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.capsules import CapsuleModel

__all__ = [
    "CAPSULE_NAMES",
    "Capsules",
    "MinDistance",
    "link_capsules",
    "min_sphere_distance",
    "segment_point_distance",
    "soft_min_sphere_distance",
    "sphere_distance",
    "sphere_distance_gradient",
]

# Baxter's capsule names (the model of :func:`baxter_redundancy.robots.capsules.baxter`); any arm's
# are its model's ``names`` (:func:`link_capsules` returns them).
CAPSULE_NAMES: tuple[str, ...] = _models.baxter().names


class Capsules(NamedTuple):
    """The arm's link capsules at configurations of batch shape (...).

    Attributes:
        a: segment start points (m), (..., K, 3).
        b: segment end points (m), (..., K, 3).
        radius: capsule radii (m), (K,).
        names: the K capsule names (the model's; :data:`CAPSULE_NAMES` for Baxter).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    radius: NDArray[np.float64]
    names: tuple[str, ...]


class MinDistance(NamedTuple):
    """The closest link to a sphere, for configurations of batch shape (...).

    Attributes:
        distance: signed distance (m) of the closest capsule, (...); negative = penetration.
        index: index of that capsule into the model's names, (...) int.
        gradient: d distance / dq (m/rad) of that capsule, (..., n); None unless asked for.
        distances: signed distances of all capsules, (..., K).
    """

    distance: NDArray[np.float64]
    index: NDArray[np.intp]
    gradient: NDArray[np.float64] | None
    distances: NDArray[np.float64]


def segment_point_distance(
    a: ArrayLike, b: ArrayLike, p: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Distance from points p to segments a -> b (all (..., 3), broadcast).

    Returns:
        (distance (...), t (...) in [0, 1], closest point a + t (b - a) (..., 3)).
        A zero-length segment gives t = 0.
    """
    a, b, p = (np.asarray(x, dtype=np.float64) for x in (a, b, p))
    ab = b - a
    den = np.einsum("...i,...i->...", ab, ab)
    num = np.einsum("...i,...i->...", p - a, ab)
    safe = np.where(den > 0.0, den, 1.0)
    t = np.clip(np.where(den > 0.0, num / safe, 0.0), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1), t, closest


def _endpoints(
    arm: Arm, model: CapsuleModel, F: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Capsule end points (..., K, 3) in {0} from frames F (..., n+1, 4, 4).

    A point p fixed in frame f is ``o_f + x_f p_0 + y_f p_1 + z_f p_2`` (added in this order, so a
    point at a frame's origin is that origin to the bit); in the tool frame (f = n + 1) the frame is
    ``F_n @ T_flange_tool``.
    """
    n = arm.n
    if int(max(model.a_frame.max(), model.b_frame.max())) > n:
        F = np.concatenate([F, (F[..., n, :, :] @ arm.T_flange_tool)[..., None, :, :]], axis=-3)
    ends = []
    for frames, pts in ((model.a_frame, model.a), (model.b_frame, model.b)):
        Ff = F[..., frames, :3, :]  # (..., K, 3, 4)
        p = pts  # (K, 3)
        x = Ff[..., :, 3] + Ff[..., :, 0] * p[:, None, 0]
        x = x + Ff[..., :, 1] * p[:, None, 1]
        x = x + Ff[..., :, 2] * p[:, None, 2]
        ends.append(x)
    return ends[0], ends[1]


def _check_frame(frame: str) -> None:
    if frame not in ("base", "body"):
        raise InputError(f"unknown frame {frame!r}; expected 'base' or 'body'")


def _check_arm(arm: Arm) -> CapsuleModel:
    model = _models.model_of(arm)
    if model is None:
        raise InputError(
            f"arm {arm.name!r} ({arm.robot}) has no collision capsules (Arm.capsules is None): give it a "
            "robots.capsules.CapsuleModel; another arm's shapes are never used"
        )
    if model.n != arm.n:
        raise InputError(f"the capsule model is for {model.n} joints, arm {arm.name!r} has {arm.n}")
    return model


def link_capsules(arm: Arm, q: ArrayLike, frame: PoseFrame = "base", check_limits: bool = True) -> Capsules:
    """The arm's K link capsules at ``q`` (..., n), in {0} (``"base"``) or {B} (``"body"``).

    Baxter's: shoulder (o0 -> o1, the s0 column), shoulder_offset (o1 -> o2, L1),
    upper_arm (o2 -> o3, L2), elbow (o3 -> o4, L3), forearm (o4 -> o5, L4),
    wrist (o5 -> w2 joint), hand (w2 -> tool point).

    Raises:
        InputError: the arm has no capsule model, or a bad ``q`` or ``frame``.
    """
    model = _check_arm(arm)
    _check_frame(frame)
    F = arm.frames(q, check_limits=check_limits)  # (..., n+1, 4, 4) in {0}
    a, b = _endpoints(arm, model, F)
    if frame == "body":
        a, b = to_body(arm.T_body_base, a), to_body(arm.T_body_base, b)
    return Capsules(a, b, model.radius.copy(), model.names)


def _sphere_args(center: ArrayLike, radius: float) -> tuple[NDArray[np.float64], float]:
    c = np.asarray(center, dtype=np.float64)
    if c.ndim == 0 or c.shape[-1] != 3 or not np.isfinite(c).all():
        raise InputError(f"sphere center must be finite with shape (..., 3), got {center!r}")
    r = float(radius)
    if not (np.isfinite(r) and r >= 0.0):
        raise InputError(f"sphere radius must be a finite number >= 0, got {radius!r}")
    return c, r


def _prepare(
    arm: Arm, q: ArrayLike, center: ArrayLike, radius: float, frame: PoseFrame, check_limits: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, tuple[int, ...]]:
    """Frames (N, n+1, 4, 4) in {0}, centers (N, 3) in {0}, radius and the batch shape."""
    _check_frame(frame)
    c, r = _sphere_args(center, radius)
    if frame == "body":  # work in {0}: distances and their gradients do not depend on the frame
        c = to_base(arm.T_body_base, c)
    Q = arm.check(q, check_limits)
    batch = np.broadcast_shapes(Q.shape[:-1], c.shape[:-1])
    Q = np.broadcast_to(Q, batch + (arm.n,)).reshape(-1, arm.n)
    # a writable copy whether or not c was broadcast: one specialisation of the kernel serves every call
    C = np.array(np.broadcast_to(c, batch + (3,)).reshape(-1, 3), dtype=np.float64, order="C")
    F = np.ascontiguousarray(arm.frames(Q, check_limits=False))  # (N, n+1, 4, 4) in {0}
    return F, C, r, batch


def _distances(
    arm: Arm, q: ArrayLike, center: ArrayLike, radius: float, frame: PoseFrame, check_limits: bool, grad: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Distances (..., K) and (with ``grad``) gradients (..., K, n): the compiled kernel."""
    model = _check_arm(arm)
    F, C, r, batch = _prepare(arm, q, center, radius, frame, check_limits)
    N, K = F.shape[0], model.K
    D = np.empty((N, K))
    G = np.empty((N, K, arm.n) if grad else (1, 1, 1))
    tool = np.ascontiguousarray(arm.T_flange_tool)
    _kernels.capsule_sphere_many(F, tool, _models.pack(model), C, r, grad, D, G)
    return D.reshape(batch + (K,)), (G.reshape(batch + (K, arm.n)) if grad else None)


def _distances_numpy(
    arm: Arm, q: ArrayLike, center: ArrayLike, radius: float, frame: PoseFrame, check_limits: bool, grad: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Reference implementation of :func:`_distances` in plain numpy (for the tests)."""
    model = _check_arm(arm)
    F, C, r, batch = _prepare(arm, q, center, radius, frame, check_limits)
    a, b = _endpoints(arm, model, F)  # (N, K, 3)
    cc = C[:, None, :]  # (N, 1, 3)
    dist, t, p = segment_point_distance(a, b, cc)  # (N, K), (N, K), (N, K, 3)
    d = dist - model.radius - r
    if not grad:
        return d.reshape(batch + d.shape[-1:]), None
    Z = F[:, None, 1:, :3, 2]  # (N, 1, n, 3) joint axes z_1..z_n
    O = F[:, None, 1:, :3, 3]  # (N, 1, n, 3) joint origins o_1..o_n
    joints = np.arange(arm.n)[None, :]
    Ja = np.cross(Z, a[..., :, None, :] - O) * (joints < model.a_moved_by[:, None])[..., None]  # (N, K, n, 3)
    Jb = np.cross(Z, b[..., :, None, :] - O) * (joints < model.b_moved_by[:, None])[..., None]
    Jp = (1.0 - t)[..., None, None] * Ja + t[..., None, None] * Jb
    safe = np.where(dist > 0.0, dist, 1.0)
    n = np.where((dist > 0.0)[..., None], (p - cc) / safe[..., None], 0.0)  # (N, K, 3)
    g = np.einsum("...kij,...kj->...ki", Jp, n)
    return d.reshape(batch + d.shape[-1:]), g.reshape(batch + g.shape[-2:])


def sphere_distance(
    arm: Arm,
    q: ArrayLike,
    center: ArrayLike,
    radius: float,
    frame: PoseFrame = "base",
    check_limits: bool = True,
) -> NDArray[np.float64]:
    """Signed distance (m) between every link capsule and a sphere, (..., K).

    Args:
        arm: the arm.
        q: joint configurations (rad), (..., n).
        center: sphere center (m) in ``frame``, (3,) or broadcastable (..., 3).
        radius: sphere radius (m), >= 0 (0 gives the distance to a point).
        frame: ``"base"`` ({0}) or ``"body"`` ({B}); the frame of ``center``.
        check_limits: reject configurations outside the joint limits.

    Returns:
        ``|c - p_k| - r_k - radius`` per capsule; negative = penetration.
    """
    return _distances(arm, q, center, radius, frame, check_limits, grad=False)[0]


def sphere_distance_gradient(
    arm: Arm,
    q: ArrayLike,
    center: ArrayLike,
    radius: float,
    frame: PoseFrame = "base",
    check_limits: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Signed distances (..., K) and their analytic gradients d d_k / dq (..., K, n).

    The gradient is zero for a capsule whose axis passes through the center
    (the distance is not differentiable there) and for the fixed shoulder column.
    """
    d, g = _distances(arm, q, center, radius, frame, check_limits, grad=True)
    assert g is not None
    return d, g


def min_sphere_distance(
    arm: Arm,
    q: ArrayLike,
    center: ArrayLike,
    radius: float,
    frame: PoseFrame = "base",
    gradient: bool = False,
    check_limits: bool = True,
) -> MinDistance:
    """The closest link to a sphere: its signed distance, index and (optionally) gradient.

    The gradient of the minimum is the gradient of the closest capsule's distance
    (exact wherever one capsule is strictly closest). Useful as a null-space
    objective: xi = k * gradient pushes the arm away from the sphere.

    See :func:`sphere_distance` for the arguments.
    """
    d, g = _distances(arm, q, center, radius, frame, check_limits, grad=gradient)
    idx = np.argmin(d, axis=-1)
    dmin = np.take_along_axis(d, idx[..., None], axis=-1)[..., 0]
    gmin = None
    if g is not None:
        gmin = np.take_along_axis(g, idx[..., None, None], axis=-2)[..., 0, :]
    return MinDistance(dmin, idx, gmin, d)


def soft_min_sphere_distance(
    arm: Arm,
    q: ArrayLike,
    center: ArrayLike,
    radius: float,
    beta: float = 100.0,
    frame: PoseFrame = "base",
    check_limits: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A smooth minimum of the link-sphere distances and its gradient.

    ``s = -log(sum_k exp(-beta d_k)) / beta``, with ``min d - log(K) / beta <= s <= min d``;
    its gradient ``sum_k softmax(-beta d)_k dd_k/dq`` does not jump when another link
    becomes the closest, which suits a null-space objective xi = k grad s.

    Args:
        beta: sharpness (1/m); 100 /m gives s within log(7)/100 = 2 cm of the minimum.
        (others): as :func:`sphere_distance`.

    Returns:
        (s (...), ds/dq (..., n)).
    """
    if not (np.isfinite(beta) and beta > 0):
        raise InputError(f"beta must be a positive number (1/m), got {beta!r}")
    d, g = _distances(arm, q, center, radius, frame, check_limits, grad=True)
    assert g is not None
    m = d.min(axis=-1, keepdims=True)
    e = np.exp(-beta * (d - m))  # (..., K), the largest term is 1: no overflow
    total = e.sum(axis=-1, keepdims=True)
    s = m[..., 0] - np.log(total[..., 0]) / beta
    w = e / total
    return s, np.einsum("...k,...ki->...i", w, g)
