"""A robot's own body as collision shapes in {B}: Baxter's torso, upper torso, head and pedestal, Sawyer's
pedestal, controller box, feet and head.

The shapes are the robot's description (:attr:`RobotDescription.body
<baxter_redundancy.robots.description.RobotDescription.body>`), each with its source: Baxter's in
:mod:`baxter_redundancy.robots.baxter.data` (``BODY_BOXES``, ``BODY_SPHERES``: the head's two spheres
are the URDF's collision primitives; the torso's and the pedestal's boxes are the equivalent uniform
boxes of the URDF inertias, placed by the URDF's joint origins, as its collision meshes are not
shipped), Sawyer's from its URDF's collision primitives (:mod:`baxter_redundancy.robots.sawyer`). The
arms' links are :func:`~baxter_redundancy.geometry.capsules.link_capsules` (Baxter's 7th, the hand,
runs to the tool point, so a mounted gripper is inside it).

Example:
    >>> from baxter_redundancy.geometry import BODY_NAMES, body_obstacles
    >>> BODY_NAMES
    ('torso', 'upper_torso', 'head_1', 'head_2', 'pedestal')
    >>> body_obstacles()[2].shape
    Sphere(center=[0.04, -0.04, 0.75], radius=0.22)
    >>> tuple(o.name for o in body_obstacles("sawyer"))
    ('pedestal', 'controller_box', 'pedestal_feet', 'head')
    >>> body_obstacles("panda")
    ()
"""

from __future__ import annotations

from baxter_redundancy.geometry.scene import Obstacle
from baxter_redundancy.geometry.shapes import Box, Sphere
from baxter_redundancy.robots.description import BodyShape
from baxter_redundancy.robots.description import robot as _robot

__all__ = ["BODY_NAMES", "body_exclusions", "body_obstacles"]

#: Baxter's body shapes, in order (the default robot of :func:`body_obstacles`).
BODY_NAMES: tuple[str, ...] = _robot("baxter").body_names


def _obstacle(s: BodyShape) -> Obstacle:
    if s.kind == "box":
        return Obstacle(s.name, Box(s.center, s.size))
    return Obstacle(s.name, Sphere(s.center, s.size[0]))


def body_obstacles(robot: str = "baxter") -> tuple[Obstacle, ...]:
    """A robot's body shapes, fixed obstacles in {B}, in its description's order.

    Args:
        robot: the robot (:attr:`Arm.robot <baxter_redundancy.robots.Arm.robot>`); one whose
            description has no body (every URDF arm but Sawyer) gives ``()``.

    Raises:
        InputError: ``robot`` is not a string.
    """
    return tuple(_obstacle(s) for s in _robot(robot).body)


def body_exclusions(robot: str = "baxter") -> tuple[tuple[str, ...], ...]:
    """Per body shape of :func:`body_obstacles` (same order): the arm's capsule names never checked against it.

    A capsule that overlaps a body shape at every posture (Sawyer's ``l1`` and ``l1_2`` under its head)
    is excluded, as adjacent links are from self-collision; Baxter's body excludes none.
    """
    return tuple(s.exclude for s in _robot(robot).body)
