"""Every near pair of the driven arm: its link capsules against the scene, Baxter's body, its own links
and the other arm, with signed distances, closest points and their Jacobians, in one compiled call.

Any 7-joint arm with a capsule model (:func:`baxter_redundancy.robots.capsules.model_of`) works: its K
capsules, its self-collision exclusions (``CapsuleModel.exclude``), and the other arm's own model. The
body shapes are Baxter's and are used for Baxter's arms only (other robots' descriptions carry none).
An arm without a model is refused with an :class:`~baxter_redundancy.errors.InputError`.

For a pair with signed distance d (:mod:`.distance`), closest points ``p_link`` (on the driven arm's
capsule) and ``p_other``, and unit normal n (``p_link - p_other = d n``; moving the link along n increases
d), the derivatives are first-order exact wherever the closest points are unique:

* ``grad = n^T J_p`` (P, 7): ``J_p`` the linear Jacobian of the link's axis point ``(1 - t) a + t b``
  (columns ``z_i x (p - o_i)`` of the joints that move it); for an own-link pair ``n^T (J_p - J_p')``;
* ``ddt = -n^T v_other``: v_other the velocity of the other side's closest point: the obstacle's velocity
  at time t, or ``J_p'(q_other) qdot_other`` on the other arm; 0 for the body and own links.

So ``d(t + dt) ~ d + (grad . qdot + ddt) dt``: NEO's velocity damper (Haviland & Corke, RA-L 2021)
``grad . qdot + ddt >= -xi (d - d_s) / (d_i - d_s)``.

Pairs left out (documented here, checked by tests/test_scene_proximity.py):

* a capsule no joint moves (Baxter's s0 column, capsule 0, ``shoulder``; any arm's base capsule) as the
  driven side against the scene, the body and the other arm: grad = 0, so such a row could not be acted on;
* own pairs the model excludes; Baxter's (:data:`EXCLUDED_OWN_PAIRS`): adjacent capsules (they share an end),
  and the pairs one short link apart whose capsules overlap at a named pose (neutral, thesis start):
  shoulder-upper_arm and upper_arm-forearm (through the 0.069 m offsets of s1 and e1, overlap 0.051 m at
  every posture), forearm-hand (through the 0.116 m wrist, overlap 0.011 m at the thesis start);
* a capsule moved by joint 1 alone against the body (Baxter's shoulder_offset): s0 alone moves it, at a
  fixed height beside the upper torso, where it stays 7.6 mm to 0.23 m clear over the whole s0 range.

Example (the thesis start is clear of everything by 6.7 cm, the upper arm beside the upper torso):
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.geometry import ProximityModel
    >>> left, right = br.baxter.left_arm(), br.baxter.right_arm()
    >>> model = ProximityModel(left, other_arm=right)
    >>> prox = model.compute(left.pose("thesis_start"), q_other=right.pose("thesis_start"))
    >>> i = int(np.argmin(prox.d))
    >>> model.pair_name(prox, i), round(float(prox.d[i]), 3), prox.grad.shape[1]
    ('upper_arm / body upper_torso', 0.067, 7)
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import _distance_kernels as _dk
from baxter_redundancy.geometry.body import body_exclusions, body_obstacles
from baxter_redundancy.geometry.capsules import CAPSULE_NAMES
from baxter_redundancy.geometry.scene import Obstacle, Scene
from baxter_redundancy.geometry.shapes import Box, Capsule, Sphere
from baxter_redundancy.robots import capsules as _models
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.capsules import CapsuleModel
from baxter_redundancy.validate import Real

__all__ = [
    "EXCLUDED_OWN_PAIRS",
    "KIND_BODY",
    "KIND_NAMES",
    "KIND_OBSTACLE",
    "KIND_OTHER_ARM",
    "KIND_SELF",
    "OWN_PAIRS",
    "Proximity",
    "ProximityModel",
]

KIND_OBSTACLE = _dk.KIND_OBSTACLE  # 0: an obstacle of the scene
KIND_BODY = _dk.KIND_BODY  # 1: a shape of Baxter's body (geometry.BODY_NAMES)
KIND_SELF = _dk.KIND_SELF  # 2: another capsule of the driven arm
KIND_OTHER_ARM = _dk.KIND_OTHER_ARM  # 3: a capsule of the other arm
KIND_NAMES = ("obstacle", "body", "self", "other_arm")

_N = _dk.N_JOINTS  # the arm's joint count here
_K = len(CAPSULE_NAMES)
# Baxter's (other, link) index pairs, link > other (its model's exclude); see the module docstring.
EXCLUDED_OWN_PAIRS: tuple[tuple[int, int], ...] = _models.baxter().exclude
OWN_PAIRS: tuple[tuple[int, int], ...] = _models.baxter().own_pairs


def _env_links(model: CapsuleModel) -> NDArray[np.int64]:
    """The capsules that are a driven side against the scene and the other arm: those some joint moves."""
    return model.driven


def _body_links(model: CapsuleModel) -> NDArray[np.int64]:
    """The capsules tested against the body: those moved by more than joint 1 (see the module docstring)."""
    return np.flatnonzero(np.maximum(model.a_moved_by, model.b_moved_by) > 1).astype(np.int64)


_ENV_LINKS = _env_links(_models.baxter())  # Baxter's: the s0 column (0) is never the driven side
_BODY_LINKS = _body_links(_models.baxter())  # nor the shoulder_offset against the body


class Proximity(NamedTuple):
    """The near pairs of one arm at one instant (P pairs, P may be 0), all in {B}.

    Attributes:
        d: signed distance of each pair (m), (P,); negative = penetration.
        grad: dd/dq of the driven arm (m/rad), (P, n); for an own-link pair both links' terms.
        ddt: dd/dt from the other side's motion (m/s), (P,): an obstacle's velocity or the other arm's
            qdot; 0 for fixed shapes and own links.
        normal: unit vector (P, 3) from the other side's closest point to the link's (``p_link - p_other
            = d normal``; when they overlap, the direction that separates them).
        p_link: closest point on the driven arm's capsule surface (m), (P, 3).
        p_other: closest point on the other side's surface (m), (P, 3).
        link: capsule index of the driven arm (its model's names; :data:`CAPSULE_NAMES` for Baxter), (P,) int.
        other: index of the obstacle (scene order) / body shape (:data:`BODY_NAMES`) / own link / other
            arm's capsule, (P,) int.
        kind: (P,) int: 0 obstacle of the scene, 1 Baxter's body, 2 own link, 3 other arm.
    """

    d: NDArray[np.float64]
    grad: NDArray[np.float64]
    ddt: NDArray[np.float64]
    normal: NDArray[np.float64]
    p_link: NDArray[np.float64]
    p_other: NDArray[np.float64]
    link: NDArray[np.int64]
    other: NDArray[np.int64]
    kind: NDArray[np.int64]


def _geo_row(shape: Sphere | Capsule | Box) -> NDArray[np.float64]:
    row = np.zeros(17)
    if isinstance(shape, Box):
        row[0] = _dk.BOX
        row[2:5] = shape.center
        row[5:8] = shape.half_extents
        row[8:17] = np.asarray(shape.rotation).ravel()
    else:
        row[0] = _dk.CAPSULE
        a, b = (shape.center, shape.center) if isinstance(shape, Sphere) else (shape.a, shape.b)
        row[1] = shape.radius
        row[2:5] = a
        row[5:8] = b
    return row


def _pack(arm: Arm) -> NDArray[np.float64]:
    """The arm's chain for the kernel: its table (7, c), T_body_base (4, 4), T_flange_tool (4, 4), flat."""
    return np.ascontiguousarray(
        np.concatenate([arm.chain.table.ravel(), arm.T_body_base.ravel(), arm.T_flange_tool.ravel()])
    )


def _check_arm(arm: object, what: str) -> tuple[Arm, CapsuleModel]:
    if not isinstance(arm, Arm) or arm.n != _N:
        raise InputError(f"{what} must be a 7-joint Arm, got {arm!r}")
    model = _models.model_of(arm)
    if model is None:
        raise InputError(
            f"{what} {arm.name!r} ({arm.robot}) has no collision capsules: collision avoidance needs the "
            "arm's capsule model (Arm.capsules; it never gives an arm another robot's link shapes)"
        )
    return arm, model


class ProximityModel:
    """The driven arm's link capsules against the scene, Baxter's body, its own links and the other arm.

    Args:
        arm: the driven arm.
        scene: the obstacles (a :class:`Scene`, or a sequence of :class:`Obstacle`); None: none.
        body: include the robot's body shapes where its description has them (:func:`body_obstacles`:
            Baxter's torso, head and pedestal; Sawyer's pedestal and head); other robots have none.
        self_collision: include the own-link pairs :data:`OWN_PAIRS`.
        other_arm: the other arm (its capsules are moving obstacles); then :meth:`compute` needs
            ``q_other``.
        influence: only pairs with d < influence (m) are returned; > 0.

    Raises:
        InputError: a bad argument (named).
    """

    def __init__(
        self,
        arm: Arm,
        scene: Scene | None = None,
        *,
        body: bool = True,
        self_collision: bool = True,
        other_arm: Arm | None = None,
        influence: float = 0.3,
    ) -> None:
        self.arm, self.capsules = _check_arm(arm, "arm")
        if scene is None:
            scene = Scene()
        elif not isinstance(scene, Scene):
            scene = Scene(scene)
        self.scene = scene
        self.other_arm: Arm | None = None
        caps_o = self.capsules
        if other_arm is not None:
            self.other_arm, caps_o = _check_arm(other_arm, "other_arm")
        self.other_capsules = caps_o if other_arm is not None else None
        if self.other_arm is self.arm:
            raise InputError("other_arm must be another arm than arm")
        self.influence = Real(0.0, 10.0, open_lo=True).check(influence, "influence")
        self.body = bool(body)
        self.self_collision = bool(self_collision)
        K = self.capsules.K
        env_links, body_links = _env_links(self.capsules), _body_links(self.capsules)
        body_shapes = body_obstacles(self.arm.robot) if self.body else ()  # the robot's description's
        shapes: list[Obstacle] = list(scene.obstacles) + list(body_shapes)
        n_scene = len(scene)
        # each shape's links: the scene's meet env_links; a body shape meets body_links less the capsules
        # its description excludes (they overlap it at every posture, e.g. Sawyer's l1 under its head)
        skip = body_exclusions(self.arm.robot) if self.body else ()
        names = self.capsules.names
        shape_links = [env_links] * n_scene + [
            np.array([k for k in body_links if names[k] not in ex], dtype=np.int64) for ex in skip
        ]
        geo = np.zeros((len(shapes), _dk.G_MASK + K))
        wps = [np.zeros((1, 4))]
        start = 1
        for m, o in enumerate(shapes):
            geo[m, : _dk.G_VEL] = _geo_row(o.shape)
            geo[m, _dk.G_REF : _dk.G_REF + 3] = o.shape.center
            if o.velocity is not None:
                geo[m, _dk.G_MKIND] = _dk.VELOCITY
                geo[m, _dk.G_VEL : _dk.G_VEL + 3] = o.velocity
            elif o.waypoints is not None:
                geo[m, _dk.G_MKIND] = _dk.WAYPOINTS
                geo[m, _dk.G_WP_START], geo[m, _dk.G_WP_COUNT] = start, len(o.waypoints)
                wps.append(np.asarray(o.waypoints))
                start += len(o.waypoints)
            geo[m, _dk.G_GROUP] = _dk.KIND_OBSTACLE if m < n_scene else _dk.KIND_BODY
            geo[m, _dk.G_INDEX] = m if m < n_scene else m - n_scene
            geo[m, _dk.G_MASK + shape_links[m]] = 1.0
        self._geo = geo
        self._wp = np.ascontiguousarray(np.concatenate(wps))
        # own pairs as (link, other) = (distal, proximal)
        self._own = np.array(
            [(j, i) for i, j in self.capsules.own_pairs] if self_collision else [], dtype=np.int64
        ).reshape(-1, 2)
        n_other = len(env_links) * caps_o.K if self.other_arm is not None else 0
        n_shape = sum(len(links) for links in shape_links)
        self._pmax = max(1, n_shape + len(self._own) + n_other)
        arm_o = self.other_arm if self.other_arm is not None else self.arm
        self._static = _dk.pack_static(
            _pack(self.arm), _pack(arm_o), _models.pack(self.capsules), _models.pack(caps_o),
            env_links, geo, self._wp, self._own,
        )  # fmt: skip
        self._zero = np.zeros(_N)
        # the rows of the compiled users (control's clearance, dampers, Maciejewski-Klein) and their state
        self._rows = np.empty((self._pmax, _dk.NCOL + 3))
        self._key = np.zeros(_dk.KEY_SIZE)
        self.obstacle_names: tuple[str, ...] = scene.names
        self.body_names: tuple[str, ...] = tuple(o.name for o in body_shapes)

    @staticmethod
    def _joints(x: ArrayLike, name: str) -> NDArray[np.float64]:
        v = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=np.float64)
        if v.shape != (_N,):
            raise InputError(f"{name} must be {_N} joint values, got shape {v.shape}")
        return v

    def compute(
        self,
        q: ArrayLike,
        t: float = 0.0,
        q_other: ArrayLike | None = None,
        qdot_other: ArrayLike | None = None,
    ) -> Proximity:
        """The pairs with d < influence at configuration ``q`` (rad, (7,)) and time ``t`` (s).

        Args:
            q: the driven arm's joints (rad), (7,) (joint limits are not checked here).
            t: time (s) at which the scene's moving obstacles are placed.
            q_other: the other arm's joints (rad), (7,): required when the model has ``other_arm``.
            qdot_other: the other arm's joint speeds (rad/s), (7,); None: at rest.

        Returns:
            :class:`Proximity`, pairs in the order scene, body, own links, other arm.

        Raises:
            InputError: a bad shape or a non-finite value, or q_other missing.
        """
        qa = self._joints(q, "q")
        tt = float(t)
        if not math.isfinite(tt):
            raise InputError(f"t must be a finite time (s), got {t!r}")
        have = self.other_arm is not None
        if have:
            if q_other is None:
                raise InputError("q_other is required: the model has other_arm")
            qo = self._joints(q_other, "q_other")
            qdo = self._zero if qdot_other is None else self._joints(qdot_other, "qdot_other")
        else:
            qo = qdo = self._zero
        out = np.empty((self._pmax, _dk.NCOL + 3))
        c = _dk.proximity(qa, self._static, tt, have, qo, qdo, self.influence, out)
        if c < 0:
            raise self.kernel_error(c, qa, qo, qdo)
        iv = out.view(np.int64)
        return Proximity(
            out[:c, 0], out[:c, 1:8], out[:c, 8], out[:c, 9:12], out[:c, 12:15], out[:c, 15:18],
            iv[:c, 18], iv[:c, 19], iv[:c, 20],
        )  # fmt: skip

    @property
    def compiled(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(static, rows, key)``: what a compiled user passes to ``_distance_kernels.proximity_cached``.

        ``static`` is the packed model, ``rows`` (P_max, NCOL + 3) the rows of the last state the
        compiled users asked for and ``key`` (KEY_SIZE,) that state, shared by every user of this
        model (one geometry call per state). :meth:`compute` neither reads nor writes them.
        """
        return self._static, self._rows, self._key

    def other_state(
        self, q_other: ArrayLike | None = None, qdot_other: ArrayLike | None = None
    ) -> tuple[bool, NDArray[np.float64], NDArray[np.float64]]:
        """``(have_other, q_other, qdot_other)`` as :meth:`compute` takes them, for the compiled users.

        Raises:
            InputError: as :meth:`compute` (q_other missing, or of a bad shape).
        """
        if self.other_arm is None:
            return False, self._zero, self._zero
        if q_other is None:
            raise InputError("q_other is required: the model has other_arm")
        qo = np.ascontiguousarray(self._joints(q_other, "q_other"))
        qdo = (
            self._zero if qdot_other is None else np.ascontiguousarray(self._joints(qdot_other, "qdot_other"))
        )
        return True, qo, qdo

    @staticmethod
    def kernel_error(
        code: int, q: NDArray[np.float64], q_other: NDArray[np.float64], qdot_other: NDArray[np.float64]
    ) -> InputError:
        """The error of :meth:`compute` for the kernel's negative ``code`` (-1 q, -2 q_other, -3 qdot_other)."""
        name, v = (("q", q), ("q_other", q_other), ("qdot_other", qdot_other))[-code - 1]
        return InputError(f"{name} must be finite, got {np.asarray(v).tolist()}")

    def pair_name(self, prox: Proximity, i: int) -> str:
        """A readable name of pair ``i`` of ``prox``, e.g. ``"forearm / obstacle ball"``."""
        names = self.capsules.names
        link = names[int(prox.link[i])]
        kind, other = int(prox.kind[i]), int(prox.other[i])
        if kind == KIND_OBSTACLE:
            return f"{link} / obstacle {self.obstacle_names[other]}"
        if kind == KIND_BODY:
            return f"{link} / body {self.body_names[other]}"
        if kind == KIND_SELF:
            return f"{link} / own {names[other]}"
        assert self.other_capsules is not None
        return f"{link} / other arm {self.other_capsules.names[other]}"

    def __repr__(self) -> str:
        return (
            f"ProximityModel(arm={self.arm.name!r}, obstacles={len(self.scene)}, body={self.body}, "
            f"self_collision={self.self_collision}, other_arm={None if self.other_arm is None else self.other_arm.name!r}, "
            f"influence={self.influence})"
        )
