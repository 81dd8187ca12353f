"""The Rethink Baxter: left and right arms built from :mod:`.baxter_data`.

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
from baxter_redundancy.robots import baxter_data as data
from baxter_redundancy.robots import capsules as _capsules
from baxter_redundancy.robots.arm import Arm

SIDES = ("left", "right")
TOOLS = tuple(data.TOOL_Z)
POSES = tuple(data.POSES)
SOURCE = {
    "description": "thesis DH table (Table 1.8) checked against baxter_description/urdf/baxter.urdf",
    "package": "baxter_common (Rethink Robotics)",
    "licence": "BSD-3-Clause",
}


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
