"""The :class:`Arm` type: a named serial chain (7 joints for redundancy) with limits, speeds, mount and tool.

A thin object layer over :mod:`baxter_redundancy.kinematics`: every method
validates its input once and calls the one implementation there.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics import chain as _chain
from baxter_redundancy.kinematics.chain import Chain, JacobianFrame, KinematicState, PoseFrame, as_real
from baxter_redundancy.kinematics.manipulability import Axes, manipulability, select_axes
from baxter_redundancy.robots.capsules import CapsuleModel

__all__ = ["Arm", "KinematicState"]

# Snap tolerance of :meth:`Arm.snap_to_limits` (rad): 1e-7 rad (6e-6 deg) covers degrees written
# to 5 decimals and float rounding, and is far below a joint encoder's resolution (~1e-4 rad).
LIMIT_SNAP = 1e-7


@dataclass(frozen=True, eq=False)
class Arm:
    """One arm: its chain plus the facts a controller needs.

    Attributes:
        name: e.g. ``"left"``.
        chain: the chain (a :class:`~baxter_redundancy.kinematics.DHChain` or a
            :class:`~baxter_redundancy.kinematics.SerialChain`; limits, mount ``T_body_base``,
            tool ``T_flange_tool``).
        velocity_limits: maximum joint speeds (rad/s), (n,).
        torque_limits: peak joint torques (N m), (n,).
        tool: name of the tool frame (``"hand"``, ``"gripper"``, ..., or ``"custom"``).
        poses: named joint configurations (rad).
        robot: the robot this arm belongs to (``"baxter"``, ``"panda"``, ..., ``"urdf"``).
        capsules: the arm's collision capsules (:class:`~baxter_redundancy.robots.capsules.CapsuleModel`,
            end points fixed in the chain's frames; read it through
            :func:`~baxter_redundancy.robots.capsules.model_of`); None (an arm without a model):
            collision avoidance refuses the arm rather than give it another robot's shapes.
        source: where the description came from (``file``, ``package``, ``version``,
            ``licence``, ...), for run metadata.
    """

    name: str
    chain: Chain
    velocity_limits: NDArray[np.float64]
    torque_limits: NDArray[np.float64]
    tool: str = "hand"
    poses: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    robot: str = "baxter"
    capsules: CapsuleModel | None = None
    source: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for attr in ("velocity_limits", "torque_limits"):
            v = np.array(as_real(getattr(self, attr), attr))
            if v.shape != (self.chain.n,) or np.any(~(v > 0)):
                raise InputError(f"{attr} must be {self.chain.n} positive numbers, got {v!r}")
            v.setflags(write=False)
            object.__setattr__(self, attr, v)
        poses = {}
        for key, q in self.poses.items():
            arr = np.array(as_real(q, f"pose {key!r}"))
            if arr.shape != (self.chain.n,):
                raise InputError(f"pose {key!r} must have {self.chain.n} joint angles, got shape {arr.shape}")
            arr.setflags(write=False)
            poses[key] = arr
        object.__setattr__(self, "poses", MappingProxyType(poses))
        object.__setattr__(self, "source", MappingProxyType(dict(self.source)))
        if self.capsules is not None:
            if not isinstance(self.capsules, CapsuleModel):
                raise InputError(f"capsules must be a CapsuleModel or None, got {self.capsules!r}"[:200])
            if self.capsules.n != self.chain.n:
                raise InputError(
                    f"the capsule model is for {self.capsules.n} joints, the arm has {self.chain.n}"
                )

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        base_link: str,
        tip_link: str,
        tool: ArrayLike | None = None,
        name: str = "arm",
        **options: Any,
    ) -> Arm:
        """An arm from a URDF file: the joints on the path ``base_link`` -> ``tip_link``.

        Revolute and continuous joints become the chain's joints; fixed joints are folded into the
        next joint's placement (or, after the last joint, into the tool frame). Prismatic, planar,
        floating and mimic joints are refused, naming the joint. Limits (position, velocity,
        effort) come from each joint's ``<limit>``; a continuous joint gets +-2 pi
        (:data:`baxter_redundancy.robots.urdf.CONTINUOUS_LIMIT`). Frame {0} is ``base_link``.

        Args:
            path: the URDF file; a ``.xacro`` file is expanded with its default arguments by the
                ``xacro`` package (for other arguments, expand it first:
                :func:`baxter_redundancy.robots.urdf.expand_xacro`).
            base_link, tip_link: the chain's first and last link.
            tool: an extra tool transform (4, 4) after ``tip_link`` (None: the tip link's frame).
            name: the arm's name.
            **options: ``poses`` (named configurations), ``robot``, ``tool_name``, ``source`` (extra
                provenance entries), as for :class:`Arm`.

        Raises:
            InputError: an unreadable URDF, unknown links, no path, or an unsupported joint.
        """
        from baxter_redundancy.robots import urdf as _urdf

        if not str(path).strip():  # Path("") is "." (the current folder): say what was given
            raise InputError("the URDF path is empty")
        return _urdf.arm_from_urdf(Path(path), base_link, tip_link, tool=tool, name=name, **options)

    # ---- facts ---------------------------------------------------------------
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, e.g. ``("left_s0", ..., "left_w2")``."""
        return self.chain.joint_names

    @property
    def n(self) -> int:
        """Number of joints (7 for every built-in arm)."""
        return self.chain.n

    @property
    def lower(self) -> NDArray[np.float64]:
        """Lower joint limits (rad), (n,)."""
        return self.chain.lower

    @property
    def upper(self) -> NDArray[np.float64]:
        """Upper joint limits (rad), (n,)."""
        return self.chain.upper

    @property
    def T_body_base(self) -> NDArray[np.float64]:
        """Pose of the arm base frame {0} (at the s0 joint) in the body frame {B}."""
        return self.chain.T_body_base

    @property
    def T_flange_tool(self) -> NDArray[np.float64]:
        """Pose of the tool frame in frame {7} (the hand)."""
        return self.chain.T_flange_tool

    def pose(self, name: str) -> NDArray[np.float64]:
        """A named configuration (rad), e.g. ``arm.pose("neutral")``."""
        try:
            return self.poses[name].copy()
        except KeyError:
            known = ", ".join(sorted(self.poses)) or "none (this arm has no named poses; give the angles)"
            raise InputError(f"unknown pose {name!r}; known poses: {known}") from None

    def with_tool(self, T_flange_tool: ArrayLike, tool: str = "custom") -> Arm:
        """The same arm with another tool transform (4x4 in frame {7})."""
        return replace(self, chain=replace(self.chain, T_flange_tool=np.asarray(T_flange_tool)), tool=tool)

    def with_capsules(self, capsules: CapsuleModel | None) -> Arm:
        """The same arm with another collision model (None: none; avoidance then refuses the arm)."""
        return replace(self, capsules=capsules)

    def check(self, q: ArrayLike, check_limits: bool = True) -> NDArray[np.float64]:
        """Validate ``q`` (..., 7) and return it as a float array of the same shape."""
        Q, batch = self.chain.prepare(q, check_limits)
        return Q.reshape(batch + (self.n,))

    def snap_to_limits(self, q: ArrayLike, tol: float = LIMIT_SNAP) -> NDArray[np.float64]:
        """``q`` (..., 7) with values within ``tol`` (rad) outside a limit moved onto it.

        For joint values converted from degrees at the config edge: a start posture written
        exactly at a limit comes back a rounding error outside it. Values further outside are
        left as they are (so :meth:`check` still refuses them); the limit check itself stays strict.
        """
        Q = self.check(q, check_limits=False).copy()
        lo, hi = self.lower, self.upper
        Q = np.where((Q < lo) & (Q >= lo - tol), lo, Q)
        return np.where((Q > hi) & (Q <= hi + tol), hi, Q)

    # ---- kinematics ----------------------------------------------------------
    def fk(self, q: ArrayLike, frame: PoseFrame = "base", check_limits: bool = True) -> NDArray[np.float64]:
        """Tool pose (..., 4, 4) in the arm base frame {0} or the body frame {B}."""
        return _chain.forward_kinematics(self.chain, q, frame, check_limits)

    def frames(
        self, q: ArrayLike, frame: PoseFrame = "base", check_limits: bool = True
    ) -> NDArray[np.float64]:
        """Frames {0}..{7} (..., 8, 4, 4) in {0} (or {B})."""
        return _chain.frames(self.chain, q, frame, check_limits)

    def jacobian(
        self,
        q: ArrayLike,
        frame: JacobianFrame = "base",
        axes: Axes = "all",
        check_limits: bool = True,
    ) -> NDArray[np.float64]:
        """Geometric Jacobian (..., 6, 7) rows [v; omega] (or the ``axes`` rows)."""
        J = _chain.jacobian(self.chain, q, frame, check_limits)
        return J if axes == "all" else select_axes(J, axes)

    def hessian(
        self, q: ArrayLike, frame: JacobianFrame = "base", check_limits: bool = True
    ) -> NDArray[np.float64]:
        """dJ/dq (..., 7, 6, 7), analytic."""
        return _chain.hessian(self.chain, q, frame, check_limits)

    def state(self, q: ArrayLike, gradient: bool = False, check_limits: bool = True) -> KinematicState:
        """Fused FK + base Jacobian + w (+ xi): the fastest per-step call."""
        return _chain.state(self.chain, q, gradient, check_limits)

    def manipulability(
        self, q: ArrayLike, axes: Axes = "all", check_limits: bool = True
    ) -> NDArray[np.float64] | Any:
        """w of configurations (...,7); the vectorised batch kernel for ``axes="all"``."""
        if axes == "all":
            if self.chain.is_single(q):  # one configuration: the fused one-call kernel
                return float(_chain.state(self.chain, q, check_limits=check_limits).w)
            w = _chain.manipulability_of_configurations(self.chain, q, check_limits)
            return float(w) if w.ndim == 0 else w
        return manipulability(self.jacobian(q, axes=axes, check_limits=check_limits))

    def manipulability_gradient(self, q: ArrayLike, check_limits: bool = True) -> NDArray[np.float64]:
        """Analytic xi = dw/dq, thesis (3.5), (..., 7)."""
        return _chain.manipulability_gradient(self.chain, q, check_limits)

    def ik(
        self,
        T_target: ArrayLike,
        seed: ArrayLike | None = None,
        position_only: bool = False,
        frame: PoseFrame = "base",
        **options: Any,
    ) -> Any:
        """Inverse kinematics of the tool pose ``T_target`` (4, 4): an ``IKResult``.

        ``seed`` is the initial joint guess (7,) (None: mid-range of the limits); other
        keywords (``rng``, ``tol``, ``tol_rot``, ``max_restarts``, ``time_limit``, ...)
        go to :func:`baxter_redundancy.kinematics.ik.ik`.
        """
        from baxter_redundancy.kinematics.ik import ik as _ik

        return _ik(self, T_target, seed=seed, position_only=position_only, frame=frame, **options)

    def describe(self) -> dict[str, Any]:
        """What rebuilds this arm (JSON-ready): robot, name, tool, the tool transform, the source and the
        capsule model (:meth:`CapsuleModel.describe`, or None).

        :func:`baxter_redundancy.robots.from_description` turns it back into an equal arm (the same
        chain numbers bit for bit), so run metadata can name the arm instead of a joint-name prefix.
        """
        return {
            "robot": self.robot,
            "name": self.name,
            "tool": self.tool,
            "T_flange_tool": self.T_flange_tool.tolist(),
            "source": dict(self.source),
            "capsules": None if self.capsules is None else self.capsules.describe(),
        }

    def __repr__(self) -> str:
        return f"Arm(name={self.name!r}, tool={self.tool!r}, joints={list(self.joint_names)})"
