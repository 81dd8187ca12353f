"""The built-in arms besides Baxter, each from its real description file (shipped in ``robots/data/``).

Every arm here is read by :mod:`.urdf` from the URDF text in the package (no meshes); each folder's
``SOURCE.md`` names where the file came from, its version, checksum and licence. Numbers that are not
in the URDF carry their source here.

Example:
    >>> import baxter_redundancy as br
    >>> arm = br.robots.load("panda")
    >>> arm.n, arm.tool, arm.joint_names[0]
    (7, 'tcp', 'panda_joint1')
    >>> sorted(br.robots.ROBOTS)
    ['baxter', 'iiwa14', 'panda', 'sawyer', 'xarm7']
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.transforms import translation
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.capsules import CapsuleModel

__all__ = ["ROBOTS", "Description", "from_description", "load", "urdf_path", "urdf_text"]

PI = math.pi


@dataclass(frozen=True)
class Description:
    """One built-in arm: its URDF in ``robots/data/<folder>/``, the chain's links and the facts beside it.

    Attributes:
        folder, file: where the URDF text is (package data).
        base_link: the chain's base (frame {0}).
        tools: tool name -> tip link; the first is the default.
        poses: named configurations (rad), each with its source in the comment where it is defined.
        licence, source: for :attr:`Arm.source`.
        torque_limits: replaces the URDF's efforts where it gives none (N m), with its source.
    """

    folder: str
    file: str
    base_link: str
    tools: Mapping[str, str]
    poses: Mapping[str, tuple[float, ...]]
    licence: str
    source: str
    torque_limits: tuple[float, ...] | None = None
    notes: Mapping[str, str] = field(default_factory=dict)


ROBOTS: dict[str, Description | None] = {
    "baxter": None,  # robots/baxter.py (the thesis's DH model): load("baxter", side=...)
    "panda": Description(
        folder="panda",
        file="panda.urdf",
        base_link="panda_link0",
        tools={"tcp": "panda_hand_tcp", "hand": "panda_hand", "flange": "panda_link8"},
        poses={
            # Franka's "ready" pose: franka_ros franka_example_controllers move_to_start goal
            # (0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4); the same as panda.srdf's "default" group state.
            "ready": (0.0, -PI / 4, 0.0, -3 * PI / 4, 0.0, PI / 2, PI / 4),
        },
        licence="Apache-2.0",
        source="example-robot-data 6.0.0 (PyPI), panda_description/urdf/panda.urdf; upstream franka_ros",
    ),
    "iiwa14": Description(
        folder="iiwa14",
        file="lbr_iiwa_14_r820.urdf",
        base_link="base_link",
        tools={"tool0": "tool0", "flange": "link_7"},
        poses={
            "zeros": (0.0,) * 7,  # the upright "candle" (a singular configuration)
            # roboticstoolbox-python models/URDF/LBR.py, qr ("vertical READY configuration")
            "ready": (0.0, -0.3, 0.0, -1.9, 0.0, 1.5, PI / 4),
        },
        licence="Apache-2.0 (kuka_experimental); rtb-data is MIT",
        source="rtb-data 2.0.0 (PyPI), xacro/kuka_description/kuka_lbr_iiwa/urdf/lbr_iiwa_14_r820.urdf",
        # The URDF gives effort="0". KUKA's LBR iiwa 14 R820 data sheet: maximum torques (N m).
        torque_limits=(320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0),
    ),
    "xarm7": Description(
        folder="xarm7",
        file="xarm7.urdf",
        base_link="link_base",
        # The file's link_eef is commented out with an unexpanded ${prefix}: the chain ends at link7.
        tools={"flange": "link7"},
        poses={
            # xarm7.srdf group states
            "home": (0.0,) * 7,
            "hold-up": (0.0, 0.0, 0.0, 0.0, 0.0, -1.5708, 0.0),
            # Chosen here as the default start (sim.robot.start_pose: the named pose of the largest w), as
            # "hold-up" is 2.6 mm from its own links (link5 to link2) and nearly singular (w 0.0075): the
            # elbow-up posture (0, -20, 0, 70, 0, 90, 0) deg, the tool pointing straight down at
            # (0.368, 0, 0.541) m. Found on a 0.05 rad grid of (j2, j4, j6) (the other joints 0, the tool
            # down, >= 0.15 m high, >= 0.3 rad inside every limit): the most own-link clearance besides
            # link2-base (7.47 cm, link5-link3), then the largest w, rounded to whole degrees with j2 at
            # -20 deg. Link2-base is 4.8 cm apart there; it is at most 5.03 cm apart at any j2 (the QP's
            # default d_s is 5 cm), so tools/fit_capsules.py's START_MARGIN rule excludes it from
            # self-collision. w 0.0652, sigma_min 0.177, >= 1.41 rad inside every limit.
            "ready": tuple(math.radians(v) for v in (0.0, -20.0, 0.0, 70.0, 0.0, 90.0, 0.0)),
        },
        licence="BSD-3-Clause (xarm_ros2); example-robot-data is BSD-2-Clause",
        source="example-robot-data 6.0.0 (PyPI), xarm_description/urdf/xarm7.urdf; upstream xarm_ros2",
    ),
    "sawyer": Description(
        folder="sawyer",
        file="sawyer.urdf",
        base_link="base",
        tools={"hand": "right_hand", "flange": "right_l6"},
        poses={  # sawyer_description/params/named_poses.yaml
            "neutral": (0.00, -1.18, 0.00, 2.18, 0.00, 0.57, 3.3161),
            "shipping": (0.00, -1.57, 0.00, 2.79, 0.00, -2.79, 3.3161),
        },
        licence="Apache-2.0",
        source="RethinkRobotics/sawyer_robot d1ef3d0, sawyer_description/urdf/sawyer_base.urdf.xacro "
        "expanded by xacro 2.2.0",
    ),
}


def urdf_path(name: str) -> Path:
    """The shipped URDF file of built-in arm ``name`` (a path inside the installed package)."""
    d = _description(name)
    return Path(str(resources.files("baxter_redundancy.robots").joinpath("data", d.folder, d.file)))


def urdf_text(name: str) -> str:
    """The shipped URDF text of built-in arm ``name``."""
    d = _description(name)
    return resources.files("baxter_redundancy.robots").joinpath("data", d.folder, d.file).read_text("utf-8")


def _description(name: str) -> Description:
    d = ROBOTS.get(name)
    if d is None:
        known = ", ".join(ROBOTS)
        if name == "baxter":
            raise InputError(
                "Baxter is not read from a URDF: use load('baxter', side=...) or br.baxter.arm()"
            )
        raise InputError(f"unknown robot {name!r}; built in: {known}")
    return d


@lru_cache(maxsize=32)
def _arm(name: str, tool: str) -> Arm:
    from baxter_redundancy.robots import capsules as _capsules
    from baxter_redundancy.robots import urdf as _urdf  # on first use: keeps `import baxter_redundancy` light

    d = _description(name)
    if tool not in d.tools:
        raise InputError(f"unknown tool {tool!r} for {name}; expected one of {', '.join(d.tools)}")
    arm = _urdf.arm_from_urdf(
        Path(d.file),
        d.base_link,
        d.tools[tool],
        name=name,
        text=urdf_text(name),
        poses=d.poses,
        robot=name,
        tool_name=tool,
        source={
            "package_data": f"baxter_redundancy/robots/data/{d.folder}/{d.file}",
            "licence": d.licence,
            "source": d.source,
        },
        torque_limits=d.torque_limits,
    )
    # the collision capsules fitted to the links' collision geometry (robots/data/<folder>/capsules.json)
    return arm.with_capsules(_capsules.builtin(d.folder))


def load(name: str, tool: str | None = None, offset: ArrayLike | None = None, side: str = "left") -> Arm:
    """A built-in arm by name: ``"baxter"`` (``side`` left or right), ``"panda"``, ``"iiwa14"``,
    ``"xarm7"`` or ``"sawyer"``.

    Args:
        name: the robot.
        tool: a tool frame of that arm (None: its default, the first in its description's ``tools``).
        offset: an extra tool offset after the named tool: a 4x4 transform or an (x, y, z) translation (m).
        side: Baxter's arm (ignored for one-arm robots).

    Raises:
        InputError: unknown robot, tool or side, or a malformed offset.
    """
    if not isinstance(name, str) or name not in ROBOTS:
        raise InputError(f"unknown robot {name!r}; built in: {', '.join(ROBOTS)}")
    if name == "baxter":
        from baxter_redundancy.robots import baxter

        return baxter.arm(side, tool or "hand", offset)
    d = _description(name)
    tool = tool or next(iter(d.tools))
    arm = _arm(name, tool)
    if offset is None:
        return arm
    off = np.asarray(offset, dtype=float)
    if off.shape == (3,):
        off = translation(off)
    if off.shape != (4, 4) or not np.isfinite(off).all():
        raise InputError(f"tool offset must be (x, y, z) or a finite 4x4 transform, got shape {off.shape}")
    return arm.with_tool(arm.T_flange_tool @ off, tool=f"{tool}+offset")


def from_description(description: Mapping[str, Any]) -> Arm:
    """The arm of :meth:`Arm.describe`: a built-in arm by name, or a URDF arm from its file again.

    The tool transform is the described one (so an offset or custom tool comes back too); the
    chain, limits and poses come from the robot's description (built-in) or the URDF file.

    Raises:
        InputError: not a description, an unknown robot, or a URDF file that is gone.
    """
    try:
        robot = str(description["robot"])
        name = str(description["name"])
        tool = str(description["tool"])
        T = np.array(description["T_flange_tool"], dtype=np.float64)
        source = dict(description.get("source", {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"not an arm description ({exc}): {description!r}"[:200]) from None
    if robot == "baxter":
        from baxter_redundancy.robots import baxter

        arm = baxter.arm(name)
    elif robot in ROBOTS:
        tools = _description(robot).tools
        arm = _arm(robot, next((t for t in tools if tool.startswith(t)), next(iter(tools))))
    else:
        from baxter_redundancy.robots import urdf as _urdf

        if "path" not in source:
            raise InputError(
                f"the description of arm {name!r} ({robot}) names no URDF file to rebuild it from"
            )
        arm = _urdf.arm_from_urdf(
            Path(source["path"]), source["base_link"], source["tip_link"], name=name, robot=robot
        )
        recorded = source.get("chain_sha256")
        if recorded is not None and recorded != _urdf.chain_digest(arm.chain):
            raise InputError(
                f"the URDF file {source['path']} changed since arm {name!r} was described: its chain "
                f"from {source['base_link']} to {source['tip_link']} is not the recorded one"
            )
    if "capsules" in description:  # the recorded collision model (None: the run's arm had none)
        caps = description["capsules"]
        model = None if caps is None else CapsuleModel.from_dict(caps)
        current = None if arm.capsules is None else arm.capsules.describe()
        if (None if model is None else model.describe()) != current:
            arm = arm.with_capsules(model)
    if arm.tool == tool and np.array_equal(arm.T_flange_tool, T):
        return arm
    return arm.with_tool(T, tool=tool)
