"""The Rethink Baxter: left and right arms built from :mod:`.data`, and the robot's description.

:data:`ROBOT` is Baxter's :class:`~baxter_redundancy.robots.description.RobotDescription`: its two arms,
its body shapes (torso, upper torso, head, pedestal), the velocity mode's command timeout, the named
poses, and the link inertials of the MuJoCo model; every number is in :mod:`.data` with its source.

Example:
    >>> import baxter_redundancy as br
    >>> arm = br.baxter.left_arm()
    >>> arm.joint_names[0], arm.tool
    ('left_s0', 'hand')
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import DHChain
from baxter_redundancy.kinematics.transforms import rot_z, translation
from baxter_redundancy.robots import capsules as _capsules
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.baxter import data
from baxter_redundancy.robots.description import BodyShape, RobotDescription

SIDES = ("left", "right")
TOOLS = tuple(data.TOOL_Z)
POSES = tuple(data.POSES)
SOURCE = {
    "description": "thesis DH table (Table 1.8) checked against baxter_description/urdf/baxter.urdf",
    "package": "baxter_common (Rethink Robotics)",
    "licence": "BSD-3-Clause",
}


def _body() -> tuple[BodyShape, ...]:
    out = []
    for name in data.BODY_NAMES:
        if name in data.BODY_BOXES:
            center, half = data.BODY_BOXES[name]
            out.append(BodyShape(name, "box", center, half, data.BODY_SOURCE[name]))
        else:
            center, radius = data.BODY_SPHERES[name]
            out.append(BodyShape(name, "sphere", center, (radius,), data.BODY_SOURCE[name]))
    return tuple(out)


#: Baxter as data: everything a consumer outside ``robots/`` needs besides the :class:`Arm` of each side.
ROBOT = RobotDescription(
    name="baxter",
    arms=SIDES,
    body=_body(),
    command_timeout=data.COMMAND_TIMEOUT,
    timeout_source="Baxter's motor controller, thesis §1.3",
    poses=data.POSES,
    # URDF joint <side>_s0: <side>_arm_mount -> o0 is S0_ORIGIN_XYZ, so the mount is at -S0_ORIGIN_XYZ in {0}
    mount_in_base=(-data.S0_ORIGIN_XYZ[0], -data.S0_ORIGIN_XYZ[1], -data.S0_ORIGIN_XYZ[2]),
    link_inertials=data.LINK_INERTIALS,
    link_in_dh=data.URDF_LINK_IN_DH,
    joint_damping=data.JOINT_DAMPING,
    capsule_radius=data.CAPSULE_RADIUS,
    source=SOURCE["description"],
)


def body_to_base(side: str):
    """T_body_base: torso -> <side>_arm_mount -> s0 joint origin (URDF)."""
    return (
        translation(data.ARM_MOUNT_XYZ[side])
        @ rot_z(data.ARM_MOUNT_YAW[side])
        @ translation(data.S0_ORIGIN_XYZ)
    )


def arm(side: str, tool: str = "hand", offset: ArrayLike | None = None) -> Arm:
    """A Baxter arm.

    Args:
        side: ``"left"`` or ``"right"``.
        tool: tool frame: ``"hand"`` (frame {7}, d7 = L6), ``"gripper"`` (baxter.urdf's
            endpoint), ``"null_gripper"`` or ``"electric_gripper"``.
        offset: an extra tool offset after the named tool: a 4x4 transform, or an
            (x, y, z) translation in metres.

    Raises:
        InputError: unknown side or tool, or a malformed offset.
    """
    if side not in SIDES:
        raise InputError(f"unknown arm {side!r}; expected 'left' or 'right'")
    if tool not in data.TOOL_Z:
        raise InputError(f"unknown tool {tool!r}; expected one of {', '.join(TOOLS)}")
    T_tool = translation((0.0, 0.0, data.TOOL_Z[tool]))
    name = tool
    if offset is not None:
        import numpy as np

        off = np.asarray(offset, dtype=float)
        if off.shape == (3,):
            off = translation(off)
        if off.shape != (4, 4) or not np.isfinite(off).all():
            raise InputError(
                f"tool offset must be (x, y, z) or a finite 4x4 transform, got shape {off.shape}"
            )
        T_tool = T_tool @ off
        name = f"{tool}+offset"
    chain = DHChain(
        joint_names=tuple(f"{side}_{j}" for j in data.JOINTS),
        alpha=data.DH_ALPHA,
        a=data.DH_A,
        d=data.DH_D,
        offset=data.DH_OFFSET,
        lower=data.LOWER,
        upper=data.UPPER,
        T_body_base=body_to_base(side),
        T_flange_tool=T_tool,
    )
    return Arm(
        name=side,
        chain=chain,
        velocity_limits=data.VELOCITY_LIMITS,
        torque_limits=data.TORQUE_LIMITS,
        tool=name,
        poses=data.POSES,
        robot="baxter",
        capsules=_capsules.baxter(),
        source=SOURCE,
    )


def left_arm(tool: str = "hand", offset: ArrayLike | None = None) -> Arm:
    """Baxter's left arm (see :func:`arm`)."""
    return arm("left", tool, offset)


def right_arm(tool: str = "hand", offset: ArrayLike | None = None) -> Arm:
    """Baxter's right arm (see :func:`arm`)."""
    return arm("right", tool, offset)
