"""Obstacles and scenes: shapes that stay put or move, loaded from Python or from TOML ``[[obstacle]]`` tables.

An :class:`Obstacle` is a named shape (:mod:`.shapes`) in {B}, fixed, moving at a constant ``velocity``
(m/s, its reference point at ``center + velocity t``), or along ``waypoints``: rows ``(t, x, y, z)``
(s, m) of its reference point, linear between them, held at the first before ``t_0`` and at the last
after ``t_end`` (velocity 0 there). Obstacles translate; they do not turn.

TOML (angles in degrees at this edge, like the experiment files)::

    [[obstacle]]
    name = "ball"
    shape = "sphere"          # sphere | capsule | box
    center = [0.5, 0.45, 0.52]
    radius = 0.05
    velocity = [0.0, -0.1, 0.0]

    [[obstacle]]
    name = "table"
    shape = "box"
    center = [0.8, 0.0, -0.25]
    half_extents = [0.4, 0.6, 0.02]
    rpy_deg = [0.0, 0.0, 10.0]

    [[obstacle]]
    name = "pole"
    shape = "capsule"
    a = [0.7, -0.3, -0.2]
    b = [0.7, -0.3, 0.6]
    radius = 0.03
    waypoints = [[0.0, 0.7, -0.3, 0.2], [2.0, 0.7, 0.1, 0.2]]   # (t, x, y, z) of the mid-point

Every error is a :class:`~baxter_redundancy.errors.ConfigError` naming the source, the obstacle (index
and name) and the key.

Example:
    >>> from baxter_redundancy.geometry import Scene
    >>> scene = Scene.from_mappings([{"name": "ball", "shape": "sphere", "center": [0.5, 0.0, 0.2],
    ...                               "radius": 0.05, "velocity": [0.0, 0.1, 0.0]}])
    >>> state = scene.at(2.0)
    >>> state.position.tolist(), state.velocity.tolist()
    ([[0.5, 0.2, 0.2]], [[0.0, 0.1, 0.0]])
    >>> Scene.from_mappings([{"name": "ball", "shape": "sphere", "center": [0.5, 0.0, 0.2], "raduis": 1}])
    Traceback (most recent call last):
    ...
    baxter_redundancy.errors.ConfigError: scene: [[obstacle]] 0 ("ball"): unknown key raduis; expected one of name, shape, center, radius, a, b, half_extents, rpy_deg, quat_wxyz, velocity, waypoints
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.geometry.shapes import MAX_EXTENT, Box, Capsule, Shape, Sphere
from baxter_redundancy.validate import (
    Choice,
    Error,
    Real,
    Rule,
    Vector,
    Vectors,
    fields_table,
    from_mapping,
    spec,
    toml_problem,
)

__all__ = ["Obstacle", "ObstacleTable", "Scene", "SceneState", "scene_keys_markdown"]

# Scene coordinates (m): Baxter reaches about 1.1 m from a shoulder; 10 m is generous, 1e300 refused.
REACH_M = 10.0
MAX_SPEED = 10.0  # m/s of an obstacle: faster than anything a 1 kHz loop could avoid
MAX_TIME = 1e6  # s of a waypoint (11.6 days)
MAX_NAME = 128


class SceneState(NamedTuple):
    """A scene at one time.

    Attributes:
        t: the time (s).
        names: obstacle names, (M,).
        shapes: the shapes placed at time t.
        position: reference points (m) in {B}, (M, 3).
        velocity: their velocities (m/s), (M, 3).
    """

    t: float
    names: tuple[str, ...]
    shapes: tuple[Shape, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]


def _waypoint_array(waypoints: ArrayLike, what: str) -> NDArray[np.float64]:
    try:
        W = np.array(waypoints, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be rows (t, x, y, z) of numbers, got {waypoints!r}") from None
    if W.ndim != 2 or W.shape[1] != 4 or W.shape[0] < 2 or not np.isfinite(W).all():
        raise InputError(f"{what} must be at least 2 finite rows (t, x, y, z) (s, m), got {W.tolist()!r}")
    if not (np.diff(W[:, 0]) > 0).all():
        raise InputError(f"{what} times must increase strictly, got {W[:, 0].tolist()}")
    W.setflags(write=False)
    return W


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A named shape in {B}, fixed or moving (translating).

    Args:
        name: a non-empty name (unique within a :class:`Scene`).
        shape: a :class:`Sphere`, :class:`Capsule` or :class:`Box`, placed at t = 0 (or, with
            ``waypoints``, any placement: its reference point then follows the waypoints).
        velocity: constant velocity (m/s) of the whole shape, (3,); None: not moving this way.
        waypoints: rows ``(t, x, y, z)`` (s, m), at least 2, times strictly increasing: the positions of
            the shape's reference point (``shape.center``); at most one of ``velocity`` and ``waypoints``.

    Raises:
        InputError: a bad argument (named).
    """

    name: str
    shape: Shape
    velocity: NDArray[np.float64] | None = None
    waypoints: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or len(self.name) > MAX_NAME:
            raise InputError(
                f"Obstacle name must be a non-empty string of <= {MAX_NAME} characters, got {self.name!r}"
            )
        if not isinstance(self.shape, Sphere | Capsule | Box):
            raise InputError(
                f"obstacle {self.name!r}: shape must be a Sphere, Capsule or Box, got {type(self.shape).__name__}"
            )
        if self.velocity is not None and self.waypoints is not None:
            raise InputError(f"obstacle {self.name!r}: give velocity or waypoints, not both")
        if self.velocity is not None:
            v = np.array(self.velocity, dtype=np.float64)
            if v.shape != (3,) or not np.isfinite(v).all() or np.abs(v).max() > MAX_SPEED:
                raise InputError(
                    f"obstacle {self.name!r}: velocity must be 3 finite numbers within +-{MAX_SPEED:g} m/s, "
                    f"got {self.velocity!r}"
                )
            v.setflags(write=False)
            object.__setattr__(self, "velocity", v)
        if self.waypoints is not None:
            W = _waypoint_array(self.waypoints, f"obstacle {self.name!r}: waypoints")
            object.__setattr__(self, "waypoints", W)

    @property
    def moving(self) -> bool:
        """True when the obstacle has a velocity or waypoints."""
        return self.velocity is not None or self.waypoints is not None

    def motion(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(offset (3,) from the shape as given, velocity (3,)) at time ``t`` (s)."""
        if self.velocity is not None:
            return self.velocity * t, self.velocity.copy()
        if self.waypoints is not None:
            W = self.waypoints
            times, pts = W[:, 0], W[:, 1:]
            if t <= times[0]:
                p, v = pts[0], np.zeros(3)
            elif t >= times[-1]:
                p, v = pts[-1], np.zeros(3)
            else:
                k = int(np.searchsorted(times, t, side="right")) - 1
                v = (pts[k + 1] - pts[k]) / (times[k + 1] - times[k])
                p = pts[k] + (t - times[k]) * v
            return p - self.shape.center, v
        return np.zeros(3), np.zeros(3)

    def at(self, t: float) -> tuple[Shape, NDArray[np.float64]]:
        """(the shape placed at time ``t``, its velocity (m/s), (3,))."""
        offset, v = self.motion(t)
        return (self.shape.translated(offset) if self.moving else self.shape), v


# ---------------------------------------------------------------------------- TOML tables
_POSITION = Vector(3, Real(-REACH_M, REACH_M))
_SIZE = Real(0.0, REACH_M, open_lo=True)


@dataclass(frozen=True)
class _Name(Rule):
    def problem(self, v: Any) -> str | None:
        if isinstance(v, str) and 0 < len(v) <= MAX_NAME:
            return None
        return f"must be a non-empty string of at most {MAX_NAME} characters, got {v!r}"

    def describe(self) -> str:
        return f"string, 1 to {MAX_NAME} characters"


# Which keys each shape needs and which it accepts.
_SHAPE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "sphere": (("center", "radius"), ("center", "radius")),
    "capsule": (("a", "b", "radius"), ("a", "b", "radius")),
    "box": (("center", "half_extents"), ("center", "half_extents", "rpy_deg", "quat_wxyz")),
}
_MOTION_KEYS = ("velocity", "waypoints")


@dataclass
class ObstacleTable:
    """``[[obstacle]]``: one obstacle of a scene (in {B}; angles in degrees)."""

    name: str | None = field(default=None, metadata=spec(_Name(), "", "unique name (default obstacle<i>)"))
    shape: str | None = field(
        default=None, metadata=spec(Choice(tuple(_SHAPE_KEYS)), "", "required: sphere, capsule or box")
    )
    center: list[float] | None = field(
        default=None, metadata=spec(_POSITION, "m", "sphere, box: centre in {B} (with waypoints: optional)")
    )
    radius: float | None = field(default=None, metadata=spec(_SIZE, "m", "sphere, capsule"))
    a: list[float] | None = field(
        default=None, metadata=spec(_POSITION, "m", "capsule: segment start in {B}")
    )
    b: list[float] | None = field(default=None, metadata=spec(_POSITION, "m", "capsule: segment end in {B}"))
    half_extents: list[float] | None = field(
        default=None, metadata=spec(Vector(3, _SIZE), "m", "box: half side lengths, each > 0")
    )
    rpy_deg: list[float] | None = field(
        default=None,
        metadata=spec(Vector(3, Real(-360.0, 360.0)), "deg", "box: roll, pitch, yaw (URDF order); default 0"),
    )
    quat_wxyz: list[float] | None = field(
        default=None,
        metadata=spec(
            Vector(4, Real(-1.0, 1.0), nonzero=True), "1", "box: orientation quaternion (w, x, y, z)"
        ),
    )
    velocity: list[float] | None = field(
        default=None, metadata=spec(Vector(3, Real(-MAX_SPEED, MAX_SPEED)), "m/s", "constant velocity")
    )
    waypoints: list[list[float]] | None = field(
        default=None,
        metadata=spec(
            Vectors(
                Vector(
                    4, (Real(0.0, MAX_TIME), *(Real(-REACH_M, REACH_M),) * 3), entries=("t", "x", "y", "z")
                )
            ),
            "s, m",
            "rows (t, x, y, z) of the reference point, times increasing",
        ),
    )

    def check(self, name: Callable[[str], str], error: Error, given: set[str]) -> None:
        """The shape is given, has the keys it needs and none of another shape's; one motion at most."""
        if self.shape is None:
            raise error(f"{name('shape')} is required: one of {', '.join(_SHAPE_KEYS)}")
        needed, allowed = _SHAPE_KEYS[self.shape]
        shape_keys = {k for _, (_, acc) in _SHAPE_KEYS.items() for k in acc}
        for k in sorted(given & shape_keys - set(allowed)):
            raise error(
                f"{name(k)} does not apply to a {self.shape}; a {self.shape} takes {', '.join(allowed)}"
            )
        for k in needed:
            if k == "center" and self.waypoints is not None:
                continue
            if getattr(self, k) is None:
                raise error(f"{name(k)} is required for a {self.shape}")
        if self.rpy_deg is not None and self.quat_wxyz is not None:
            raise error(f"{name('rpy_deg')} and quat_wxyz are both given; give one orientation")
        if self.velocity is not None and self.waypoints is not None:
            raise error(f"{name('velocity')} and waypoints are both given; give one motion")
        if self.waypoints is not None:
            if len(self.waypoints) < 2:
                raise error(
                    f"{name('waypoints')} needs at least 2 rows (t, x, y, z), got {len(self.waypoints)}"
                )
            times = [w[0] for w in self.waypoints]
            for i in range(1, len(times)):
                if not times[i] > times[i - 1]:
                    raise error(
                        f"{name('waypoints')} times must increase strictly: row {i} has t = {times[i]!r} s "
                        f"after t = {times[i - 1]!r} s"
                    )
        if self.shape == "capsule" and self.a is not None and self.b is not None:
            if (
                max(abs(x) for x in (*self.a, *self.b)) > MAX_EXTENT
            ):  # pragma: no cover - REACH_M < MAX_EXTENT
                raise error(f"{name('a')} is out of range")

    def build(self, name: str) -> Obstacle:
        """The :class:`Obstacle` of this (checked) table."""
        center = self.center
        if center is None and self.waypoints is not None:
            center = list(self.waypoints[0][1:])
        shape: Shape
        if self.shape == "sphere":
            shape = Sphere(center, self.radius)
        elif self.shape == "capsule":
            shape = Capsule(self.a, self.b, self.radius)
        else:
            kw: dict[str, Any] = {}
            if self.rpy_deg is not None:
                kw["rpy"] = tuple(math.radians(x) for x in self.rpy_deg)
            if self.quat_wxyz is not None:
                kw["quaternion"] = tuple(self.quat_wxyz)
            shape = Box(center, self.half_extents, **kw)
        return Obstacle(name, shape, velocity=self.velocity, waypoints=self.waypoints)


def _obstacle_name(given: Mapping[str, Any], i: int) -> str:
    n = given.get("name")
    return n if isinstance(n, str) and 0 < len(n) <= MAX_NAME else f"obstacle{i}"


class Scene:
    """Obstacles in {B}; ``scene.at(t)`` places them at time t.

    Args:
        obstacles: the obstacles (names unique).

    Raises:
        InputError: not obstacles, or a name given twice.
    """

    def __init__(self, obstacles: Sequence[Obstacle] = ()) -> None:
        obs = tuple(obstacles)
        seen: set[str] = set()
        for i, o in enumerate(obs):
            if not isinstance(o, Obstacle):
                raise InputError(f"scene obstacle {i} must be an Obstacle, got {type(o).__name__}")
            if o.name in seen:
                raise InputError(
                    f"scene obstacle {i}: the name {o.name!r} is used twice; names must be unique"
                )
            seen.add(o.name)
        self.obstacles: tuple[Obstacle, ...] = obs

    def __len__(self) -> int:
        return len(self.obstacles)

    def __iter__(self) -> Iterator[Obstacle]:
        return iter(self.obstacles)

    def __getitem__(self, i: int) -> Obstacle:
        return self.obstacles[i]

    @property
    def names(self) -> tuple[str, ...]:
        """The obstacle names, in order."""
        return tuple(o.name for o in self.obstacles)

    @property
    def moving(self) -> bool:
        """True when some obstacle moves."""
        return any(o.moving for o in self.obstacles)

    def at(self, t: float = 0.0) -> SceneState:
        """The obstacles placed at time ``t`` (s): shapes, reference points (M, 3) and velocities (M, 3)."""
        t = Real(-MAX_TIME, MAX_TIME).check(t, "t")
        placed = [o.at(t) for o in self.obstacles]
        shapes = tuple(s for s, _ in placed)
        pos = np.array([s.center for s in shapes]).reshape(-1, 3)
        vel = np.array([v for _, v in placed]).reshape(-1, 3)
        return SceneState(t, self.names, shapes, pos, vel)

    @classmethod
    def from_mappings(cls, tables: Sequence[Mapping[str, Any]], source: str = "scene") -> Scene:
        """A scene from ``[[obstacle]]`` tables (a list of mappings; keys as in :class:`ObstacleTable`).

        Raises:
            ConfigError: ``"<source>: [[obstacle]] <i> ("<name>"): <key> ..."``: an unknown or misplaced key,
                a missing one, a wrong type or a value out of range (negative radius, NaN, a flat box...),
                or a name used twice.
        """
        if isinstance(tables, Mapping) or not isinstance(tables, Sequence) or isinstance(tables, str):
            raise ConfigError(f"{source}: [[obstacle]] must be a list of tables, got {type(tables).__name__}")
        obstacles: list[Obstacle] = []
        seen: dict[str, int] = {}
        for i, given in enumerate(tables):
            if not isinstance(given, Mapping):
                raise ConfigError(f"{source}: [[obstacle]] {i} must be a table, got {given!r}")
            name = _obstacle_name(given, i)
            prefix = f'{source}: [[obstacle]] {i} ("{name}"): '
            table = from_mapping(ObstacleTable, given, str, ConfigError, prefix=prefix, allow_none=False)
            if name in seen:
                raise ConfigError(f"{prefix}name {name!r} is already used by [[obstacle]] {seen[name]}")
            seen[name] = i
            try:
                obstacles.append(table.build(name))
            except InputError as exc:  # pragma: no cover - the table's rules catch these first
                raise ConfigError(f"{prefix}{exc}") from None
        return cls(obstacles)

    @classmethod
    def from_toml(cls, path: str | Path) -> Scene:
        """A scene from the ``[[obstacle]]`` tables of a TOML file (other tables are ignored).

        Raises:
            ConfigError: an unreadable file, invalid TOML, or a bad table (see :meth:`from_mappings`).
        """
        p = Path(path)
        try:
            raw = tomllib.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"scene file {p} not found") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ConfigError(f"cannot read scene file {p}: {exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{p}: invalid TOML: {exc}") from None
        except (ValueError, RecursionError) as exc:  # an integer of > 4300 digits, arrays nested deep
            raise ConfigError(f"{p}: not a usable TOML file: {toml_problem(exc)}") from None
        tables = raw.get("obstacle", [])
        if isinstance(tables, Mapping):
            raise ConfigError(
                f"{p}: obstacles are [[obstacle]] tables (an array of tables), not one [obstacle]"
            )
        return cls.from_mappings(tables, str(p))

    def __repr__(self) -> str:
        return f"Scene({list(self.names)})"


def scene_keys_markdown() -> str:
    """The README's table of the ``[[obstacle]]`` keys, generated from :class:`ObstacleTable`."""
    lines = ["| key | default | unit | rule | meaning |", "| --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(row) + " |" for row in fields_table(ObstacleTable, "[[obstacle]].")]
    return "\n".join(lines)
