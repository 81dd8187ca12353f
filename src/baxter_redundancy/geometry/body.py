"""Baxter's own body as collision shapes in {B}: torso, upper torso, head, pedestal.

The numbers and how each was obtained are in :mod:`baxter_redundancy.robots.baxter_data`
(``BODY_BOXES``, ``BODY_SPHERES``): the head's two spheres are the URDF's collision primitives; the
torso's and the pedestal's boxes are the equivalent uniform boxes of the URDF inertias, placed by the
URDF's joint origins (its collision meshes are not shipped). The arms' links are
:func:`~baxter_redundancy.geometry.capsules.link_capsules` (the 7th, the hand, runs to the tool point, so
a mounted gripper is inside it).

Example:
    >>> from baxter_redundancy.geometry import BODY_NAMES, body_obstacles
    >>> BODY_NAMES
    ('torso', 'upper_torso', 'head_1', 'head_2', 'pedestal')
    >>> body_obstacles()[2].shape
    Sphere(center=[0.04, -0.04, 0.75], radius=0.22)
"""

from __future__ import annotations

from baxter_redundancy.geometry.scene import Obstacle
from baxter_redundancy.geometry.shapes import Box, Sphere
from baxter_redundancy.robots import baxter_data as _data

__all__ = ["BODY_NAMES", "body_obstacles"]

BODY_NAMES: tuple[str, ...] = ("torso", "upper_torso", "head_1", "head_2", "pedestal")


def body_obstacles() -> tuple[Obstacle, ...]:
    """Baxter's body shapes, fixed obstacles in {B}, in the order of :data:`BODY_NAMES`."""
    out = []
    for name in BODY_NAMES:
        if name in _data.BODY_BOXES:
            center, half = _data.BODY_BOXES[name]
            out.append(Obstacle(name, Box(center, half)))
        else:
            center, radius = _data.BODY_SPHERES[name]
            out.append(Obstacle(name, Sphere(center, radius)))
    return tuple(out)
