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

from baxter_redundancy import errors
from baxter_redundancy._version import __version__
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

# The upper layers load on first use (``br.sim``, ``br.loop``, ``br.control``, ...), so that
# ``import baxter_redundancy`` stays fast.
_LAZY = ("analysis", "control", "experiments", "geometry", "loop", "plots", "sim")


def __getattr__(name: str) -> object:
    if name in _LAZY:
        import importlib

        return importlib.import_module(f"baxter_redundancy.{name}")
    raise AttributeError(f"module 'baxter_redundancy' has no attribute {name!r}")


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
    "analysis",
    "ball_volume",
    "baxter",
    "condition_number",
    "control",
    "ellipsoid_axes",
    "ellipsoid_volume",
    "errors",
    "experiments",
    "geometry",
    "loop",
    "manipulability",
    "min_singular_value",
    "plots",
    "sim",
    "singular_values",
]
