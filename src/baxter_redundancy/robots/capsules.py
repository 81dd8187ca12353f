"""An arm's collision model as data: capsules whose end points are fixed in the chain's frames.

A capsule is a segment ``a -> b`` swept by a ball of radius ``r``. Each end point is fixed in one
frame of :meth:`Arm.frames <baxter_redundancy.robots.Arm.frames>`: frame index 0 is {0} (the
chain's base link), i = 1..n the frame of joint i (it turns with joints 1..i), and n + 1 the tool
frame (``F_n @ T_flange_tool``, so a capsule can end at the tool point whatever tool is mounted).
A point on the z axis of frame i (x = y = 0) does not move with joint i: it is moved by joints
1..i-1 only (:attr:`CapsuleModel.a_moved_by`), which the distance Jacobians use to skip a column
that is zero.

The model is the robot's data: Baxter's (:func:`baxter`) runs between the modified-DH frame
origins with the URDF's collision radii; other arms' are fitted to their links' collision
geometry. Self-collision pairs that are never checked (adjacent links that touch at their joint)
are listed in :attr:`CapsuleModel.exclude`.

Example:
    >>> from baxter_redundancy.robots import capsules
    >>> m = capsules.baxter()
    >>> m.names[2], m.K, m.a_frame.tolist(), m.b_moved_by.tolist()
    ('upper_arm', 7, [0, 1, 2, 3, 4, 5, 7], [0, 1, 2, 3, 4, 6, 7])
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError

__all__ = ["PACK_COLUMNS", "CapsuleModel", "baxter", "builtin", "fit_capsule", "model_of", "pack"]

# Columns of :func:`pack`'s rows: a_frame, b_frame, a (3), b (3), radius, a_moved_by, b_moved_by.
PACK_COLUMNS = 11


def _whole(v: Any) -> bool:
    """Whether ``v`` is a whole number (an int, or a float such as 2.0 read from JSON) of moderate size."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return False
    if isinstance(v, (int, np.integer)):
        return abs(int(v)) < 2**31
    return bool(np.isfinite(v)) and float(v).is_integer() and abs(v) < 2**31


def _frozen(x: ArrayLike, shape: tuple[int, ...], what: str, dtype: type = np.float64) -> NDArray[Any]:
    if dtype is np.int64:  # frame indices: whole numbers only (1.5 is an error, not frame 1)
        raw = np.array(x, dtype=object)
        if raw.shape != shape:
            raise InputError(f"capsule {what} must have shape {shape}, got {raw.shape}")
        flat = raw.reshape(-1).tolist()
        if not all(_whole(v) for v in flat):
            raise InputError(f"capsule {what} must be whole frame indices, got {flat!r}"[:200])
        x = [int(v) for v in flat]
    arr = np.array(x, dtype=dtype).reshape(shape)
    if arr.shape != shape:
        raise InputError(f"capsule {what} must have shape {shape}, got {arr.shape}")
    if dtype is np.float64 and not np.isfinite(arr).all():
        raise InputError(f"capsule {what} must be finite, got {arr!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class CapsuleModel:
    """K capsules on an n-joint chain.

    Attributes:
        names: the K capsule names.
        a_frame, b_frame: the frame (0..n+1, see the module docstring) each end point is fixed in, (K,).
        a, b: the end points in those frames (m), (K, 3).
        radius: the radii (m), (K,), > 0.
        n: the chain's joint count.
        exclude: capsule index pairs (i < j) never checked against each other (self-collision).
        source: where the shapes come from (for the run metadata and the docs).
    """

    names: tuple[str, ...]
    a_frame: NDArray[np.int64]
    a: NDArray[np.float64]
    b_frame: NDArray[np.int64]
    b: NDArray[np.float64]
    radius: NDArray[np.float64]
    n: int = 7
    exclude: tuple[tuple[int, int], ...] = ()
    source: str = ""
    _moved: tuple[NDArray[np.int64], NDArray[np.int64]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if isinstance(self.names, str) or not all(isinstance(s, str) and s for s in self.names):
            raise InputError(f"capsule names must be non-empty strings, got {self.names!r}"[:200])
        K = len(self.names)
        if K == 0 or len(set(self.names)) != K:
            raise InputError(f"capsule names must be distinct and not empty, got {self.names!r}")
        object.__setattr__(self, "names", tuple(self.names))
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise InputError(f"capsule model joint count n must be an integer >= 1, got {self.n!r}")
        object.__setattr__(self, "n", int(self.n))
        for attr in ("a_frame", "b_frame"):
            f = _frozen(getattr(self, attr), (K,), attr, np.int64)
            if np.any((f < 0) | (f > self.n + 1)):
                raise InputError(f"capsule {attr} must be frame indices 0..{self.n + 1}, got {f.tolist()}")
            object.__setattr__(self, attr, f)
        for attr in ("a", "b"):
            object.__setattr__(self, attr, _frozen(getattr(self, attr), (K, 3), attr))
        r = _frozen(self.radius, (K,), "radius")
        if np.any(~(r > 0)):
            raise InputError(f"capsule radii must be > 0, got {r.tolist()}")
        object.__setattr__(self, "radius", r)
        pairs = []
        for p in self.exclude:
            ok = len(p) == 2 and all(_whole(v) for v in p)
            if not ok:
                raise InputError(f"excluded capsule pair {tuple(p)!r} is not two capsule indices"[:200])
            i, j = int(min(p)), int(max(p))
            if not (0 <= i < j < K):
                raise InputError(f"excluded capsule pair ({i}, {j}) is not two of the {K} capsules")
            pairs.append((i, j))
        object.__setattr__(self, "exclude", tuple(sorted(set(pairs))))
        moved = (self._moved_by(self.a_frame, self.a), self._moved_by(self.b_frame, self.b))
        object.__setattr__(self, "_moved", moved)

    def _moved_by(self, frame: NDArray[np.int64], p: NDArray[np.float64]) -> NDArray[np.int64]:
        on_axis = (p[:, 0] == 0.0) & (p[:, 1] == 0.0) & (frame <= self.n)
        out = np.minimum(frame, self.n) - on_axis.astype(np.int64)
        out = np.maximum(out, 0)
        out.setflags(write=False)
        return out

    @property
    def K(self) -> int:
        """The number of capsules."""
        return len(self.names)

    @property
    def a_moved_by(self) -> NDArray[np.int64]:
        """How many joints (1..m) move each start point, (K,)."""
        return self._moved[0]

    @property
    def b_moved_by(self) -> NDArray[np.int64]:
        """How many joints (1..m) move each end point, (K,)."""
        return self._moved[1]

    @property
    def own_pairs(self) -> tuple[tuple[int, int], ...]:
        """The self-collision pairs checked: every (i, j), i < j, not in :attr:`exclude`."""
        K = self.K
        return tuple((i, j) for i in range(K) for j in range(i + 1, K) if (i, j) not in self.exclude)

    @property
    def driven(self) -> NDArray[np.int64]:
        """The capsules some joint moves (the others, fixed to the base, are never a driven side), (k,)."""
        return np.flatnonzero(np.maximum(self.a_moved_by, self.b_moved_by) > 0).astype(np.int64)

    def describe(self) -> dict[str, Any]:
        """The model as plain data (JSON-ready), for run metadata; :meth:`from_dict` reads it back."""
        return {
            "names": list(self.names),
            "a_frame": self.a_frame.tolist(),
            "a": self.a.tolist(),
            "b_frame": self.b_frame.tolist(),
            "b": self.b.tolist(),
            "radius": self.radius.tolist(),
            "n": self.n,
            "exclude": [list(p) for p in self.exclude],
            "source": self.source,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CapsuleModel:
        """The model from :meth:`describe`'s data."""
        try:
            return cls(
                names=d["names"] if isinstance(d["names"], str) else tuple(d["names"]),
                a_frame=d["a_frame"],
                a=d["a"],
                b_frame=d["b_frame"],
                b=d["b"],
                radius=d["radius"],
                n=d.get("n", 7),
                exclude=tuple(tuple(p) for p in d.get("exclude", ())),
                source=str(d.get("source", "")),
            )
        except (KeyError, TypeError, ValueError, OverflowError) as e:
            raise InputError(f"not a capsule model description: {e}") from None


@functools.cache
def baxter() -> CapsuleModel:
    """Baxter's arm capsules, the model of :mod:`baxter_redundancy.geometry.capsules`.

    Segments between the modified-DH frame origins o_0..o_7 (each the origin of its own frame), the
    wrist split at the w2 joint (on the z axis of frame {7}, ``L6 - W1_TO_W2`` before the hand frame),
    the hand ending at the tool point; radii from the URDF's collision cylinders
    (:data:`~baxter_redundancy.robots.baxter.data.CAPSULE_RADIUS`). Self-collision exclusions:
    the adjacent pairs and the three pairs one short link apart that overlap at every posture or at
    the thesis start (:mod:`baxter_redundancy.geometry.proximity`).
    """
    from baxter_redundancy.robots.baxter import data

    w2 = (0.0, 0.0, -(data.L6 - data.W1_TO_W2))
    zero = (0.0, 0.0, 0.0)
    return CapsuleModel(
        names=data.CAPSULE_NAMES,
        a_frame=[0, 1, 2, 3, 4, 5, 7],
        a=[zero, zero, zero, zero, zero, zero, w2],
        b_frame=[1, 2, 3, 4, 5, 7, 8],
        b=[zero, zero, zero, zero, zero, w2, zero],
        radius=[data.CAPSULE_RADIUS[k] for k in data.CAPSULE_NAMES],
        n=7,
        # adjacent capsules share an end; shoulder-upper_arm and upper_arm-forearm overlap through the
        # 0.069 m offsets of s1 and e1 at every posture, forearm-hand through the wrist (geometry.proximity)
        exclude=((0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (0, 2), (2, 4), (4, 6)),
        source="Baxter URDF collision cylinders (baxter_description, BSD), segments between the DH origins",
    )


def _capsule_around(
    P: NDArray[np.float64], c: NDArray[np.float64], u: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """The least-radius capsule with axis line ``c + s u`` (u unit) containing the points P (M, 3)."""
    d = P - c
    s = d @ u  # (M,) axial coordinates
    rho2 = np.einsum("ij,ij->i", d, d) - s * s
    r = float(np.sqrt(max(rho2.max(), 0.0)))
    h = np.sqrt(np.maximum(r * r - rho2, 0.0))
    t1 = float(np.max(s - h))  # every point within r of the segment [t0, t1]
    t0 = float(np.min(s + h))
    if t0 > t1:  # a ball suffices: any point of [t1, t0]
        t0 = t1 = 0.5 * (t0 + t1)
    return c + t0 * u, c + t1 * u, r


MAX_FIT_COORDINATE = 1e6  # m: fit_capsule's points (a link's mesh) lie well within this of its frame


def fit_capsule(
    points: ArrayLike, axis_hint: ArrayLike | None = None, margin: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """A small capsule containing every point: end points a, b (3,) and radius r (m).

    The axis starts along the points' principal direction (PCA) or ``axis_hint`` (e.g. the joint
    axis), whichever gives the smaller capsule, and its direction and offset are then refined
    (Nelder-Mead) to the least volume ``pi r^2 |b - a| + 4/3 pi r^3``, with r the least radius that
    contains every point for that axis line (so the end points follow from the points too). A final
    check confirms every point lies within ``r`` of the segment; ``margin`` (m) is added to r.

    Args:
        points: (M, 3), M >= 1, finite (a mesh's vertices: the capsule of a convex hull is that of its
            vertices).
        axis_hint: a direction (3,) to try besides the principal one.
        margin: added to the radius (m), >= 0.

    Example:
        >>> import numpy as np
        >>> P = np.array([[0, 0, 0], [0, 0, 1], [0.1, 0, 0.5], [-0.1, 0, 0.5]])
        >>> a, b, r = fit_capsule(P, axis_hint=[0, 0, 1])
        >>> round(r, 3), round(float(np.linalg.norm(b - a)), 3) <= 1.0
        (0.1, True)
    """
    from scipy.optimize import minimize

    try:
        P = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"points must be a finite (M, 3) array of numbers, got {points!r}"[:200]) from None
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0 or not np.isfinite(P).all():
        raise InputError(f"points must be a finite (M, 3) array, M >= 1, got shape {P.shape}")
    if np.abs(P).max() > MAX_FIT_COORDINATE:  # squared distances would overflow to inf and nan
        raise InputError(
            f"points must be within {MAX_FIT_COORDINATE:g} m of the origin, got {np.abs(P).max():g} m"
        )
    c0 = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c0, full_matrices=False)
    axes = [Vt[0]]
    if axis_hint is not None:
        h = np.asarray(axis_hint, dtype=np.float64)
        if h.shape != (3,) or not np.linalg.norm(h) > 0:
            raise InputError(f"axis_hint must be a non-zero (3,) direction, got {axis_hint!r}")
        axes.append(h / np.linalg.norm(h))

    def unpack(
        x: NDArray[np.float64], e1: NDArray[np.float64], e2: NDArray[np.float64], u0: NDArray[np.float64]
    ):
        u = u0 + x[0] * e1 + x[1] * e2
        u = u / np.linalg.norm(u)
        return c0 + x[2] * e1 + x[3] * e2, u

    def volume(a: NDArray[np.float64], b: NDArray[np.float64], r: float) -> float:
        return float(np.pi * r * r * np.linalg.norm(b - a) + 4.0 / 3.0 * np.pi * r**3)

    best: tuple[NDArray[np.float64], NDArray[np.float64], float] | None = None
    for u0 in axes:
        e1 = np.cross(u0, [1.0, 0.0, 0.0] if abs(u0[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u0, e1)

        def f(x: NDArray[np.float64], e1=e1, e2=e2, u0=u0) -> float:
            c, u = unpack(x, e1, e2, u0)
            return volume(*_capsule_around(P, c, u))

        res = minimize(
            f, np.zeros(4), method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-12, "maxiter": 4000}
        )
        for x in (np.zeros(4), res.x):
            cap = _capsule_around(P, *unpack(x, e1, e2, u0))
            if best is None or volume(*cap) < volume(*best):
                best = cap
    assert best is not None
    a, b, r = best
    # cover check: the distance of every point to the segment is at most r (to rounding)
    ab = b - a
    den = float(ab @ ab)
    t = np.clip(((P - a) @ ab) / den, 0.0, 1.0) if den > 0 else np.zeros(len(P))
    dist = np.linalg.norm(P - (a + t[:, None] * ab), axis=1)
    r = max(r, float(dist.max())) * (1.0 + 1e-12) + float(margin)
    return a, b, r


@functools.cache
def builtin(name: str) -> CapsuleModel | None:
    """The shipped capsule model of built-in arm ``name`` (``robots/data/<name>/capsules.json``), or None.

    The numbers are fitted by ``tools/fit_capsules.py`` (which names the package, version and mesh
    file of every capsule in the file's ``meshes`` entry); the meshes are not shipped.
    """
    import json
    from importlib import resources

    if name == "baxter":
        return baxter()
    f = resources.files("baxter_redundancy.robots").joinpath("data", name, "capsules.json")
    if not f.is_file():
        return None
    return CapsuleModel.from_dict(json.loads(f.read_text("utf-8")))


def pack(model: CapsuleModel) -> NDArray[np.float64]:
    """The model as the compiled kernels read it: (K, :data:`PACK_COLUMNS`) rows a_frame, b_frame,
    a (3), b (3), radius, a_moved_by, b_moved_by (frame indices and counts as floats)."""
    out = np.column_stack(
        [model.a_frame, model.b_frame, model.a, model.b, model.radius, model.a_moved_by, model.b_moved_by]
    ).astype(np.float64)
    return np.ascontiguousarray(out)


def model_of(arm: Any) -> CapsuleModel | None:
    """The capsule model of an :class:`~baxter_redundancy.robots.Arm`, or None where it has none.

    The one accessor every consumer (distances, avoidance, MuJoCo, the report) uses, so that the
    way an arm carries its model can change in one place.
    """
    caps = getattr(arm, "capsules", None)
    if isinstance(caps, CapsuleModel):
        return caps
    if caps == "baxter":
        return baxter()
    return None
