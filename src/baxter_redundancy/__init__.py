"""baxter-redundancy: kinematic redundancy resolution of 7-DOF arms, Baxter built in.

Example:
    >>> import baxter_redundancy as br
    >>> arm = br.baxter.left_arm()
    >>> J = arm.jacobian(arm.pose("neutral"))
    >>> J.shape
    (6, 7)
    >>> round(br.manipulability(J), 6) > 0
    True
"""

from importlib.metadata import PackageNotFoundError, version

from baxter_redundancy import errors
from baxter_redundancy.errors import (
    BaxterRedundancyError,
    ConfigError,
    InputError,
    JointLimitError,
    SingularityError,
)
from baxter_redundancy.kinematics import (
    DHChain,
    ball_volume,
    condition_number,
    ellipsoid_axes,
    ellipsoid_volume,
    manipulability,
    min_singular_value,
    singular_values,
)
from baxter_redundancy.robots import Arm, KinematicState, baxter

try:
    __version__ = version("baxter-redundancy")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

__all__ = [
    "Arm",
    "BaxterRedundancyError",
    "ConfigError",
    "DHChain",
    "InputError",
    "JointLimitError",
    "KinematicState",
    "SingularityError",
    "__version__",
    "ball_volume",
    "baxter",
    "condition_number",
    "ellipsoid_axes",
    "ellipsoid_volume",
    "errors",
    "manipulability",
    "min_singular_value",
    "singular_values",
]
