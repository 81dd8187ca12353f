"""The thesis experiments as data, and the demo that runs them.

1. Singularity avoidance (Figure 3.1): the left arm from thesis_start moves along the
   Y axis of Baxter's base frame with k1 = 0 and larger k1. The thesis's "base frame" is
   the robot's base (the URDF's ``base`` link, which coincides with the torso), our
   body frame {B}; along Y of the arm frame {0} the start posture sits on the maximum
   of w over its self-motion and k1 changes nothing (see the README). 0.1 m/s for
   4.4 s (0.44 m) brings the uncontrolled arm towards the edge of its workspace:
   w falls from 0.089 to 0.060.
2. Obstacle avoidance (Figures 3.2 and 3.3): the scenarios of
   :mod:`baxter_redundancy.geometry.scenarios` (a sphere beside the arm, motion along
   Y and Z of {B}); uncontrolled k1 = 0 runs into the sphere; theta_r is taught at
   the first contact by null-space motion; the controlled run (4.2) stays clear.
"""

from __future__ import annotations

from typing import Any

from baxter_redundancy.experiments.config import merged, validate

SINGULARITY_K1 = (0.0, 5.0, 20.0, 50.0, 100.0)
SINGULARITY_K1_QUICK = (0.0, 20.0, 100.0)

SINGULARITY_BASE: dict[str, Any] = {
    "run": {"name": "singularity", "arm": "left", "tool": "hand", "q0": "thesis_start", "dt": 0.01},
    "trajectory": {"kind": "line", "axis": "y", "frame": "body", "speed": 0.1, "duration": 4.4},
    "controller": {"k1": 0.0, "kp": 10.0, "ko": 10.0, "objective": "manipulability"},
}


def singularity_avoidance(quick: bool = False) -> list[dict[str, Any]]:
    """Experiment 1 configs, one per k1 (validated)."""
    ks = SINGULARITY_K1_QUICK if quick else SINGULARITY_K1
    return [
        validate(
            merged(SINGULARITY_BASE, run={"name": f"singularity_k1_{k:g}"}, controller={"k1": k}),
            f"singularity k1={k:g}",
        )
        for k in ks
    ]


def obstacle_avoidance() -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """Experiment 2 configs: (uncontrolled, controlled) per scenario (validated).

    The controlled config has ``teach = true``: theta_r is taught at the first contact
    of the uncontrolled run.
    """
    from baxter_redundancy.geometry import obstacle_scenarios

    pairs = []
    for key, sc in obstacle_scenarios().items():
        axis = ("-" if sc.sign < 0 else "") + sc.axis
        base = {
            "run": {
                "name": f"obstacle_{key}",
                "arm": sc.side,
                "tool": sc.tool,
                "q0_deg": _deg(sc.start),
                "dt": 0.01,
            },
            "trajectory": {
                "kind": "line",
                "axis": axis,
                "frame": sc.frame,
                "speed": sc.speed,
                "duration": sc.duration,
            },
            "controller": {"k1": 0.0, "kp": 5.0, "ko": 5.0, "objective": "none"},
            "obstacle": {"center": list(sc.center), "frame": sc.frame, "radius": sc.radius},
        }
        plain = merged(base, run={"name": f"obstacle_{key}_k1_0"})
        ctl = merged(
            base,
            run={"name": f"obstacle_{key}_k1_{sc.k1:g}"},
            controller={
                "k1": sc.k1,
                "objective": "posture",
                "teach": True,
                "teach_clearance": sc.teach_clearance,
            },
        )
        pairs.append((validate(plain, plain["run"]["name"]), validate(ctl, ctl["run"]["name"])))
    return pairs


def _deg(q: Any) -> list[float]:
    import math

    return [math.degrees(x) for x in q]
