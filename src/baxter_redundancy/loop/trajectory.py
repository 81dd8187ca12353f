"""Desired tool trajectories in the arm base frame {0}.

A trajectory is a function of time sampled in one vectorised call into a
:class:`Reference` (p*, R*, v*, omega*); after its duration it holds its final pose.
Lines along an axis of the base or body frame are the thesis experiments; point to
point (quintic timing), circles and waypoints cover the rest. Orientation is held,
or slerped (geodesic on SO(3)) where a goal orientation is given.

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.loop import Line
    >>> arm = br.baxter.left_arm()
    >>> line = Line.along(arm, arm.pose("thesis_start"), axis="y", frame="base", speed=0.05, duration=2.0)
    >>> ref = line.sample(np.array([0.0, 1.0]))
    >>> bool(np.allclose(ref.p[1] - ref.p[0], [0, 0.05, 0]))
    True
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.kinematics.so3 import so3_exp, so3_log
from baxter_redundancy.kinematics.transforms import to_base
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import positive_real

Orientation = Literal["hold", "slerp"]
Timing = Literal["quintic", "cubic", "linear"]
AXES = {"x": 0, "y": 1, "z": 2}


class Reference(NamedTuple):
    """Desired tool state at N times, in {0}.

    Attributes:
        p: positions (N, 3) (m). R: orientations (N, 3, 3).
        v: linear velocities (N, 3) (m/s). omega: angular velocities (N, 3) (rad/s).
    """

    p: NDArray[np.float64]
    R: NDArray[np.float64]
    v: NDArray[np.float64]
    omega: NDArray[np.float64]

    def packed(self) -> NDArray[np.float64]:
        """(N, 18) rows ``p, R (row-major), v, omega``: the controller's reference layout."""
        N = self.p.shape[0]
        return np.ascontiguousarray(
            np.concatenate([self.p, self.R.reshape(N, 9), self.v, self.omega], axis=1)
        )

    def poses(self) -> NDArray[np.float64]:
        """Desired poses (N, 4, 4)."""
        N = self.p.shape[0]
        T = np.zeros((N, 4, 4))
        T[:, :3, :3] = self.R
        T[:, :3, 3] = self.p
        T[:, 3, 3] = 1.0
        return T


def _real(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a float array; ConfigError (naming ``name``) for str, bool, complex, ragged."""
    try:
        return as_real(value, name)
    except InputError as exc:
        raise ConfigError(str(exc)) from None


def _listed(a: NDArray[np.float64]) -> object:
    """An array as a plain list for messages (no numpy repr)."""
    return a.tolist()


def _pose(T: ArrayLike, name: str) -> NDArray[np.float64]:
    A = _real(T, name)
    if A.shape != (4, 4) or not np.isfinite(A).all():
        raise ConfigError(f"{name} must be a finite 4x4 pose, got shape {A.shape}")
    return A


def _vector3(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """A finite non-zero 3-vector (a direction)."""
    d = _real(value, name)
    if d.shape != (3,) or not np.isfinite(d).all() or not np.linalg.norm(d) > 0:
        shown = _listed(d) if d.ndim else d.item()
        raise ConfigError(f"{name} must be a finite non-zero 3-vector, got {shown}")
    return d


_UNITS = {"speed": "m/s", "radius": "m"}


def _positive(name: str, x: float) -> float:
    """One finite real number > 0 (str, bool, complex refused), else ConfigError naming ``name``."""
    return positive_real(x, name, _UNITS.get(name, "s"), error=ConfigError)


def timing_law(tau: NDArray[np.float64], timing: Timing) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """s(tau) and ds/dtau on tau in [0, 1]; quintic and cubic start and stop at rest."""
    t = np.clip(tau, 0.0, 1.0)
    if timing == "quintic":
        return t**3 * (10 - 15 * t + 6 * t * t), 30 * t * t * (1 - t) ** 2
    if timing == "cubic":
        return t * t * (3 - 2 * t), 6 * t * (1 - t)
    if timing == "linear":
        return t, np.where((tau >= 0) & (tau <= 1), 1.0, 0.0)
    raise ConfigError(f"timing = {timing!r}; expected 'quintic', 'cubic' or 'linear'")


class Trajectory(ABC):
    """A desired tool trajectory in {0}; ``duration`` in s."""

    duration: float

    @abstractmethod
    def sample(self, t: ArrayLike) -> Reference:
        """The desired state at times t (N,) (s); times past the duration hold the end."""

    def describe(self) -> dict:
        """A JSON-able description (for run metadata)."""
        return {"kind": type(self).__name__, "duration": self.duration}


class Line(Trajectory):
    """Straight line at constant speed, orientation held (the thesis experiments).

    Args:
        start: the start pose T_base_tool (4, 4).
        direction: the direction in {0} (3,), normalised here.
        speed: m/s. duration: s.
    """

    def __init__(self, start: ArrayLike, direction: ArrayLike, speed: float, duration: float) -> None:
        self.start = _pose(start, "start")
        d = _vector3(direction, "direction")
        self.direction = d / np.linalg.norm(d)
        self.speed = _positive("speed", speed)
        self.duration = _positive("duration", duration)

    @classmethod
    def along(
        cls,
        arm: Arm,
        q0: ArrayLike,
        axis: str = "y",
        frame: Literal["base", "body"] = "base",
        speed: float = 0.05,
        duration: float = 5.0,
    ) -> Line:
        """A line from the tool pose at q0 along ``axis`` (``"x"``, ``"-y"``, ...) of the
        base frame {0} or the body frame {B}."""
        if not isinstance(axis, str):
            raise ConfigError(f"axis must be a string x, y or z, optionally signed, got {axis!r}")
        ax = axis.strip().lower()
        sign = -1.0 if ax.startswith("-") else 1.0
        key = ax.lstrip("+-")
        if key not in AXES:
            raise ConfigError(f"axis = {axis!r}; expected x, y or z, optionally signed")
        if frame not in ("base", "body"):
            raise ConfigError(f"frame = {frame!r}; expected 'base' or 'body'")
        e = np.zeros(3)
        e[AXES[key]] = sign
        d = e if frame == "base" else to_base(arm.T_body_base, e, point=False)  # {B} axis expressed in {0}
        return cls(arm.fk(q0), d, speed, duration)

    def sample(self, t: ArrayLike) -> Reference:
        tt = np.asarray(t, dtype=np.float64)
        s = np.clip(tt, 0.0, self.duration)
        moving = ((tt >= 0) & (tt < self.duration))[:, None]
        N = tt.shape[0]
        p = self.start[:3, 3] + s[:, None] * (self.speed * self.direction)
        v = np.where(moving, self.speed * self.direction, 0.0)
        return Reference(p, np.broadcast_to(self.start[:3, :3], (N, 3, 3)).copy(), v, np.zeros((N, 3)))

    def describe(self) -> dict:
        return {
            "kind": "line",
            "direction": self.direction.tolist(),
            "speed": self.speed,
            "duration": self.duration,
            "start": self.start.tolist(),
        }


class PointToPoint(Trajectory):
    """From a start pose to a goal pose with smooth timing (rest to rest).

    Position moves on the straight segment; orientation is held or slerped:
    ``R(s) = R0 exp(s log(R0^T R1))``.
    """

    def __init__(
        self,
        start: ArrayLike,
        goal: ArrayLike,
        duration: float,
        orientation: Orientation = "slerp",
        timing: Timing = "quintic",
    ) -> None:
        self.start = _pose(start, "start")
        self.goal = _pose(goal, "goal")
        self.duration = _positive("duration", duration)
        if orientation not in ("hold", "slerp"):
            raise ConfigError(f"orientation = {orientation!r}; expected 'hold' or 'slerp'")
        timing_law(np.zeros(1), timing)  # validates
        self.orientation, self.timing = orientation, timing
        self._phi = (
            so3_log(self.start[:3, :3].T @ self.goal[:3, :3]) if orientation == "slerp" else np.zeros(3)
        )

    def sample(self, t: ArrayLike) -> Reference:
        tt = np.asarray(t, dtype=np.float64)
        s, ds = timing_law(tt / self.duration, self.timing)
        sdot = ds / self.duration
        dp = self.goal[:3, 3] - self.start[:3, 3]
        p = self.start[:3, 3] + s[:, None] * dp
        v = sdot[:, None] * dp
        R0 = self.start[:3, :3]
        R = R0 @ so3_exp(s[:, None] * self._phi)
        omega = sdot[:, None] * (R0 @ self._phi)
        return Reference(p, R, v, omega)

    def describe(self) -> dict:
        return {
            "kind": "point_to_point",
            "duration": self.duration,
            "orientation": self.orientation,
            "timing": self.timing,
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
        }


class Circle(Trajectory):
    """A circle through the start position at constant speed, orientation held.

    Args:
        start: start pose (4, 4). radius: m. normal: the circle's axis in {0} (3,).
        speed: tangential speed (m/s). duration: s.
        toward: direction (3,) from the start to the centre (projected onto the plane;
            default: any direction perpendicular to ``normal``).
    """

    def __init__(
        self,
        start: ArrayLike,
        radius: float,
        normal: ArrayLike = (0.0, 0.0, 1.0),
        speed: float = 0.05,
        duration: float = 5.0,
        toward: ArrayLike | None = None,
    ) -> None:
        self.start = _pose(start, "start")
        self.radius = _positive("radius", radius)
        self.speed = _positive("speed", speed)
        self.duration = _positive("duration", duration)
        nvec = _vector3(normal, "normal")
        nvec = nvec / np.linalg.norm(nvec)
        if toward is None:
            a = np.eye(3)[int(np.argmin(np.abs(nvec)))]
            toward = np.cross(nvec, a)
        u = _vector3(toward, "toward")
        u = u - (u @ nvec) * nvec
        if not np.linalg.norm(u) > 1e-9:
            raise ConfigError(f"toward must not be parallel to normal = {_listed(nvec)}")
        u = -u / np.linalg.norm(u)  # from the centre to the start
        self.normal, self._u, self._v = nvec, u, np.cross(nvec, u)
        self.center = self.start[:3, 3] - self.radius * u

    def sample(self, t: ArrayLike) -> Reference:
        tt = np.asarray(t, dtype=np.float64)
        N = tt.shape[0]
        om = self.speed / self.radius
        th = om * np.clip(tt, 0.0, self.duration)
        moving = ((tt >= 0) & (tt < self.duration))[:, None]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        p = self.center + self.radius * (c * self._u + s * self._v)
        v = np.where(moving, self.speed * (-s * self._u + c * self._v), 0.0)
        return Reference(p, np.broadcast_to(self.start[:3, :3], (N, 3, 3)).copy(), v, np.zeros((N, 3)))

    def describe(self) -> dict:
        return {
            "kind": "circle",
            "radius": self.radius,
            "normal": self.normal.tolist(),
            "center": self.center.tolist(),
            "speed": self.speed,
            "duration": self.duration,
        }


class Waypoints(Trajectory):
    """Rest-to-rest point-to-point segments through waypoints.

    Args:
        start: start pose (4, 4).
        waypoints: positions (3,) (orientation held) or poses (4, 4) (slerped), in {0}.
        durations: one duration per segment (s), or one number for all.
    """

    def __init__(
        self,
        start: ArrayLike,
        waypoints: Sequence[ArrayLike],
        durations: float | Sequence[float],
        timing: Timing = "quintic",
    ) -> None:
        T0 = _pose(start, "start")
        if len(waypoints) == 0:
            raise ConfigError("waypoints must not be empty")
        dur = _real(durations, "durations")
        if dur.ndim > 1:
            raise ConfigError(f"durations must be a number or one number per waypoint, got shape {dur.shape}")
        ds = [float(dur)] * len(waypoints) if dur.ndim == 0 else dur.tolist()
        if len(ds) != len(waypoints):
            raise ConfigError(f"durations has {len(ds)} entries for {len(waypoints)} waypoints")
        ds = [_positive(f"durations[{k}]", d) for k, d in enumerate(ds)]
        self.segments: list[PointToPoint] = []
        prev = T0
        for k, (wp, d) in enumerate(zip(waypoints, ds, strict=True)):
            a = _real(wp, f"waypoints[{k}]")
            if not np.isfinite(a).all():
                raise ConfigError(f"waypoints[{k}] must be finite, got {_listed(a)}")
            if a.shape == (3,):
                goal = prev.copy()
                goal[:3, 3] = a
                orient: Orientation = "hold"
            elif a.shape == (4, 4):
                goal, orient = a, "slerp"
            else:
                raise ConfigError(
                    f"waypoints[{k}] must be a position (3,) or a pose (4, 4), got shape {a.shape}"
                )
            self.segments.append(PointToPoint(prev, goal, d, orient, timing))
            prev = goal
        self.start = T0
        self._t0 = np.concatenate([[0.0], np.cumsum(ds)])
        self.duration = float(self._t0[-1])

    def sample(self, t: ArrayLike) -> Reference:
        tt = np.asarray(t, dtype=np.float64)
        k = np.clip(np.searchsorted(self._t0, tt, side="right") - 1, 0, len(self.segments) - 1)
        N = tt.shape[0]
        p, R, v, om = np.empty((N, 3)), np.empty((N, 3, 3)), np.empty((N, 3)), np.empty((N, 3))
        for i, seg in enumerate(self.segments):
            sel = k == i
            if sel.any():
                r = seg.sample(tt[sel] - self._t0[i])
                p[sel], R[sel], v[sel], om[sel] = r
        return Reference(p, R, v, om)

    def describe(self) -> dict:
        return {
            "kind": "waypoints",
            "duration": self.duration,
            "segments": [s.describe() for s in self.segments],
        }
