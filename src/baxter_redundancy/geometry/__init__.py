"""geometry layer: shapes and scenes, Baxter's body, the arms' links as capsules, signed distances with
closest points and Jacobians, taught postures.

Its place in the layers (README, "Developing"; the import-linter contract in
``pyproject.toml``): above ``robots/`` and ``kinematics/`` (it calls :meth:`Arm.frames`), below
``control/`` (which may use the distance gradient as a null-space objective), ``analysis/``
and everything above them.

* :mod:`.shapes`: :class:`Sphere`, :class:`Capsule`, oriented :class:`Box` (validated).
* :mod:`.scene`: :class:`Obstacle` (fixed, constant velocity or waypoints) and :class:`Scene`
  (``scene.at(t)``; from Python or TOML ``[[obstacle]]`` tables, :class:`ObstacleTable`).
* :mod:`.body`: Baxter's torso, upper torso, head and pedestal (:func:`body_obstacles`).
* :mod:`.distance`: signed capsule-capsule / -sphere / -box distances with closest points (numba).
* :mod:`.proximity`: :class:`ProximityModel`: every near pair of an arm (scene, body, own links, the
  other arm) with d, closest points, normal, ``grad = dd/dq`` and ``ddt``, in one compiled call.
* :mod:`.capsules`: the links as the arm's K capsules (its model,
  :func:`baxter_redundancy.robots.capsules.model_of`: Baxter's 7 from the URDF collision radii, the
  other built-in arms' fitted to their collision meshes), signed link-sphere distances (negative =
  penetration) and their analytic gradients.
* :mod:`.teach`: :func:`teach_posture`, theta_r for (4.1)-(4.2) by self-motion at a
  fixed tool pose.
* :mod:`.scenarios`: the obstacle scenarios of thesis Figures 3.2 and 3.3.

Example (an arm whose elbow touches a ball; teach a posture 8 cm clear of it):
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.geometry import link_capsules, min_sphere_distance, teach_posture
    >>> arm = br.baxter.left_arm()
    >>> q = arm.pose("thesis_start")
    >>> ball = link_capsules(arm, q, frame="body").b[3] + [0.0, 0.05, 0.05]  # beside the elbow
    >>> bool(min_sphere_distance(arm, q, ball, 0.05, frame="body").distance < 0)
    True
    >>> res = teach_posture(arm, q, ball, 0.05, clearance=0.08, frame="body")
    >>> res.success, bool(min_sphere_distance(arm, res.theta_r, ball, 0.05, frame="body").distance >= 0.08)
    (True, True)
    >>> bool(np.allclose(arm.fk(res.theta_r), arm.fk(q), atol=1e-9))  # the hand has not moved
    True
"""

from baxter_redundancy.geometry.body import BODY_NAMES, body_obstacles
from baxter_redundancy.geometry.capsules import (
    CAPSULE_NAMES,
    Capsules,
    MinDistance,
    link_capsules,
    min_sphere_distance,
    segment_point_distance,
    soft_min_sphere_distance,
    sphere_distance,
    sphere_distance_gradient,
)
from baxter_redundancy.geometry.distance import (
    PairDistance,
    capsule_box,
    capsule_capsule,
    capsule_sphere,
    shape_distance,
)
from baxter_redundancy.geometry.proximity import (
    EXCLUDED_OWN_PAIRS,
    KIND_BODY,
    KIND_NAMES,
    KIND_OBSTACLE,
    KIND_OTHER_ARM,
    KIND_SELF,
    OWN_PAIRS,
    Proximity,
    ProximityModel,
)
from baxter_redundancy.geometry.scenarios import Scenario, obstacle_scenarios
from baxter_redundancy.geometry.scene import Obstacle, ObstacleTable, Scene, SceneState
from baxter_redundancy.geometry.shapes import Box, Capsule, Shape, Sphere
from baxter_redundancy.geometry.teach import TeachResult, teach_posture

__all__ = [
    "BODY_NAMES",
    "CAPSULE_NAMES",
    "EXCLUDED_OWN_PAIRS",
    "KIND_BODY",
    "KIND_NAMES",
    "KIND_OBSTACLE",
    "KIND_OTHER_ARM",
    "KIND_SELF",
    "OWN_PAIRS",
    "Box",
    "Capsule",
    "Capsules",
    "MinDistance",
    "Obstacle",
    "ObstacleTable",
    "PairDistance",
    "Proximity",
    "ProximityModel",
    "Scenario",
    "Scene",
    "SceneState",
    "Shape",
    "Sphere",
    "TeachResult",
    "body_obstacles",
    "capsule_box",
    "capsule_capsule",
    "capsule_sphere",
    "link_capsules",
    "min_sphere_distance",
    "obstacle_scenarios",
    "segment_point_distance",
    "shape_distance",
    "soft_min_sphere_distance",
    "sphere_distance",
    "sphere_distance_gradient",
    "teach_posture",
]
