"""The obstacle-avoidance scenarios of the thesis (Figures 3.2 and 3.3), as data.

The thesis (chapter IV §2) moves the left arm from [-pi/4, -pi/4, 0, pi/2, 0,
-pi/4, 0] along the Y axis and along the Z axis of the body frame with a black ball
in the way; it gives no numbers for the ball. These are ours, chosen so that

* the straight line of the hand (frame {7}) stays reachable and far from the ball
  (the end-effector itself never touches it: only the arm's links do);
* plain pseudo-inverse control (k1 = 0, qdot = J+ (rdot* - H1 (r - r*))) drives a link
  into the ball (minimum signed distance < 0, see tests/test_geometry.py);
* :func:`~baxter_redundancy.geometry.teach.teach_posture` at the first configuration of
  contact, with ``teach_clearance``, finds a clear theta_r, and the controlled run
  qdot = J+ rdot_M + k1 (I - J+ J) xi with xi = -(q - theta_r) (4.2), H2 = I, stays clear.

Measured with a 100 Hz Euler loop, H1 = 5 /s, position and orientation held (the
test does the same); the start distance is 0.082 m (body_y) and 0.062 m (body_z), the
hand line passes 0.46 m and 0.71 m from the center:

* body_y: the forearm hits first, at t = 2.35 s; minimum distance -0.056 m with k1 = 0,
  +0.071 m with k1 = 1 (path error 0.22 mm);
* body_z: the upper arm (at the elbow) hits first, at t = 1.94 s; minimum distance
  -0.053 m with k1 = 0, +0.060 m with k1 = 1 (path error 0.18 mm).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.robots.description import robot as _robot

__all__ = ["Scenario", "obstacle_scenarios"]

THESIS_START = _robot("baxter").poses["thesis_start"]  # the one copy: robots/baxter/data.py


@dataclass(frozen=True)
class Scenario:
    """A straight-line motion of the tool with a sphere obstacle in the way of the links.

    Attributes:
        name: scenario key, e.g. ``"body_y"``.
        axis: ``"x"``, ``"y"`` or ``"z"``: the axis of ``frame`` the tool moves along.
        sign: +1 or -1: the direction along ``axis``.
        frame: ``"body"`` ({B}) or ``"base"`` ({0}): the frame of ``axis`` and ``center``.
        speed: tool speed along the line (m/s).
        duration: length of the motion (s).
        center: sphere center (m) in ``frame``, (3,).
        radius: sphere radius (m).
        side: ``"left"`` or ``"right"`` arm.
        tool: tool frame name (``"hand"``: frame {7}).
        start: start configuration (rad), (7,).
        teach_clearance: clearance (m) to ask :func:`teach_posture` for at the hit pose.
        k1: a null-space gain (1/s) with H2 = I that keeps the controlled run clear.
        description: one line for figure titles and reports.
    """

    name: str
    axis: Literal["x", "y", "z"]
    sign: float
    frame: Literal["body", "base"]
    speed: float
    duration: float
    center: tuple[float, float, float]
    radius: float
    side: str = "left"
    tool: str = "hand"
    start: tuple[float, ...] = THESIS_START
    teach_clearance: float = 0.12
    k1: float = 1.0
    description: str = field(default="", compare=False)

    @property
    def direction(self) -> NDArray[np.float64]:
        """Unit direction of the tool motion in ``frame``, (3,)."""
        u = np.zeros(3)
        u["xyz".index(self.axis)] = self.sign
        return u

    @property
    def center_array(self) -> NDArray[np.float64]:
        """Sphere center as an array (m), (3,)."""
        return np.array(self.center, dtype=np.float64)

    @property
    def start_array(self) -> NDArray[np.float64]:
        """Start configuration as an array (rad), (7,)."""
        return np.array(self.start, dtype=np.float64)


def obstacle_scenarios() -> dict[str, Scenario]:
    """The two obstacle scenarios of the thesis, Figures 3.2 (body Y) and 3.3 (body Z).

    Returns:
        ``{"body_y": ..., "body_z": ...}``. Left arm, hand frame, thesis start pose,
        0.05 m/s for 4 s (0.2 m of straight line).

    Example:
        >>> s = obstacle_scenarios()["body_y"]
        >>> s.axis, s.frame, s.speed * s.duration, s.radius
        ('y', 'body', 0.2, 0.05)
    """
    return {
        # The hand moves outward (+Y of {B}) from (0.927, 0.259, 0.337) to (0.927, 0.459,
        # 0.337); the forearm, elbow end, swings outward into a ball beside it. The taught
        # posture rolls the elbow inward and down, about the shoulder-wrist axis.
        "body_y": Scenario(
            name="body_y",
            axis="y",
            sign=1.0,
            frame="body",
            speed=0.05,
            duration=4.0,
            center=(0.50, 0.45, 0.52),
            radius=0.05,
            description="left arm along +Y of the body frame, ball beside the forearm (Figure 3.2)",
        ),
        # The hand moves up (+Z of {B}) from z = 0.337 to 0.537; the elbow rises and moves
        # back into a ball above and behind it. The taught posture swings the elbow sideways.
        "body_z": Scenario(
            name="body_z",
            axis="z",
            sign=1.0,
            frame="body",
            speed=0.05,
            duration=4.0,
            center=(0.25, 0.26, 0.76),
            radius=0.05,
            description="left arm along +Z of the body frame, ball above the elbow (Figure 3.3)",
        ),
    }
