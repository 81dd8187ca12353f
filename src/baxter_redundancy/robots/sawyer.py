"""The Rethink Robotics Sawyer, from its URDF (see ``robots/data/sawyer/SOURCE.md``), and its body.

:data:`ROBOT` is Sawyer's :class:`~baxter_redundancy.robots.description.RobotDescription`: one arm and
the body shapes of the URDF's collision primitives in the arm's base frame {B} = {0} (the URDF ``base``
link): the pedestal, the controller box, the pedestal's feet and the head. Each is the primitive of the
``<collision>`` of its link (``sawyer.urdf``), placed by the joint origins from ``base``:

* ``pedestal``: the link ``pedestal`` (joint ``pedestal_fixed``: at ``base``) has a cylinder of radius 0.18,
  length 0.62, axis z, at (-0.02, 0, -0.29). The body shapes are boxes and spheres, so it is its bounding
  box (half extents 0.18, 0.18, 0.31): the same flat top (z = 0.02) and sides, the corners 0.075 m
  further out than the round surface (a keep-out volume that contains the cylinder).
* ``controller_box``: ``controller_box`` (``controller_box_fixed``: at ``base``), box 0.22 x 0.4 x 0.53 at
  (-0.325, 0, -0.38): exactly.
* ``pedestal_feet``: ``pedestal_feet`` (``pedestal_feet_fixed``: at ``base``), box 0.77 x 0.7 x 0.31 at
  (-0.1225, 0, -0.758): exactly.
* ``head``: ``head`` hangs from ``right_l0`` (joint ``head_pan``, xyz 0 0 0.2965, axis z), which hangs
  from ``right_arm_base_link`` (``right_j0``, xyz 0 0 0.08, axis z; ``right_arm_mount`` at ``base``); its
  sphere, radius 0.18 at (0, 0, 0.08) in ``head``, lies on both joints' axes, so it is fixed in {B} at
  (0, 0, 0.08 + 0.2965 + 0.08) = (0, 0, 0.4565) whatever ``right_j0`` and ``head_pan``: exactly.

As for Baxter's body, the links checked against it are those some joint after the first moves (the
base and ``l0`` capsules stand on the pedestal and turn under the head). The head is not checked against
``l1`` and ``l1_2``, which overlap it at every posture (by 0.014 m and 0.088 m: only ``right_j0``, about
an axis through the sphere's centre, and ``right_j1``, about their own centres, move them), nor against
``l2``, whose capsule lies on the ``right_j2`` axis, so only ``right_j1`` moves it relative to the head,
and it stays within 0.048 m of the sphere's surface at every ``right_j1`` (from 0.048 m inside to 0.046 m
outside): checked, it would put the named ``neutral`` pose in contact (0.009 m), which the real robot is
not (the URDF sphere is coarser than the head).

Example:
    >>> import baxter_redundancy as br
    >>> arm = br.sawyer.arm()
    >>> arm.n, arm.tool, "neutral" in arm.poses
    (7, 'hand', True)
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from baxter_redundancy.robots import builtin as _builtin
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.description import BodyShape, RobotDescription

NAME = "sawyer"
_DESCRIPTION = _builtin.ROBOTS[NAME]
assert _DESCRIPTION is not None
TOOLS = tuple(_DESCRIPTION.tools)
POSES = tuple(_DESCRIPTION.poses)

_URDF = "sawyer.urdf <collision>"
#: Sawyer as data: its one arm and its body shapes (see the module docstring for each one's source).
ROBOT = RobotDescription(
    name=NAME,
    arms=(NAME,),
    body=(
        BodyShape(
            "pedestal",
            "box",
            (-0.02, 0.0, -0.29),
            (0.18, 0.18, 0.31),
            f"{_URDF} of pedestal: the bounding box of its cylinder r 0.18, length 0.62",
        ),
        BodyShape(
            "controller_box", "box", (-0.325, 0.0, -0.38), (0.11, 0.2, 0.265), f"{_URDF} of controller_box"
        ),
        BodyShape(
            "pedestal_feet", "box", (-0.1225, 0.0, -0.758), (0.385, 0.35, 0.155), f"{_URDF} of pedestal_feet"
        ),
        BodyShape(
            "head",
            "sphere",
            (0.0, 0.0, 0.08 + 0.2965 + 0.08),
            (0.18,),
            f"{_URDF} of head, via joints right_j0 and head_pan (on both axes)",
            exclude=("l1", "l1_2", "l2"),
        ),
    ),
    poses=_DESCRIPTION.poses,
    source=_DESCRIPTION.source,
)


def arm(tool: str = "hand", offset: ArrayLike | None = None) -> Arm:
    """The Rethink Robotics Sawyer arm with tool frame ``tool`` (one of :data:`TOOLS`) and an optional extra offset.

    Raises:
        InputError: unknown tool or a malformed offset.
    """
    return _builtin.load(NAME, tool, offset)
