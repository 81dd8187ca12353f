"""MuJoCo models built in code (``mujoco.MjSpec``): Baxter's from the package's own data, any other
arm from its description (chain, URDF inertials and damping, capsule model: see :func:`build_model`).
What follows is Baxter's model; another arm's is built the same way from its own data.

The world frame is the body frame {B} (the URDF's ``base``/``torso``). Each arm is a chain of
bodies, one per modified-DH frame {1}..{7}: body i sits at ``RotX(alpha) TransX(a) RotZ(offset)
TransZ(d)`` in body i-1, its hinge turns about its own z axis through its origin, so MuJoCo's
pose of body i is exactly our frame {i} (thesis (1.17)-(1.19)); body ``<side>_base`` is the
fixed frame {0} at ``T_body_base``. The tool frame is the site ``<side>_tool``.

* Joint limits and speeds: :mod:`baxter_redundancy.robots` (thesis Tables 1.3, 1.4); the limits
  are hard stops (``limited``), stiffer than a contact and acting :data:`LIMIT_MARGIN` inside the
  limit (room for their softness: an arm driven onto a stop stays within the limit), the peak
  torques (Table 1.7) bound the sum of the joint's actuator forces (``actuatorfrcrange``).
* Inertials: the URDF's link inertials and joint damping
  (Baxter's description :data:`~baxter_redundancy.robots.baxter.ROBOT`: ``link_inertials``,
  ``joint_damping``; the numbers in :mod:`baxter_redundancy.robots.baxter.data`), moved into
  the DH frames by ``link_in_dh``; the hand's inertial is merged into body 7.
* Gravity compensation: every arm body has ``gravcomp = 1`` (Baxter's controller compensates
  gravity from its own model; MuJoCo's body gravcomp applies the same model's weight back).
* Collision geometry: the link capsules of :mod:`baxter_redundancy.geometry.capsules`
  (URDF radii, segments between the DH frame origins). The wrist capsule o5 -> w2 spans joint w1,
  so it is two capsules here, o5 -> o6 in body 5 and o6 -> w2 in body 6 (|o5 o6| = L5 = 1 cm: the
  union differs from the one capsule by less than 1 cm at the w1 end).
* Contacts: every pair of geoms of different bodies collides (MuJoCo's parent filter is off),
  except the adjacent links that overlap (:func:`excluded_pairs`).
* Baxter's body (torso, upper torso, head, pedestal; another robot's: see :func:`build_model`): the shapes of
  :func:`baxter_redundancy.geometry.body_obstacles` (URDF head spheres, inertia-equivalent boxes),
  fixed geoms; the shoulder link, mounted on the torso, does not collide with the body shapes it
  overlaps (found by MuJoCo's own collision test over the s0 range).
* Obstacles: the spheres, capsules and boxes of a :class:`~baxter_redundancy.geometry.Scene` (and
  plain spheres) in {B}; a moving one (velocity or waypoints) is a mocap body placed at every
  physics step.
* Actuators (see :class:`Servo`): per joint an integrated-velocity position servo
  (``intvelocity``: the activation integrates the commanded velocity, the force is
  ``kp (act - q)``) plus a velocity servo ``kv (v_ff - qdot)`` with the commanded velocity as
  feed-forward (the joint damping added to it). The gains give every joint the same natural
  frequency from its own inertia (see the README, "MuJoCo backend", for the measured step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry.capsules import CAPSULE_NAMES, link_capsules
from baxter_redundancy.kinematics.chain import SerialChain
from baxter_redundancy.kinematics.transforms import rot_x, rot_z, translation
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.description import robot as _description

__all__ = [
    "DEFAULT_LINK_MASS",
    "DEFAULT_LINK_RADIUS",
    "LIMIT_MARGIN",
    "TIMESTEP",
    "BaxterModel",
    "MujocoModel",
    "Servo",
    "Sphere",
    "arm_dynamics",
    "build_model",
    "excluded_pairs",
]

TIMESTEP = 0.001  # s: the physics step (1 kHz, Baxter's joint-controller rate in velocity mode)

# Which capsule of geometry.capsules goes into which DH body (see the module docstring).
# name -> (body index, capsule index into CAPSULE_NAMES, start, end), start/end ``None`` = the
# capsule's own end point, else the frame origin index that replaces it.
_GEOMS: tuple[tuple[str, int, int, int | None, int | None], ...] = (
    ("shoulder", 1, 0, None, None),
    ("shoulder_offset", 1, 1, None, None),
    ("upper_arm", 2, 2, None, None),
    ("elbow", 3, 3, None, None),
    ("forearm", 4, 4, None, None),
    ("wrist_a", 5, 5, None, 6),  # o5 -> o6
    ("wrist_b", 6, 5, 6, None),  # o6 -> w2
    ("hand", 7, 6, None, None),
)
_RADIUS = np.array([_baxter.ROBOT.capsule_radius[name] for name in CAPSULE_NAMES])  # geometry.capsules' radii
# The joint limits' constraint: stiffer than a contact (MuJoCo's default solref (0.02, 1), solimp
# (0.9, 0.95, ...)), so that an obstacle pushing the arm against a limit penetrates the arm rather
# than carrying the joint through its stop.
_LIMIT_SOLREF = (0.002, 1.0)  # s, damping ratio: the time constant at 2 physics steps
_LIMIT_SOLIMP = (0.99, 0.9999, 0.001, 0.5, 2.0)
LIMIT_MARGIN = 0.001  # rad: the stops act this far inside each limit, room for their softness
_GROUP_ARM, _GROUP_OBSTACLE, _GROUP_BODY = 1, 2, 3  # geom groups (for the viewer's toggles)
_RESERVED = ("body", "obstacle", "world", "floor")  # MuJoCo name prefixes an arm name must not take


class Sphere(NamedTuple):
    """A sphere obstacle in the body frame {B}.

    Attributes:
        center: centre (m), (3,). radius: radius (m), > 0.
        velocity: (m/s), (3,): a non-zero velocity makes it a moving (mocap) obstacle.
    """

    center: tuple[float, float, float]
    radius: float
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Servo:
    """The velocity-mode actuators of every joint.

    Attributes:
        omega: natural frequency (rad/s) of each joint's position servo about the integrated
            command: ``kp = I omega^2`` with I the joint's inertia (M_jj at the neutral pose).
        zeta: damping ratio: ``kv = 2 zeta I omega``.
        feedforward: add the commanded velocity (plus the joint damping) as a velocity
            feed-forward; False gives MuJoCo's plain ``intvelocity`` (kp, kv on qdot).
    """

    omega: float = 60.0
    zeta: float = 1.0
    feedforward: bool = True

    def __post_init__(self) -> None:
        for key in ("omega", "zeta"):
            v = getattr(self, key)
            ok = not isinstance(v, bool) and isinstance(v, int | float)
            if not ok or not 0 < v < 1e300:  # (nan fails both; an integer of 400 digits is no float)
                raise InputError(f"Servo.{key} must be a finite number > 0, got {v!r}")


class MujocoModel(NamedTuple):
    """The compiled model and the indices a backend needs (``BaxterModel`` is its old name).

    Attributes:
        model: the ``mujoco.MjModel``.
        arms: the Arm models by name.
        qpos: per arm, the qpos addresses of its 7 joints, (7,) int.
        dof: per arm, the dof addresses, (7,) int.
        servo: per arm, the ids of the 7 position-servo actuators (their activation is the
            integrated command).
        feed: per arm, the ids of the 7 velocity actuators (or empty without feed-forward).
        site: per arm, the id of the tool site.
        bodies: per arm, the ids of the bodies {1}..{7}.
        geom_owner: geom id -> ``(owner, part)``: (``"left"``, ``"forearm"``), (``"obstacle"``,
            ``"sphere 0"``), (``"body"``, ``"torso"``).
        mocap: per moving obstacle index (into ``obstacles``), its mocap id.
        spheres: the plain sphere obstacles given.
        obstacles: every obstacle in the model (the spheres first, then the scene's), as
            :class:`~baxter_redundancy.geometry.Obstacle`.
        damping: the first arm's joint damping (N m s/rad), (n,) (Baxter's, for both arms).
        excluded: the excluded body-name pairs.
        damping_of: per arm, its joint damping (N m s/rad), (n,).
        part_joint: ``(arm, part)`` -> the joint whose motion carries that part (its body's hinge,
            0-based; -1 for a part on the fixed base).
        defaulted: per arm, the bodies (1..n) given the default inertial (no URDF inertial).
    """

    model: mujoco.MjModel
    arms: dict[str, Arm]
    qpos: dict[str, NDArray[np.intp]]
    dof: dict[str, NDArray[np.intp]]
    servo: dict[str, NDArray[np.intp]]
    feed: dict[str, NDArray[np.intp]]
    site: dict[str, int]
    bodies: dict[str, NDArray[np.intp]]
    geom_owner: dict[int, tuple[str, str]]
    mocap: dict[int, int]
    spheres: tuple[Sphere, ...]
    obstacles: tuple[Any, ...]
    damping: NDArray[np.float64]
    excluded: tuple[tuple[str, str], ...]
    damping_of: dict[str, NDArray[np.float64]] = {}  # noqa: RUF012 (a NamedTuple default, never mutated)
    part_joint: dict[tuple[str, str], int] = {}  # noqa: RUF012
    defaulted: dict[str, tuple[int, ...]] = {}  # noqa: RUF012


BaxterModel = MujocoModel


def _quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return q


def _dh_local(chain: object, i: int) -> NDArray[np.float64]:
    """T_{i-1,i} at theta_i = 0 (4, 4), the pose of body i in body i-1 (i = 1..7)."""
    k = i - 1
    return (
        rot_x(chain.alpha[k])  # type: ignore[attr-defined]
        @ translation((chain.a[k], 0.0, 0.0))  # type: ignore[attr-defined]
        @ rot_z(chain.offset[k])  # type: ignore[attr-defined]
        @ translation((0.0, 0.0, chain.d[k]))  # type: ignore[attr-defined]
    )


def link_inertials() -> dict[int, tuple[float, NDArray[np.float64], NDArray[np.float64]]]:
    """The inertial of each DH body {1}..{7}: ``{i: (mass (kg), com (3,) (m), inertia (3, 3) (kg m^2))}``.

    From Baxter's description (:data:`~baxter_redundancy.robots.baxter.ROBOT` ``.link_inertials``, the
    URDF), each moved into its DH frame by ``.link_in_dh``; links sharing a frame are merged (parallel axes).
    """
    parts: dict[int, list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]] = {}
    for name, (m, com, I6) in _baxter.ROBOT.link_inertials.items():
        i, gamma, z = _baxter.ROBOT.link_in_dh[name]
        R = rot_z(gamma)[:3, :3]
        ixx, ixy, ixz, iyy, iyz, izz = I6
        I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        parts.setdefault(i, []).append((m, R @ np.asarray(com) + [0.0, 0.0, z], R @ I @ R.T))
    out = {}
    for i, ps in parts.items():
        M = sum(p[0] for p in ps)
        c = sum(p[0] * p[1] for p in ps) / M
        I = np.zeros((3, 3))
        for m, ci, Ii in ps:
            r = ci - c
            I += Ii + m * (r @ r * np.eye(3) - np.outer(r, r))
        out[i] = (float(M), c, I)
    return out


def _capsule_points(arm: Arm) -> dict[str, tuple[int, NDArray[np.float64], NDArray[np.float64]]]:
    """Capsule end points in their own body's frame: ``{name: (body, a (3,), b (3,))}``."""
    q = np.clip(np.zeros(arm.n), arm.lower, arm.upper)
    F = arm.frames(q)  # (8, 4, 4) in {0}
    caps = link_capsules(arm, q)
    out = {}
    for name, body, k, start, end in _GEOMS:
        a = F[start, :3, 3] if start is not None else caps.a[k]
        b = F[end, :3, 3] if end is not None else caps.b[k]
        Rt, t = F[body, :3, :3].T, F[body, :3, 3]
        out[name] = (body, Rt @ (a - t), Rt @ (b - t))
    return out


def excluded_pairs(arm: Arm, samples: int = 2000, seed: int = 0) -> tuple[tuple[int, int], ...]:
    """The pairs of DH bodies (i < j, 1..7) of one arm excluded from contact: adjacent links that overlap.

    Two links are adjacent when their capsules of :mod:`baxter_redundancy.geometry.capsules` are
    at most two apart along the chain (they meet at a joint, or across one short link such as the
    69 mm offsets L1 and L3 that are shorter than two radii); such a pair is excluded when its
    capsules overlap in any posture (``samples`` uniform random configurations within the limits,
    seeded, plus the named poses): the overlap is at the joint they share, not a collision. The
    forearm and the hand are such a pair: their 6 cm capsules overlap by up to 14 mm when w1 bends
    (in 59 % of postures, Baxter's neutral pose included). Pairs three or more capsules apart are
    never excluded.
    """
    pts = _capsule_points(arm)
    rng = np.random.default_rng(seed)
    Q = np.vstack([rng.uniform(arm.lower, arm.upper, (samples, arm.n)), *[arm.pose(p) for p in arm.poses]])
    Q = np.clip(Q, arm.lower, arm.upper)
    F = arm.frames(Q)  # (N, 8, 4, 4)
    radius = {name: float(_RADIUS[k]) for name, _, k, _, _ in _GEOMS}
    index = {name: k for name, _, k, _, _ in _GEOMS}
    world: dict[str, tuple[int, NDArray[np.float64], NDArray[np.float64]]] = {}
    for name, (body, a, b) in pts.items():
        R, t = F[:, body, :3, :3], F[:, body, :3, 3]
        world[name] = (body, np.einsum("nij,j->ni", R, a) + t, np.einsum("nij,j->ni", R, b) + t)
    out: set[tuple[int, int]] = set()
    names = list(world)
    for x in range(len(names)):
        for y in range(x + 1, len(names)):
            bi, a1, b1 = world[names[x]]
            bj, a2, b2 = world[names[y]]
            if bi == bj or abs(index[names[x]] - index[names[y]]) > 2:
                continue
            d = _segment_distance(a1, b1, a2, b2)
            if np.any(d < radius[names[x]] + radius[names[y]]):
                out.add((min(bi, bj), max(bi, bj)))
    return tuple(sorted(out))


def _segment_distance(
    p1: NDArray[np.float64], q1: NDArray[np.float64], p2: NDArray[np.float64], q2: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance between segments p1 q1 and p2 q2, batched over the leading axis (N,)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("ni,ni->n", d1, d1)
    e = np.einsum("ni,ni->n", d2, d2)
    f = np.einsum("ni,ni->n", d2, r)
    c = np.einsum("ni,ni->n", d1, r)
    b = np.einsum("ni,ni->n", d1, d2)
    den = a * e - b * b
    s = np.where(den > 1e-12, np.clip((b * f - c * e) / np.where(den > 1e-12, den, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / np.where(e > 0, e, 1.0)
    t_c = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_c, np.clip((b * t_c - c) / np.where(a > 0, a, 1.0), 0.0, 1.0), s)
    diff = (p1 + s[:, None] * d1) - (p2 + t_c[:, None] * d2)
    return np.linalg.norm(diff, axis=1)


# ---- any arm -----------------------------------------------------------------------------------
DEFAULT_LINK_MASS = 1.0  # kg: a moving body whose URDF links carry no <inertial> (iiwa14's URDF has none)
DEFAULT_LINK_RADIUS = 0.05  # m: ... as a solid ball of this radius
_ON_AXIS = 1e-9  # m: a capsule end this close to a joint axis does not move with that joint
_ARM_RGBA = (0.85, 0.5, 0.12, 1.0)


class _ArmParts(NamedTuple):
    """What the model of one arm is made of, per body 1..n (index 0: body 1)."""

    local: list[NDArray[np.float64]]  # the pose of body i in body i-1 (4, 4)
    inertials: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]  # mass, com, inertia
    damping: NDArray[np.float64]  # (n,)
    geoms: list[tuple[str, int, NDArray[np.float64], NDArray[np.float64], float]]  # name, body, a, b, r
    excluded: list[tuple[int, int]]  # body index pairs (0..n)
    defaulted: tuple[int, ...]  # bodies given the default inertial


def _baxter_parts(arm: Arm, inertials: dict[int, Any]) -> _ArmParts:
    pts = _capsule_points(arm)
    geoms = [
        (name, body, a, b, float(_RADIUS[next(g[2] for g in _GEOMS if g[0] == name)]))
        for name, (body, a, b) in pts.items()
    ]
    return _ArmParts(
        [_dh_local(arm.chain, i) for i in range(1, 8)],
        [inertials[i] for i in range(1, 8)],
        np.asarray(_baxter.ROBOT.joint_damping, dtype=np.float64),
        geoms,
        list(excluded_pairs(arm)),
        (),
    )


def _placements(arm: Arm) -> list[NDArray[np.float64]]:
    """The pose of frame {i} in frame {i-1} at theta_i = 0, i = 1..n (4, 4) each."""
    ch = arm.chain
    if isinstance(ch, SerialChain):
        return [np.asarray(P, dtype=np.float64) for P in ch.placements]
    return [_dh_local(ch, i) for i in range(1, arm.n + 1)]


def arm_dynamics(arm: Arm) -> Any:
    """The :class:`~baxter_redundancy.robots.urdf.ChainDynamics` of a URDF arm (built in or from a file).

    Read again from the arm's description (``arm.source``): a built-in arm's URDF text in the
    package, a URDF arm's file (its ``path``, ``base_link``, ``tip_link``).

    Raises:
        InputError: the arm names no URDF to read (give ``dynamics=`` to :func:`build_model`), the
            file is gone, or its chain is not the arm's (other joints).
    """
    from baxter_redundancy.robots import builtin as _builtin
    from baxter_redundancy.robots import urdf as _urdf

    src = arm.source
    if arm.robot in _builtin.ROBOTS and _builtin.ROBOTS[arm.robot] is not None:
        d = _builtin.ROBOTS[arm.robot]
        assert d is not None
        model = _urdf.parse(_builtin.urdf_text(arm.robot), f"URDF {d.file}")
        base, tip = d.base_link, str(src.get("tip_link", ""))
    elif "path" in src and "base_link" in src and "tip_link" in src:
        p = Path(src["path"])
        model = (
            _urdf.parse(_urdf.expand_xacro(p), f"URDF {p.name}") if p.suffix == ".xacro" else _urdf.read(p)
        )
        base, tip = src["base_link"], src["tip_link"]
    else:
        raise InputError(
            f"arm {arm.name!r} ({arm.robot}) names no URDF to read its inertials from: "
            "give build_model(dynamics={name: urdf.chain_dynamics(...)})"
        )
    if not tip:
        raise InputError(f"arm {arm.name!r} ({arm.robot}): its description names no tip link")
    spec = _urdf.chain_spec(model, base, tip)
    if spec.joint_names != arm.joint_names:
        raise InputError(
            f"arm {arm.name!r}: the URDF chain {base} -> {tip} has joints {list(spec.joint_names)}, "
            f"not the arm's {list(arm.joint_names)}"
        )
    return _urdf.chain_dynamics(model, base, tip)


def _segment_points(arm: Arm) -> list[NDArray[np.float64]]:
    """The frames {0}..{n} at the reference posture (zeros within the limits) in {0}, (4, 4) each."""
    q = np.clip(np.zeros(arm.n), arm.lower, arm.upper)
    return list(arm.frames(q))


def _settle(
    fa: int, a: NDArray[np.float64], fb: int, b: NDArray[np.float64], P: list[NDArray[np.float64]]
) -> tuple[int, NDArray[np.float64], int, NDArray[np.float64]]:
    """Bring two capsule ends (frame, point; fa <= fb) to the closest frames they are fixed in.

    A point on the axis of joint fa + 1 does not move with it, so it is fixed in frame fa + 1 too
    (the earlier end climbs); a point on the z axis of its own frame fb is fixed in frame fb - 1
    (the later end descends). Both are exact rigid re-expressions, not approximations.
    """
    while fa < fb:
        Pn = P[fa]  # frame fa + 1 in frame fa
        p = Pn[:3, :3].T @ (a - Pn[:3, 3])  # a in frame fa + 1
        if abs(p[0]) > _ON_AXIS or abs(p[1]) > _ON_AXIS:
            break
        a, fa = p, fa + 1
    while fb > fa and abs(b[0]) <= _ON_AXIS and abs(b[1]) <= _ON_AXIS:
        Pn = P[fb - 1]
        b, fb = Pn[:3, :3] @ b + Pn[:3, 3], fb - 1
    return fa, a, fb, b


def _axis_point(
    o: NDArray[np.float64], u: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
):
    """The point of the line ``o + t u`` (u unit) closest to the segment a -> b (3,)."""
    d = b - a
    dd = float(d @ d)
    ud = float(u @ d)
    den = dd - ud * ud  # |d|^2 |u|^2 - (u . d)^2, |u| = 1
    if den <= 1e-12 * max(dd, 1e-12):  # parallel (or a point): the segment's middle
        s = 0.5
    else:
        r = a - o
        s = float(np.clip((ud * (u @ r) - d @ r) / den, 0.0, 1.0))
    c = a + s * d
    return o + float((c - o) @ u) * u


def _check_inertia(arm: Arm, links: tuple[str, ...], I: NDArray[np.float64]) -> None:
    """Refuse, naming the URDF links, an inertia tensor (3, 3) (kg m^2) MuJoCo cannot compile.

    MuJoCo needs positive principal moments that satisfy the triangle inequality (A + B >= C); a
    URDF link with a mass but a zero or non-physical ``<inertia>`` otherwise ends in MuJoCo's
    multi-line compiler error naming its own body (``arm_1``), not the link.
    """
    ev = np.linalg.eigvalsh(0.5 * (I + I.T))
    scale = max(float(np.abs(ev).max()), 1e-300)
    ok = bool(np.isfinite(ev).all()) and ev[0] > 1e-12 * scale and ev[0] + ev[1] >= ev[2] * (1.0 - 1e-9)
    if not ok:
        raise InputError(
            f"arm {arm.name!r}: the URDF inertia of link(s) {', '.join(links)} has principal moments "
            f"{', '.join(f'{v:.4g}' for v in ev)} kg m^2; MuJoCo needs them positive with A + B >= C "
            "(fix the <inertia> or remove the <inertial> to get the default)"
        )


def _generic_parts(arm: Arm, dyn: Any, caps: Any) -> _ArmParts:
    """The parts of any arm: chain placements, URDF inertials, the capsule model's geoms."""
    n = arm.n
    P = _placements(arm)
    inertials: list[tuple[float, NDArray[np.float64], NDArray[np.float64]]] = []
    defaulted: list[int] = []
    F = _segment_points(arm)  # (n + 1) frames at the reference posture
    for i in range(1, n + 1):
        ine = dyn.inertials[i]
        if ine.mass > 0.0:
            _check_inertia(arm, dyn.links[i], np.asarray(ine.inertia, dtype=np.float64))
            inertials.append(
                (float(ine.mass), np.asarray(ine.com, dtype=np.float64), np.asarray(ine.inertia))
            )
            continue
        # the default: a solid ball midway between this joint's origin and the next's (or the tool point)
        nxt = P[i][:3, 3] if i < n else arm.T_flange_tool[:3, 3]
        I = 0.4 * DEFAULT_LINK_MASS * DEFAULT_LINK_RADIUS**2 * np.eye(3)
        inertials.append((DEFAULT_LINK_MASS, 0.5 * np.asarray(nxt, dtype=np.float64), I))
        defaulted.append(i)
    geoms: list[tuple[str, int, NDArray[np.float64], NDArray[np.float64], float]] = []
    bodies_of: list[list[int]] = []
    if caps is not None:
        if caps.n != n:
            raise InputError(f"arm {arm.name!r}: its capsule model is for {caps.n} joints, not {n}")
        T_tool = arm.T_flange_tool
        for k, name in enumerate(caps.names):
            ends = []
            for f, p in ((int(caps.a_frame[k]), caps.a[k]), (int(caps.b_frame[k]), caps.b[k])):
                p = np.asarray(p, dtype=np.float64)
                if f == n + 1:  # the tool frame is rigid in frame {n}
                    p, f = T_tool[:3, :3] @ p + T_tool[:3, 3], n
                ends.append((f, p))
            (fa, a), (fb, b) = sorted(ends, key=lambda e: e[0])
            fa, a, fb, b = _settle(fa, a, fb, b, P)
            r = float(caps.radius[k])
            if fa == fb:
                geoms.append((name, fa, a, b, r))
                bodies_of.append([fa])
                continue
            # ends in different frames: a polyline through the axes of the joints between, each
            # vertex the point of that axis closest to the segment at the reference posture (on the
            # axis: fixed in both bodies it joins), one capsule per body
            A = F[fa][:3, :3] @ a + F[fa][:3, 3]
            B = F[fb][:3, :3] @ b + F[fb][:3, 3]
            verts = [(fa, A)]
            for j in range(fa + 1, fb + 1):
                verts.append((j, _axis_point(F[j][:3, 3], F[j][:3, 2], A, B)))
            verts.append((fb, B))
            held = []
            for m in range(len(verts) - 1):
                body = verts[m][0]
                if np.linalg.norm(verts[m + 1][1] - verts[m][1]) < 1e-9:  # two axes meet there: no piece
                    continue
                Rt, t = F[body][:3, :3].T, F[body][:3, 3]
                geoms.append((f"{name}/{m}", body, Rt @ (verts[m][1] - t), Rt @ (verts[m + 1][1] - t), r))
                held.append(body)
            bodies_of.append(held)
    excluded: set[tuple[int, int]] = set()
    if caps is not None:
        pairs = list(caps.exclude) + [(k, k) for k in range(caps.K)]  # a split capsule's own pieces
        for i, j in pairs:
            for bi in bodies_of[i]:
                for bj in bodies_of[j]:
                    if bi != bj:
                        excluded.add((min(bi, bj), max(bi, bj)))
    return _ArmParts(
        P, inertials, np.asarray(dyn.damping, dtype=np.float64), geoms, sorted(excluded), tuple(defaulted)
    )


def _check_spheres(spheres: Sequence[Sphere | tuple]) -> tuple[Sphere, ...]:
    from baxter_redundancy.kinematics.chain import as_real
    from baxter_redundancy.robots.robot import positive_real

    out = []
    for k, s in enumerate(spheres):
        try:
            sp = s if isinstance(s, Sphere) else Sphere(*s)
        except TypeError:  # not a (center, radius[, velocity]) sequence
            raise InputError(
                f"spheres[{k}] must be a Sphere or (center, radius[, velocity]), got {s!r}"
            ) from None
        vectors = []
        for what, value, unit in (("center", sp.center, "m"), ("velocity", sp.velocity, "m/s")):
            try:
                a = as_real(value, f"spheres[{k}].{what}")  # strings, booleans, complex, too large: refused
            except InputError:
                a = np.full(0, np.nan)
            if a.shape != (3,) or not np.isfinite(a).all():
                raise InputError(f"spheres[{k}].{what} must be 3 finite numbers ({unit}), got {value!r}")
            vectors.append(tuple(a.tolist()))
        r = sp.radius
        if isinstance(r, bool | np.bool_) or not isinstance(r, int | float | np.integer | np.floating):
            raise InputError(f"spheres[{k}].radius must be a finite number > 0 (m), got {r!r}")
        r = positive_real(r, f"spheres[{k}].radius", "m")  # nan, inf, <= 0, an integer too large: refused
        out.append(Sphere(vectors[0], float(r), vectors[1]))
    return tuple(out)


def build_model(
    arms: Mapping[str, Arm] | None = None,
    spheres: Sequence[Sphere | tuple] = (),
    servo: Servo | None = None,
    timestep: float = TIMESTEP,
    *,
    scene: Any = None,
    body: bool | None = None,
    dynamics: Mapping[str, Any] | None = None,
) -> MujocoModel:
    """Build and compile the MuJoCo model of Baxter's arms, or of any arms.

    Baxter's arms (``arm.robot == "baxter"``, named ``"left"``/``"right"``) are built from Baxter's
    data as the module docstring says. Any other arm (a :class:`~baxter_redundancy.kinematics.SerialChain`
    from a URDF, or a DH chain) is built from its description, the same way:

    * one body per chain frame {1}..{n} at the chain's placement ``P_i`` in body i-1, a hinge about
      its local z (so MuJoCo's body poses are ``arm.frames(q)``), body ``<name>_base`` at
      ``T_body_base``, the tool site ``<name>_tool`` at ``T_flange_tool`` in body n;
    * the limits as hard stops :data:`LIMIT_MARGIN` inside, the torque limits bounding the
      actuator forces (none where the arm's is infinite), the servos of :class:`Servo` with gains
      from each joint's inertia at the arm's start posture
      (:func:`~baxter_redundancy.sim.robot.start_pose`), gravity compensation on every body;
    * inertials and joint damping from the URDF (:func:`arm_dynamics`: every link's ``<inertial>``
      folded into the frame it rides on, see
      :func:`~baxter_redundancy.robots.urdf.chain_dynamics`). A moving body whose links carry no
      inertial at all (every body of iiwa14's URDF) gets a default: a solid ball of
      :data:`DEFAULT_LINK_MASS` kg, radius :data:`DEFAULT_LINK_RADIUS` m, midway between its joint and
      the next (listed in :attr:`MujocoModel.defaulted`). MuJoCo needs a positive mass; the servo
      gains scale with each joint's inertia and gravity is compensated, so the velocity tracking
      does not depend on the masses; what the default cannot give is the true coupling between
      joints and the true contact forces;
    * collision geoms from the arm's capsule model, read only through
      :func:`baxter_redundancy.robots.capsules.model_of`: an arm without one (None) is built
      **without collision geoms** (no contact with anything). A capsule end at the tool frame
      (n + 1) is rigid in frame {n}; an end on the axis of the joint between its frame and the
      other end's does not move with that joint and is re-expressed in the other frame (exact);
      a capsule whose ends still sit in different frames is split, as Baxter's wrist is, into one
      capsule per body along the polyline through the axes of the joints between (each vertex the
      point of that axis closest to the segment at the reference posture, zeros within the
      limits: a point on a joint axis is fixed in both bodies it joins). The model's ``exclude``
      pairs, and the pieces of one capsule, do not collide; parent and child bodies never do
      (MuJoCo's parent filter: adjacent links meet at their joint);
    * the robot's body shapes from its description (:func:`_robot_body`: Sawyer's pedestal, controller
      box, feet and head; none for an arm whose description has none), static geoms meeting the
      capsules :class:`~baxter_redundancy.geometry.ProximityModel` checks against them, with the
      description's exclusions (``BodyShape.exclude``).

    Args:
        arms: the arm models by name (default both of Baxter's, hand tool). Baxter's must be named
            ``"left"``/``"right"`` (the tool may differ); another arm's name prefixes its MuJoCo names.
        spheres: sphere obstacles in {B}: :class:`Sphere` or ``(center, radius[, velocity])``.
        servo: the actuator gains (default :class:`Servo`).
        timestep: the physics step (s).
        scene: a :class:`~baxter_redundancy.geometry.Scene` of obstacles (spheres, capsules, boxes;
            fixed or moving), or None.
        body: put the robot's body shapes in the model (Baxter's torso, upper torso, head and
            pedestal; Sawyer's pedestal, controller box, feet and head; from its description). None:
            when every arm is of one robot (whose description has a body).
        dynamics: per arm name, a :class:`~baxter_redundancy.robots.urdf.ChainDynamics` to use
            instead of the one read from the arm's URDF (an arm built in code).

    Raises:
        InputError: a Baxter arm not named left/right, an arm name that is not a plain name, body
            shapes with arms of several robots, an arm whose URDF cannot be read, a bad sphere, timestep
            or scene, or two obstacles of one name.
    """
    from baxter_redundancy.robots.capsules import model_of
    from baxter_redundancy.sim.robot import start_pose

    models = dict(arms) if arms is not None else {s: _baxter.arm(s) for s in _baxter.SIDES}
    if not models:
        raise InputError("build_model needs at least one arm")
    baxter_only = all(a.robot == "baxter" for a in models.values())
    for name, arm in models.items():
        if not isinstance(arm, Arm):
            raise InputError(f"arm {name!r} must be an Arm, got {type(arm).__name__}")
        if arm.robot == "baxter":
            if name not in _baxter.SIDES:
                raise InputError(f"unknown arm {name!r}; expected 'left' and/or 'right'")
        elif not (isinstance(name, str) and name.isidentifier()) or name in _RESERVED:
            raise InputError(
                f"arm name {name!r} must be a plain identifier, not one of {', '.join(_RESERVED)}"
            )
    robots = tuple(dict.fromkeys(str(a.robot) for a in models.values()))
    if body is None:
        body = len(robots) == 1 and bool(_description(robots[0]).body)
    elif body and len(robots) != 1:
        raise InputError(
            f"body=True adds one robot's body shapes: the arms are of several robots ({', '.join(robots)})"
        )
    elif body and not _description(robots[0]).body:
        raise InputError(f"body=True: robot {robots[0]!r} has no body shapes in its description")
    dynamics = dict(dynamics or {})
    unknown = set(dynamics) - set(models)
    if unknown:
        raise InputError(f"dynamics for unknown arm(s) {sorted(unknown)}; the arms are {sorted(models)}")
    servo = servo or Servo()
    if isinstance(timestep, bool) or not isinstance(timestep, int | float) or not (0 < timestep <= 0.01):
        raise InputError(f"timestep must be a number in (0, 0.01] s, got {timestep!r}")
    spheres_ok = _check_spheres(spheres)
    obstacles = _obstacles(spheres_ok, scene)

    parts: dict[str, _ArmParts] = {}
    body_checked: dict[str, frozenset[str]] = {}  # per non-Baxter arm: its capsules checked against the body
    baxter_inertials = link_inertials() if any(a.robot == "baxter" for a in models.values()) else {}
    for name, arm in models.items():
        if arm.robot == "baxter":
            parts[name] = _baxter_parts(arm, baxter_inertials)
        else:
            dyn = dynamics[name] if name in dynamics else arm_dynamics(arm)
            if len(dyn.inertials) != arm.n + 1 or np.shape(dyn.damping) != (arm.n,):
                raise InputError(
                    f"dynamics of arm {name!r} must cover its {arm.n} joints and frames 0..{arm.n}"
                )
            caps = model_of(arm)
            parts[name] = _generic_parts(arm, dyn, caps)
            if caps is not None:  # as ProximityModel: the capsules some joint after the first moves
                moved = np.maximum(caps.a_moved_by, caps.b_moved_by) > 1
                body_checked[name] = frozenset(n for n, m in zip(caps.names, moved, strict=True) if m)

    spec = mujoco.MjSpec()
    spec.modelname = "baxter" if baxter_only else "_".join(dict.fromkeys(a.robot for a in models.values()))
    spec.option.timestep = float(timestep)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # damping and kv implicit
    # The exclusions are explicit (every parent-child pair of links is among them, see
    # excluded_pairs); MuJoCo's own parent filter stays on because it is cheaper (it saves about
    # 0.5 us of a 9 us physics step) and excludes nothing more: tests compare the contacts with
    # it on and off.
    spec.compiler.degree = False  # joint ranges in radians
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.quality.offsamples = 0  # no multisampling: software OpenGL renders faster
    _scenery(spec)

    excluded: list[tuple[str, str]] = []
    owners: dict[str, tuple[str, str]] = {}
    arm_geoms: dict[str, Any] = {}  # geom name -> its spec (a non-Baxter arm's: its body-contact bits)
    part_joint: dict[tuple[str, str], int] = {}
    for side, arm in models.items():
        pa = parts[side]
        rgba = (
            ([0.55, 0.12, 0.12, 1.0] if side == "left" else [0.12, 0.2, 0.55, 1.0])
            if arm.robot == "baxter"
            else list(_ARM_RGBA)
        )

        def add_geoms(holder: Any, i: int, side: str = side, pa: _ArmParts = pa, rgba: list = rgba) -> None:
            for gname, gbody, a, bb, r in pa.geoms:
                if gbody == i:
                    g = holder.add_geom(name=f"{side}_{gname}")
                    if np.linalg.norm(np.subtract(bb, a)) < 1e-9:  # a == b: a ball
                        g.type = mujoco.mjtGeom.mjGEOM_SPHERE
                        g.pos = a
                    else:
                        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
                        g.fromto = [*a, *bb]
                    g.size = [r, 0.0, 0.0]
                    g.rgba = rgba
                    g.group = _GROUP_ARM
                    part = gname.split("/")[0]
                    owners[f"{side}_{gname}"] = (side, part)
                    arm_geoms[f"{side}_{gname}"] = g
                    part_joint[(side, part)] = max(part_joint.get((side, part), -1), i - 1)

        base = spec.worldbody.add_body(name=f"{side}_base")
        base.pos = arm.T_body_base[:3, 3]
        base.quat = _quat(arm.T_body_base[:3, :3])
        add_geoms(base, 0)
        parent = base
        for i in range(1, arm.n + 1):
            T = pa.local[i - 1]
            b = parent.add_body(name=f"{side}_{i}")
            b.pos, b.quat = T[:3, 3], _quat(T[:3, :3])
            m, c, I = pa.inertials[i - 1]
            b.mass, b.ipos = m, c
            b.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
            b.explicitinertial = True
            b.gravcomp = 1.0
            j = b.add_joint(name=arm.joint_names[i - 1])
            j.type = mujoco.mjtJoint.mjJNT_HINGE
            j.axis = [0.0, 0.0, 1.0]
            j.range = [arm.lower[i - 1], arm.upper[i - 1]]
            j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            j.solref_limit = list(_LIMIT_SOLREF)
            j.solimp_limit = list(_LIMIT_SOLIMP)
            j.margin = LIMIT_MARGIN
            j.damping = [float(pa.damping[i - 1]), 0.0, 0.0]  # MuJoCo 4: (linear, 2 higher orders)
            tau = float(arm.torque_limits[i - 1])
            if math.isfinite(tau):
                j.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
                j.actfrcrange = [-tau, tau]
            else:  # a URDF without an effort limit: the actuators are not bounded
                j.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
            add_geoms(b, i)
            parent = b
        site = parent.add_site(name=f"{side}_tool")
        site.pos = arm.T_flange_tool[:3, 3]
        site.quat = _quat(arm.T_flange_tool[:3, :3])
        site.size = [0.01, 0.0, 0.0]
        for i, j in pa.excluded:
            excluded.append((f"{side}_{i}" if i else f"{side}_base", f"{side}_{j}"))
    for b1, b2 in excluded:
        e = spec.add_exclude()
        e.bodyname1, e.bodyname2 = b1, b2

    moving: list[int] = []
    for k, ob in enumerate(obstacles):
        _add_obstacle(spec, k, ob)
        if ob.moving:
            moving.append(k)
    body_names: list[str] = []
    if body and not baxter_only and _description(robots[0]).body:
        _robot_body(spec, robots[0], models, arm_geoms, owners, body_checked)
    elif body and baxter_only:
        from baxter_redundancy.geometry.body import body_obstacles

        for ob in body_obstacles():  # one static body each, so that an exclusion names one shape
            holder = spec.worldbody.add_body(name=f"body_{ob.name}")
            g = _shape_geom(holder, f"body_{ob.name}", ob.shape, None)
            g.rgba = [0.45, 0.45, 0.48, 1.0]
            g.group = _GROUP_BODY
            body_names.append(ob.name)
        lowest = min(_lowest(ob.shape) for ob in body_obstacles())
        spec.geom("floor").pos = [0.0, 0.0, lowest]  # the pedestal stands on it
    elif not baxter_only:  # the floor (visual only) under the lowest arm base
        spec.geom("floor").pos = [0.0, 0.0, min(float(a.T_body_base[2, 3]) for a in models.values())]

    # actuators: compiled once to read each joint's inertia, then the gains set
    for arm in models.values():
        for k, jn in enumerate(arm.joint_names):
            a = spec.add_actuator(name=f"{jn}_servo", target=jn)
            a.trntype = mujoco.mjtTrn.mjTRN_JOINT
            a.set_to_intvelocity(kp=1.0)
            # the activation (the integrated command) is kept within the joint range
            a.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
            a.actrange = [arm.lower[k], arm.upper[k]]
        if servo.feedforward:
            for jn in arm.joint_names:
                a = spec.add_actuator(name=f"{jn}_feed", target=jn)
                a.trntype = mujoco.mjtTrn.mjTRN_JOINT
                a.set_to_velocity(kv=1.0)
    model = _compile(spec)
    if body_names:
        for side, name in _mounted_overlaps(model, models, body_names):
            e = spec.add_exclude()
            e.bodyname1, e.bodyname2 = f"body_{name}", f"{side}_1"
            excluded.append((f"body_{name}", f"{side}_1"))
        model = _compile(spec)
    data = mujoco.MjData(model)
    ids = {s: np.array([model.joint(jn).id for jn in arm.joint_names]) for s, arm in models.items()}
    qpos = {s: model.jnt_qposadr[i].astype(np.intp) for s, i in ids.items()}
    dof = {s: model.jnt_dofadr[i].astype(np.intp) for s, i in ids.items()}
    for s, arm in models.items():
        data.qpos[qpos[s]] = np.clip(start_pose(arm), arm.lower, arm.upper)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    servo_ids: dict[str, NDArray[np.intp]] = {}
    feed_ids: dict[str, NDArray[np.intp]] = {}
    for s, arm in models.items():
        servo_ids[s] = np.array([model.actuator(f"{jn}_servo").id for jn in arm.joint_names], dtype=np.intp)
        feed_ids[s] = (
            np.array([model.actuator(f"{jn}_feed").id for jn in arm.joint_names], dtype=np.intp)
            if servo.feedforward
            else np.zeros(0, dtype=np.intp)
        )
        I = np.diag(M)[dof[s]]
        kp = I * servo.omega**2
        kv = 2.0 * servo.zeta * I * servo.omega
        for k in range(arm.n):
            a = servo_ids[s][k]
            model.actuator_gainprm[a, 0] = kp[k]
            model.actuator_biasprm[a, 1] = -kp[k]
            if servo.feedforward:
                f = feed_ids[s][k]
                model.actuator_gainprm[f, 0] = kv[k]
                model.actuator_biasprm[f, 2] = -kv[k]
            else:
                model.actuator_biasprm[a, 2] = -kv[k]
    owner: dict[int, tuple[str, str]] = {}
    for gid in range(model.ngeom):
        nm = model.geom(gid).name
        if nm.startswith("obstacle_"):
            owner[gid] = ("obstacle", obstacles[int(nm.removeprefix("obstacle_"))].name)
        elif nm.startswith("body_"):
            owner[gid] = ("body", nm.removeprefix("body_"))
        elif nm in owners:
            owner[gid] = owners[nm]
    mocap = {k: int(model.body_mocapid[model.body(f"obstacle_{k}").id]) for k in moving}
    damping_of = {s: parts[s].damping.copy() for s in models}
    return MujocoModel(
        model=model,
        arms=models,
        qpos=qpos,
        dof=dof,
        servo=servo_ids,
        feed=feed_ids,
        site={s: model.site(f"{s}_tool").id for s in models},
        bodies={
            s: np.array([model.body(f"{s}_{i}").id for i in range(1, arm.n + 1)], dtype=np.intp)
            for s, arm in models.items()
        },
        geom_owner=owner,
        mocap=mocap,
        spheres=spheres_ok,
        obstacles=obstacles,
        damping=damping_of[next(iter(models))].copy(),
        excluded=tuple(excluded),
        damping_of=damping_of,
        part_joint=part_joint,
        defaulted={s: parts[s].defaulted for s in models},
    )


def _robot_body(
    spec: mujoco.MjSpec,
    robot: str,
    arms: Mapping[str, Arm],
    arm_geoms: Mapping[str, Any],
    owners: Mapping[str, tuple[str, str]],
    checked: Mapping[str, frozenset[str]],
) -> None:
    """A (non-Baxter) robot's body shapes from its description, and the floor under them.

    Each shape (:attr:`RobotDescription.body <baxter_redundancy.robots.description.RobotDescription.body>`,
    a box or a sphere in {B}) is one static body ``body_<name>``. It meets exactly the arm capsules
    :class:`~baxter_redundancy.geometry.ProximityModel` checks against it: those some joint after the
    first moves (``checked``), less the ones the shape's ``exclude`` names (Sawyer's ``l1``, ``l1_2``
    and ``l2`` under its head). That is a geom-level rule (``l2`` shares its MuJoCo body with ``l2_2``,
    which meets the head), so it is MuJoCo's contact bits, not a body-pair exclusion: every arm geom
    keeps ``contype`` 1 (it meets the arms' geoms and the obstacles as before); a shape that meets every
    capsule keeps the default bits; the shapes that do not are grouped by the capsules they skip, each
    group a bit b of its own (``contype = conaffinity = b``), and ``b`` is added to the ``conaffinity``
    of every arm geom that group meets. (The arms' base bodies are static: MuJoCo never checks them
    against the static shapes.)

    Raises:
        InputError: more than 30 distinct exclusion groups (MuJoCo has 32 contact bits).
    """
    shapes = _description(robot).body
    groups: dict[frozenset[str], int] = {}
    for sh in shapes:
        skip = frozenset(
            gname
            for gname, (side, part) in owners.items()
            if part not in checked.get(side, frozenset()) or part in sh.exclude
        )
        holder = spec.worldbody.add_body(name=f"body_{sh.name}")
        g = holder.add_geom(name=f"body_{sh.name}")
        g.pos = list(sh.center)
        if sh.kind == "box":
            g.type = mujoco.mjtGeom.mjGEOM_BOX
            g.size = list(sh.size)
        else:
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = [sh.size[0], 0.0, 0.0]
        g.rgba = [0.45, 0.45, 0.48, 1.0]
        g.group = _GROUP_BODY
        if skip:
            if skip not in groups:
                if len(groups) >= 30:
                    raise InputError(f"robot {robot!r}: more than 30 body-shape exclusion groups")
                groups[skip] = 1 << (len(groups) + 1)
                for gname, ag in arm_geoms.items():
                    if gname not in skip:
                        ag.conaffinity = int(ag.conaffinity) | groups[skip]
            g.contype = g.conaffinity = groups[skip]
    lowest = min(sh.center[2] - (sh.size[2] if sh.kind == "box" else sh.size[0]) for sh in shapes)
    low_base = min(float(a.T_body_base[2, 3]) for a in arms.values())
    spec.geom("floor").pos = [0.0, 0.0, min(lowest, low_base)]  # the pedestal stands on it


def _compile(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile, a compiler error as the package's InputError (a bad inertial of a URDF, say)."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise InputError(f"MuJoCo could not compile the model: {exc}") from None


def _obstacles(spheres: tuple[Sphere, ...], scene: Any) -> tuple[Any, ...]:
    """The spheres and the scene's obstacles as geometry Obstacles (names unique)."""
    from baxter_redundancy.geometry.scene import Obstacle, Scene
    from baxter_redundancy.geometry.shapes import Sphere as GSphere

    out = [
        Obstacle(
            f"sphere {k}", GSphere(sp.center, sp.radius), velocity=sp.velocity if any(sp.velocity) else None
        )
        for k, sp in enumerate(spheres)
    ]
    if scene is not None:
        if not isinstance(scene, Scene):
            raise InputError(f"scene must be a baxter_redundancy.geometry.Scene, got {type(scene).__name__}")
        out += list(scene)
    names = [o.name for o in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"obstacle name(s) {dup} given twice (the spheres are named 'sphere <k>')")
    return tuple(out)


def _lowest(shape: Any) -> float:
    """The lowest z (m) of a shape in {B}."""
    if hasattr(shape, "half_extents"):
        return float(shape.center[2] - np.abs(shape.rotation).dot(shape.half_extents)[2])
    if hasattr(shape, "a"):
        return float(min(shape.a[2], shape.b[2]) - shape.radius)
    return float(shape.center[2] - shape.radius)


def _shape_geom(holder: Any, name: str, shape: Any, origin: NDArray[np.float64] | None) -> Any:
    """A geom of a geometry Sphere, Capsule or Box in ``holder``; ``origin``: the holder's position
    in {B} (a mocap body), None for a static holder at the origin."""
    o = np.zeros(3) if origin is None else origin
    g = holder.add_geom(name=name)
    if hasattr(shape, "half_extents"):
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = np.asarray(shape.half_extents, dtype=np.float64)
        g.pos = np.asarray(shape.center) - o
        g.quat = _quat(shape.rotation)
    elif hasattr(shape, "a"):
        a, b = np.asarray(shape.a) - o, np.asarray(shape.b) - o
        if np.linalg.norm(b - a) < 1e-9:  # a == b: a ball
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = [shape.radius, 0.0, 0.0]
            g.pos = a
        else:
            g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            g.fromto = [*a, *b]
            g.size = [shape.radius, 0.0, 0.0]
    else:
        g.type = mujoco.mjtGeom.mjGEOM_SPHERE
        g.size = [shape.radius, 0.0, 0.0]
        g.pos = np.asarray(shape.center) - o
    return g


def _add_obstacle(spec: mujoco.MjSpec, k: int, ob: Any) -> None:
    """Obstacle ``k``: a static geom, or a mocap body at the shape's reference point (it moves)."""
    if ob.moving:
        holder = spec.worldbody.add_body(name=f"obstacle_{k}", mocap=True)
        origin = np.asarray(ob.shape.center, dtype=np.float64)
        holder.pos = origin
        g = _shape_geom(holder, f"obstacle_{k}", ob.shape, origin)
    else:
        g = _shape_geom(spec.worldbody, f"obstacle_{k}", ob.shape, None)
    g.rgba = [0.08, 0.08, 0.08, 1.0]
    g.group = _GROUP_OBSTACLE


def _mounted_overlaps(
    model: mujoco.MjModel, arms: Mapping[str, Arm], body_names: list[str]
) -> list[tuple[str, str]]:
    """(side, body shape) pairs where the shoulder link (body 1, mounted on the torso) touches a body
    shape at some s0 within its range (MuJoCo's collision test; 181 angles, the rest at neutral)."""
    data = mujoco.MjData(model)
    shape_of = {model.body(f"body_{n}").id: n for n in body_names}
    out: set[tuple[str, str]] = set()
    for side, arm in arms.items():
        b1 = model.body(f"{side}_1").id
        adr = model.jnt_qposadr[model.joint(arm.joint_names[0]).id]
        q = np.clip(arm.pose("neutral"), arm.lower, arm.upper)
        for s0 in np.linspace(arm.lower[0], arm.upper[0], 181):
            data.qpos[adr : adr + arm.n] = q
            data.qpos[adr] = s0
            mujoco.mj_forward(model, data)
            for c in data.contact[: data.ncon]:
                bodies = {int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])}
                if b1 in bodies:
                    other = (bodies - {b1}).pop() if len(bodies) > 1 else b1
                    if other in shape_of:
                        out.add((side, shape_of[other]))
    return sorted(out)


def _scenery(spec: mujoco.MjSpec) -> None:
    """Light, a floor (visual only: below the pedestal) and a camera for the stills."""
    spec.worldbody.add_light(pos=[0.5, 0.0, 2.5], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    floor = spec.worldbody.add_geom(name="floor")
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [3.0, 3.0, 0.05]
    floor.pos = [0.0, 0.0, -0.93]
    floor.rgba = [0.85, 0.85, 0.82, 1.0]
    floor.contype = 0
    floor.conaffinity = 0
    cam = spec.worldbody.add_camera(name="front")
    eye, target = np.array([2.4, 1.3, 1.0]), np.array([0.3, 0.0, -0.05])
    cam.pos = eye
    z = (eye - target) / np.linalg.norm(eye - target)
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    cam.quat = _quat(np.column_stack([x, np.cross(z, x), z]))


def quat_of(R: ArrayLike) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of a rotation matrix (3, 3)."""
    return _quat(np.asarray(R, dtype=np.float64))
