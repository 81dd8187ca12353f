"""geometry layer: the arm's links as capsules, distances to obstacles, taught postures.

Its place in the layers (README, "Developing"; the import-linter contract in
``pyproject.toml``): above ``robots/`` and ``kinematics/`` (it calls :meth:`Arm.frames`), below
``control/`` (which may use the distance gradient as a null-space objective), ``analysis/``
and everything above them.

* :mod:`.capsules`: the links as 7 capsules (URDF collision radii), signed
  link-sphere distances (negative = penetration) and their analytic gradients.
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
from baxter_redundancy.geometry.scenarios import Scenario, obstacle_scenarios
from baxter_redundancy.geometry.teach import TeachResult, teach_posture

__all__ = [
    "CAPSULE_NAMES",
    "Capsules",
    "MinDistance",
    "Scenario",
    "TeachResult",
    "link_capsules",
    "min_sphere_distance",
    "obstacle_scenarios",
    "segment_point_distance",
    "soft_min_sphere_distance",
    "sphere_distance",
    "sphere_distance_gradient",
    "teach_posture",
]
