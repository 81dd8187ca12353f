"""The controller's parameters as one typed object: each rule written once.

:class:`ControllerParams` is what :class:`~baxter_redundancy.control.controller.Controller` checks
its keywords with, and the ``[controller]`` table of an experiment file extends it
(:mod:`baxter_redundancy.experiments.config`), so a range, a unit or the stability rule
``kp * dt < 1`` has one definition. :data:`DT` is the rule of the control period (the
Controller's ``dt``, the config's ``[run].dt``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from baxter_redundancy.errors import InputError
from baxter_redundancy.robots.description import DEFAULT_COMMAND_TIMEOUT
from baxter_redundancy.robots.description import robot as _robot
from baxter_redundancy.validate import Choice, Error, Real, Vector, spec

MIN_DT = 1e-6  # s: the shortest control period accepted
# s: the shortest command timeout of the built-in robots' velocity modes (each 0.2 s: Baxter's, thesis §1.3,
# and the description default the others take); a backend still applies its own robot's timeout
COMMAND_TIMEOUT = min(_robot("baxter").timeout[0], _robot("sawyer").timeout[0], DEFAULT_COMMAND_TIMEOUT)
DT = Real(
    MIN_DT,
    COMMAND_TIMEOUT,
    open_hi=True,
    why_hi=f" (s): it must be below the velocity mode's {COMMAND_TIMEOUT:g} s command timeout (a command not renewed within it stops the arm)",
)
STABLE = "must be < 1 for a stable loop (H1 dt < 1, (4.3))"

# The recommended damper parameters, used by Controller, the [controller] table, the demo's
# reactive suite and the avoidance benchmarks alike (one set; issue 20).
INFLUENCE = 0.3  # m: d_i of the dampers and the proximity model's influence (NEO's value)
# m: d_s of the dampers (NEO's is 0.05). A margin, not the goal (success is d >= 0 in the same capsules):
# a damper keeps its pair at d_s or more, so it narrows every gap the elbow must pass between obstacles
# by d_s on each side, and a pair held at d_s while the path pushes it closer blocks the task (which
# slips). 0.005 chosen on the avoidance benchmark's seeds 1, 2 and 3 (200 scenes each, never seed 0):
# QP + clearance solves 194, 198, 198 there against 192, 196, 192 with 0.02; 0.002 solved no more,
# 0.01 fewer (193 on seed 1). On the held-out families of benchmarks/bench_families.py (seed 2)
# 0.005 and 0.01 solve the same 76 of 87 feasible scenes, and NEO's 0.05 solves 48: the upper
# arm is held 5 cm from an obstacle or the torso where the planner finds postures 1 cm clear.
STOP_DISTANCE = 0.005
DAMPER_GAIN = 1.0  # m/s: xi of the dampers (NEO's value)
SCAN_DAMPER_GAIN = 2.0
"""m/s: the dampers' xi that ``[controller] scan = true`` defaults to (``planning.SelfMotionScan`` moves the
arm along its self-motion before a shape is near; at 1 m/s the dampers then held it back: 80 of the family
benchmark's 85 tuning scenes at 1 m/s, 82 at 2 m/s, with the prototype)."""


@dataclass
class ControllerParams:
    """The Controller's checked parameters (see :class:`~baxter_redundancy.control.Controller`)."""

    k1: float = field(default=0.0, metadata=spec(Real(0.0, 1e6), "1", "null-space gain of (3.3)"))
    kp: float = field(default=10.0, metadata=spec(Real(0.0, 1e3), "1/s", "position error gain H1 of (4.3)"))
    ko: float = field(
        default=10.0, metadata=spec(Real(0.0, 1e3), "1/s", "orientation error gain H1 of (4.3)")
    )
    task: str = field(
        default="pose", metadata=spec(Choice(("pose", "position")), "", "primary task (m = 6 or 3)")
    )
    method: str = field(
        default="pinv",
        metadata=spec(Choice(("pinv", "dls")), "", "exact pseudo-inverse or damped least squares"),
    )
    lam_max: float = field(default=0.05, metadata=spec(Real(0.0, 10.0), "1", "largest damping of `dls`"))
    eps: float = field(
        default=0.05,
        metadata=spec(Real(0.0, 10.0, open_lo=True), "1", "singular value below which `dls` damps"),
    )
    gain_bound: tuple[float, float] | None = field(
        default=None,
        metadata=spec(
            Vector(2, (Real(0.0, 1.0), Real(0.0, 1e6, open_lo=True)), entries=("k3", "qdot_h")),
            "1, rad/s",
            "cap of k1 by (3.4)",
        ),
    )
    max_acceleration: float | list[float] | None = field(
        default=None,
        metadata=spec(
            Vector(None, Real(0.0, math.inf, open_lo=True, allow_inf=True), scalar_ok=True),
            "rad/s^2",
            "bound on the command's change (one or one per joint; inf: off); default speed / 0.25 s",
        ),
    )

    def check(self, name: Any = str, error: Error = InputError, given: set[str] | None = None) -> None:
        """The cross-field rules of the table alone (none today: ``kp * dt < 1`` needs dt, see
        :meth:`check_stable`)."""

    def check_stable(
        self, dt: float, error: Error = InputError, kp: str = "kp", ko: str = "ko", dt_name: str = "dt"
    ) -> None:
        """``kp * dt < 1`` and ``ko * dt < 1``: the error feedback (4.3) converges without overshoot.

        Args:
            dt: the control period (s).
            error: the error class.
            kp, ko, dt_name: how the message names the three parameters.

        Raises:
            error: naming kp, ko and dt, their values and the rule.
        """
        if self.kp * dt >= 1.0 or self.ko * dt >= 1.0:
            raise error(
                f"{kp} and {ko} times {dt_name} {STABLE}, got kp = {self.kp!r}, ko = {self.ko!r}, dt = {dt!r}"
            )
