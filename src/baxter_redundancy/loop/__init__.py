"""The closed loop: drives any :class:`~baxter_redundancy.robots.Robot` with a controller.

It sits above both the robots it drives (``sim/`` and later backends) and the controllers
it calls (``control/``): read the state, resolve, command, step, record a :class:`Result`.
Modules: :mod:`.runner` (:func:`run`), :mod:`.dual` (:func:`run_arms`: both arms, a relative task), :mod:`.result` (:class:`Result`, :class:`TimeseriesWriter`),
:mod:`.trajectory` (the references the tool follows).
"""

from baxter_redundancy.loop.dual import ArmPlan, Relative, run_arms
from baxter_redundancy.loop.result import Result, TimeseriesWriter
from baxter_redundancy.loop.runner import (
    MAX_STEPS,
    MIN_DT,
    ORIENTATION_TOLERANCE,
    POSITION_TOLERANCE,
    REASONS,
    diagnose,
    reach,
    run,
)
from baxter_redundancy.loop.trajectory import Circle, Line, PointToPoint, Reference, Trajectory, Waypoints

__all__ = [
    "MAX_STEPS",
    "MIN_DT",
    "ORIENTATION_TOLERANCE",
    "POSITION_TOLERANCE",
    "REASONS",
    "ArmPlan",
    "Circle",
    "Line",
    "PointToPoint",
    "Reference",
    "Relative",
    "Result",
    "TimeseriesWriter",
    "Trajectory",
    "Waypoints",
    "diagnose",
    "reach",
    "run",
    "run_arms",
]
