"""Tool pose (6D) and tool position (3D) tasks, thesis (1.27), (4.3).

Example:
    >>> import numpy as np
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control.tasks import PoseTask
    >>> arm = br.baxter.left_arm()
    >>> q = arm.pose("thesis_start")
    >>> T = arm.fk(q)
    >>> task = PoseTask(kp=10.0, ko=10.0)
    >>> task.set_target(T[:3, 3] + [0.01, 0.0, 0.0], T[:3, :3])
    >>> np.round(task.velocity(arm, q), 6).tolist()
    [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.tasks.task import Task
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.kinematics.so3 import so3_log
from baxter_redundancy.robots.arm import Arm


def _gain(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ConfigError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    if not (np.isfinite(value) and value >= 0.0):
        raise ConfigError(f"{name} = {value!r} is out of range ([0.0, inf])")
    return float(value)


class PoseTask(Task):
    """The tool pose in {0}: rows [v; omega] (m = 6), error [p* - p; log(R* R^T)].

    Args:
        kp: position gain of H1 (1/s). ko: orientation gain of H1 (1/s).
    """

    m = 6
    name = "pose"

    def __init__(self, kp: float = 10.0, ko: float = 10.0) -> None:
        super().__init__()
        self.kp, self.ko = _gain("kp", kp), _gain("ko", ko)

    @property
    def gains(self) -> NDArray[np.float64]:
        return np.array([self.kp] * 3 + [self.ko] * 3)

    def error(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        T = arm.fk(q, check_limits=False)  # (..., 4, 4)
        Rd = self.reference[3:12].reshape(3, 3)
        R_err = Rd @ np.swapaxes(T[..., :3, :3], -1, -2)
        return np.concatenate([self.reference[:3] - T[..., :3, 3], so3_log(R_err)], axis=-1)

    def jacobian(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return arm.jacobian(q, check_limits=False)  # (..., 6, n)

    def feedforward(self) -> NDArray[np.float64]:
        return self.reference[12:18].copy()


class PositionTask(Task):
    """The tool position in {0} (m = 3), the orientation free; error p* - p.

    Args:
        kp: position gain of H1 (1/s).
    """

    m = 3
    name = "position"

    def __init__(self, kp: float = 10.0) -> None:
        super().__init__()
        self.kp = _gain("kp", kp)
        self.ko = 0.0

    @property
    def gains(self) -> NDArray[np.float64]:
        return np.full(3, self.kp)

    def error(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return self.reference[:3] - arm.fk(q, check_limits=False)[..., :3, 3]

    def jacobian(self, arm: Arm, q: ArrayLike) -> NDArray[np.float64]:
        return arm.jacobian(q, check_limits=False)[..., :3, :]  # (..., 3, n)

    def feedforward(self) -> NDArray[np.float64]:
        return self.reference[12:15].copy()
