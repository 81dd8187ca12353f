"""geometry layer: the arm's links as capsules, distances to obstacles, taught postures.

Sits on top of ``robots/`` and ``kinematics/`` (it calls :meth:`Arm.frames`) and
below ``control/`` (which may use the distance gradient as a null-space objective).
"""

from baxter_redundancy.geometry.capsules import (
    CAPSULE_NAMES,
    Capsules,
    MinDistance,
    link_capsules,
    min_sphere_distance,
    segment_point_distance,
    sphere_distance,
    sphere_distance_gradient,
)
from baxter_redundancy.geometry.scenarios import Scenario, obstacle_scenarios
from baxter_redundancy.geometry.teach import TeachResult, pose_error, teach_posture

__all__ = [
    "CAPSULE_NAMES",
    "Capsules",
    "MinDistance",
    "Scenario",
    "TeachResult",
    "link_capsules",
    "min_sphere_distance",
    "obstacle_scenarios",
    "pose_error",
    "segment_point_distance",
    "sphere_distance",
    "sphere_distance_gradient",
    "teach_posture",
]
