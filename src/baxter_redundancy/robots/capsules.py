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

__all__ = ["PACK_COLUMNS", "CapsuleModel", "baxter", "model_of", "pack"]

# Columns of :func:`pack`'s rows: a_frame, b_frame, a (3), b (3), radius, a_moved_by, b_moved_by.
PACK_COLUMNS = 11


def _frozen(x: ArrayLike, shape: tuple[int, ...], what: str, dtype: type = np.float64) -> NDArray[Any]:
    arr = np.array(x, dtype=dtype)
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
        K = len(self.names)
        if K == 0 or len(set(self.names)) != K:
            raise InputError(f"capsule names must be distinct and not empty, got {self.names!r}")
        object.__setattr__(self, "names", tuple(str(s) for s in self.names))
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
        for i, j in self.exclude:
            i, j = int(min(i, j)), int(max(i, j))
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
                names=tuple(d["names"]),
                a_frame=d["a_frame"],
                a=d["a"],
                b_frame=d["b_frame"],
                b=d["b"],
                radius=d["radius"],
                n=int(d.get("n", 7)),
                exclude=tuple(tuple(p) for p in d.get("exclude", ())),
                source=str(d.get("source", "")),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise InputError(f"not a capsule model description: {e}") from None


@functools.cache
def baxter() -> CapsuleModel:
    """Baxter's arm capsules, the model of :mod:`baxter_redundancy.geometry.capsules`.

    Segments between the modified-DH frame origins o_0..o_7 (each the origin of its own frame), the
    wrist split at the w2 joint (on the z axis of frame {7}, ``L6 - W1_TO_W2`` before the hand frame),
    the hand ending at the tool point; radii from the URDF's collision cylinders
    (:data:`~baxter_redundancy.robots.baxter_data.CAPSULE_RADIUS`). Self-collision exclusions:
    the adjacent pairs and the three pairs one short link apart that overlap at every posture or at
    the thesis start (:mod:`baxter_redundancy.geometry.proximity`).
    """
    from baxter_redundancy.robots import baxter_data as data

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
