"""Velocity-level redundancy resolution: resolvers, null-space objectives, controller.

qdot = J+ rdot_M + (I - J+ J) k1 xi, thesis (3.3), with the error feedback (4.3),
the gain bound (3.4) and uniform scaling into Baxter's joint speeds (Table 1.4).
"""

from baxter_redundancy.control.controller import Command, Controller, pack_reference
from baxter_redundancy.control.objective import KernelTerms, Objective
from baxter_redundancy.control.objectives import Clearance, JointLimits, Manipulability, Posture, WeightedSum
from baxter_redundancy.control.resolver import (
    Resolution,
    adaptive_damping,
    gain_bound,
    null_projector,
    pseudo_inverse,
    resolve,
    uniform_scale,
)
from baxter_redundancy.kinematics.so3 import so3_exp, so3_log

__all__ = [
    "Clearance",
    "Command",
    "Controller",
    "JointLimits",
    "KernelTerms",
    "Manipulability",
    "Objective",
    "Posture",
    "Resolution",
    "WeightedSum",
    "adaptive_damping",
    "gain_bound",
    "null_projector",
    "pack_reference",
    "pseudo_inverse",
    "resolve",
    "so3_exp",
    "so3_log",
    "uniform_scale",
]
