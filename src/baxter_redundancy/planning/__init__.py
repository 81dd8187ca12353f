"""Look-ahead redundancy resolution: plan the postures along the whole tool path, then track them.

:func:`plan_path` samples the self-motion at every instant of the path and finds by dynamic
programming the posture sequence whose worst clearance / manipulability / joint-limit margin is best
(:class:`Plan`), or says where and why none exists (:class:`Infeasible`). :class:`PlannedPosture`
makes the plan the time-varying null-space reference of the existing controllers. Where no
continuous plan exists, ``plan_path(..., allow_stops=True)`` gives the plan with the fewest stops for
reconfiguration (:class:`Stop`), tracked along the path with its pauses (:class:`Paused`).

Layer: above ``loop`` (it reads trajectories) and ``control`` (the tracking objective); backends and
the closed loop never import it.
"""

from baxter_redundancy.planning.planner import Infeasible, Plan, PlanOptions, Stop, plan_path
from baxter_redundancy.planning.retiming import Paused, TimeMap
from baxter_redundancy.planning.scan import SelfMotionScan
from baxter_redundancy.planning.tracking import ObservedSum, PlannedPosture, tracking_gain, tracking_objective

__all__ = [
    "Infeasible",
    "ObservedSum",
    "Paused",
    "Plan",
    "PlanOptions",
    "PlannedPosture",
    "SelfMotionScan",
    "Stop",
    "TimeMap",
    "plan_path",
    "tracking_gain",
    "tracking_objective",
]
