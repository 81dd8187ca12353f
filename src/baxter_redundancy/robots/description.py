"""A robot as data: its arms, its body shapes, its velocity-mode rules, beside each arm's :class:`Arm`.

An :class:`~baxter_redundancy.robots.Arm` describes one chain (joints, limits, tools, named poses,
link capsules). A :class:`RobotDescription` describes what the robot adds around its arms: the fixed
body shapes in the body frame {B} (Baxter's torso, head and pedestal; Sawyer's pedestal and head), the
command timeout of its velocity mode, and the few numbers of a robot that is built from its own model
rather than from a URDF (Baxter's link inertials in its DH frames). Every consumer outside ``robots/``
reads these numbers from here (:func:`robot`), never from a robot's data module.

Example:
    >>> from baxter_redundancy.robots import description
    >>> baxter = description.robot("baxter")
    >>> baxter.arms, baxter.command_timeout, tuple(s.name for s in baxter.body[:2])
    (('left', 'right'), 0.2, ('torso', 'upper_torso'))
    >>> description.robot("panda").body
    ()
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import as_real

__all__ = ["DEFAULT_COMMAND_TIMEOUT", "DEFAULT_TIMEOUT_SOURCE", "BodyShape", "RobotDescription", "robot"]

#: s: the command timeout of a robot whose description gives none (every URDF arm): Baxter's rule
#: (a joint-velocity command not renewed within 0.2 s stops the arm, thesis §1.3; the default of Rethink's
#: SDK, ``baxter_interface.Limb.exit_control_mode(timeout=0.2)``), a conservative 5 Hz floor for any arm.
DEFAULT_COMMAND_TIMEOUT = 0.2
DEFAULT_TIMEOUT_SOURCE = (
    "default: the description gives no command timeout (Baxter's 0.2 s rule, thesis §1.3)"
)

_KINDS = {"box": 3, "sphere": 1}


@dataclass(frozen=True)
class BodyShape:
    """One fixed shape of a robot's body, in the body frame {B} of its arms (m).

    Attributes:
        name: the shape's name (unique within the robot).
        kind: ``"box"`` (axis-aligned in {B}) or ``"sphere"``.
        center: the centre in {B} (m), 3 numbers.
        size: a box's half extents (3 numbers, m) or a sphere's radius (1 number, m).
        source: where the numbers come from.
        exclude: the arm's capsule names never checked against this shape (they overlap it at every
            posture: a link that turns under it, as Sawyer's ``l1`` under its head).
    """

    name: str
    kind: str
    center: tuple[float, float, float]
    size: tuple[float, ...]
    source: str = ""
    exclude: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(f"body shape {self.name!r}: kind must be 'box' or 'sphere', got {self.kind!r}")
        try:  # real numbers only (no strings, booleans or complex values), as 1-D sequences
            c, z = as_real(self.center, "center"), as_real(self.size, "size")
            if c.ndim != 1 or z.ndim != 1:
                raise InputError("not a sequence")
        except InputError:
            raise InputError(
                f"body shape {self.name!r}: a centre of 3 and {_KINDS[self.kind]} size number(s), "
                f"got center={self.center!r}, size={self.size!r}"[:300]
            ) from None
        center = tuple(float(v) for v in c)
        size = tuple(float(v) for v in z)
        if len(center) != 3 or len(size) != _KINDS[self.kind] or not all(map(math.isfinite, center)):
            raise InputError(
                f"body shape {self.name!r}: a centre of 3 and {_KINDS[self.kind]} size number(s)"
            )
        if not all(math.isfinite(v) and v > 0 for v in size):
            raise InputError(f"body shape {self.name!r}: sizes must be finite and > 0, got {size}")
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "exclude", tuple(str(n) for n in self.exclude))


@dataclass(frozen=True)
class RobotDescription:
    """What a robot adds to its arms' descriptions.

    Attributes:
        name: the robot (the :attr:`Arm.robot` of its arms).
        arms: its arms' names (``Arm.name``), e.g. ``("left", "right")``.
        body: its fixed body shapes in {B}, in a fixed order (empty: none is described).
        command_timeout: the velocity mode's rule (s): a joint-velocity command not renewed within it
            stops the arm; None when the robot's description gives none.
        timeout_source: where the command timeout comes from.
        poses: named configurations (rad) shared by its arms.
        mount_in_base: the arm's mount on the body (where it is drawn from), in the arm's base
            frame {0} (m); None: the base frame's origin.
        link_inertials, link_in_dh, joint_damping: the dynamics of an arm built from its own
            kinematic model rather than a URDF (Baxter's): URDF link name -> (mass (kg), centre of
            mass (3,) (m), inertia (ixx, ixy, ixz, iyy, iyz, izz) (kg m^2)); URDF link name ->
            (DH frame index, gamma (rad), z (m)); joint damping (N m s/rad), (n,).
        capsule_radius: link capsule name -> radius (m), for such an arm's collision model.
        source: where the description comes from.
    """

    name: str
    arms: tuple[str, ...]
    body: tuple[BodyShape, ...] = ()
    command_timeout: float | None = None
    timeout_source: str = ""
    poses: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    mount_in_base: tuple[float, float, float] | None = None
    link_inertials: Mapping[str, Any] = field(default_factory=dict)
    link_in_dh: Mapping[str, tuple[int, float, float]] = field(default_factory=dict)
    joint_damping: Any = None
    capsule_radius: Mapping[str, float] = field(default_factory=dict)
    source: str = ""

    @property
    def body_names(self) -> tuple[str, ...]:
        """The body shapes' names, in order."""
        return tuple(s.name for s in self.body)

    @property
    def timeout(self) -> tuple[float, str]:
        """The velocity mode's command timeout (s) and its source: :attr:`command_timeout`, or
        :data:`DEFAULT_COMMAND_TIMEOUT` when the description gives none."""
        if self.command_timeout is None:
            return DEFAULT_COMMAND_TIMEOUT, DEFAULT_TIMEOUT_SOURCE
        return float(self.command_timeout), self.timeout_source


def robot(name: str) -> RobotDescription:
    """The description of built-in robot ``name``; any other robot (a URDF arm) has an empty one.

    Args:
        name: the robot, as in :attr:`Arm.robot` (``"baxter"``, ``"sawyer"``, ``"panda"``, ...).

    Raises:
        InputError: ``name`` is not a string.
    """
    if not isinstance(name, str):
        raise InputError(f"a robot name must be a string, got {name!r}"[:200])
    if name == "baxter":
        from baxter_redundancy.robots import baxter

        return baxter.ROBOT
    if name == "sawyer":
        from baxter_redundancy.robots import sawyer

        return sawyer.ROBOT
    return _plain(name)


_PLAIN: dict[str, RobotDescription] = {}


def _plain(name: str) -> RobotDescription:
    if name not in _PLAIN:
        _PLAIN[name] = RobotDescription(name=name, arms=(name,), source="no robot-level description")
    return _PLAIN[name]
