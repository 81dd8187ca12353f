"""Reactive avoidance in the demo: what is there is avoided, nothing is taught (issue 10's scenes, as data).

Each scene is one experiment config (``[[obstacle]]`` tables, ``[second_arm]``) run by several methods,
all from the same start with the same dt, gains and speed caps (``[controller]`` keys):

* ``k1_0``: the plain pseudo-inverse, (3.3) without a null-space term (the collision to avoid);
* ``taught``: the thesis's taught posture (4.1)-(4.2) (the thesis scenes only: the demo's thesis runs);
* ``clearance``: gradient projection of the clearance (a smooth minimum of the link distances,
  ``control.Clearance``) with the closed form, ``k1 = 4``;
* ``mk``: Maciejewski & Klein (1985): task priority with the closest point's Jacobian;
* ``qp``: NEO's QP (Haviland & Corke 2021): velocity dampers per near pair (d_i 0.3 m, d_s 5 mm: control.params);
* ``qp_clearance``: the same QP with the clearance gradient in its cost (``k1 = 30``): it moves
  away before a damper has to stop it, where the dampers alone can leave the task a dead end
  (the body-Z scene, the crossing arms: the recorded numbers show it).

The scenes:

* ``thesis_body_y``, ``thesis_body_z``: the thesis's two obstacle scenes (Figures 3.2, 3.3), with the
  same ball, without teaching a posture;
* ``cluttered``: the body-Y motion among four obstacles: the thesis's ball, a second ball above the
  upper arm, a shelf (a box) and a pole (a capsule) beside the hand's path;
* ``moving``: a ball falling at 0.12 m/s onto the elbow while the hand moves slowly forward;
* ``crossing``: both arms, the hands crossing at different heights (the left hand 0.35 m towards
  -Y, the right one +Y, 20 cm lower and 10 cm nearer the body): uncontrolled, the forearms collide;
* ``carry``: both hands hold a box (the relative task of :class:`~baxter_redundancy.loop.Relative`)
  while the left hand moves it 15 cm forward and 10 cm up.

The right arm's start of ``crossing``, [45, -25.8, 0, 97.8, 0, -72, 0] deg, is the IK solution (from the
mirrored thesis start, rounded to 0.1 deg) that puts its hand 20 cm lower and 10 cm nearer the body
than the mirror of the left hand.
"""

from __future__ import annotations

import copy
from typing import Any

from baxter_redundancy.experiments import thesis
from baxter_redundancy.experiments.config import validate

METHODS: dict[str, dict[str, Any]] = {
    "k1_0": {"resolver": "closed_form", "objective": "none", "k1": 0.0},
    "clearance": {"resolver": "closed_form", "objective": "clearance", "k1": 4.0},
    "mk": {"resolver": "mk", "objective": "none", "k1": 0.0},
    "qp": {"resolver": "qp", "objective": "none", "k1": 0.0},
    "qp_clearance": {"resolver": "qp", "objective": "clearance", "k1": 30.0},
}
TWO_ARM_METHODS = ("k1_0", "mk", "qp", "qp_clearance")
# The baselines: the collision to avoid (k1 = 0) and the published methods the suite compares with.
# Where they collide or miss the path is what the suite shows (the demo labels it "baseline: ...");
# qp_clearance, the method we recommend, and the thesis's taught posture are expected to succeed.
BASELINE_METHODS = ("k1_0", "clearance", "mk", "qp")
MIRRORED_START_DEG = [45.0, -45.0, 0.0, 90.0, 0.0, -45.0, 0.0]  # the right arm's mirror of thesis_start
CROSSING_RIGHT_START_DEG = [45.0, -25.8, 0.0, 97.8, 0.0, -72.0, 0.0]

_CTL = {"kp": 5.0, "ko": 5.0}  # the thesis obstacle runs' H1


def _line(axis: str, speed: float, duration: float) -> dict[str, Any]:
    return {"kind": "line", "axis": axis, "frame": "body", "speed": speed, "duration": duration}


def _scene_bases() -> dict[str, dict[str, Any]]:
    """The scenes' configs without the method keys."""
    out: dict[str, dict[str, Any]] = {}
    for plain, _ in thesis.obstacle_avoidance():
        key = plain["run"]["name"].removeprefix("obstacle_").removesuffix("_k1_0")
        ob = plain["obstacle"]
        base = {
            "run": {k: v for k, v in plain["run"].items() if k in ("arm", "tool", "q0_deg", "dt")},
            "trajectory": dict(plain["trajectory"]),
            "controller": dict(_CTL),
            "obstacle": [
                {"name": "ball", "shape": "sphere", "center": list(ob["center"]), "radius": ob["radius"]}
            ],
        }
        assert ob["frame"] == "body"  # the thesis scenes are given in {B}, as [[obstacle]] tables are
        out[f"thesis_{key}"] = base
    start = {"arm": "left", "q0": "thesis_start", "dt": 0.01}
    out["cluttered"] = {
        "run": dict(start),
        "trajectory": _line("y", 0.05, 4.0),
        "controller": dict(_CTL),
        "obstacle": [
            {"name": "ball", "shape": "sphere", "center": [0.50, 0.45, 0.52], "radius": 0.05},
            {"name": "lamp", "shape": "sphere", "center": [0.25, 0.30, 0.78], "radius": 0.05},
            {
                "name": "shelf",
                "shape": "box",
                "center": [0.70, 0.62, 0.45],
                "half_extents": [0.10, 0.03, 0.12],
            },
            {
                "name": "pole",
                "shape": "capsule",
                "a": [0.60, 0.62, -0.20],
                "b": [0.60, 0.62, 0.25],
                "radius": 0.03,
            },
        ],
    }
    out["moving"] = {
        "run": dict(start),
        "trajectory": _line("x", 0.02, 5.0),
        "controller": dict(_CTL),
        "obstacle": [
            {
                "name": "falling_ball",
                "shape": "sphere",
                "center": [0.439, 0.339, 1.059],
                "radius": 0.05,
                "velocity": [0.0, 0.0, -0.12],
            }
        ],
    }
    out["crossing"] = {
        "run": dict(start),
        "trajectory": _line("-y", 0.1, 3.5),
        "controller": dict(_CTL),
        "second_arm": {
            "q0_deg": list(CROSSING_RIGHT_START_DEG),
            "task": "trajectory",
            "trajectory": _line("y", 0.1, 3.5),
        },
    }
    out["carry"] = {
        "run": dict(start),
        "trajectory": {
            "kind": "point_to_point",
            "frame": "body",
            "goal": [1.077, 0.259, 0.437],
            "duration": 3.0,
            "orientation": "hold",
        },
        "controller": dict(_CTL),
        "second_arm": {"q0_deg": list(MIRRORED_START_DEG), "task": "relative"},
    }
    return out


def scene_names() -> list[str]:
    """The scenes, in the demo's order."""
    return list(_scene_bases())


def methods_of(scene: str) -> tuple[str, ...]:
    """The methods run on ``scene`` (the ``taught`` runs are the thesis's own)."""
    if scene == "carry":
        return ("k1_0", "qp_clearance")
    if scene == "crossing":
        return TWO_ARM_METHODS
    return tuple(METHODS)


def reactive_configs() -> list[tuple[str, str, dict[str, Any]]]:
    """``(scene, method, validated config)`` of every reactive run; runs are named ``<scene>_<method>``."""
    out = []
    for scene, base in _scene_bases().items():
        for m in methods_of(scene):
            cfg = copy.deepcopy(base)
            cfg["run"]["name"] = f"{scene}_{m}"
            cfg["controller"].update(METHODS[m])
            out.append((scene, m, validate(cfg, f"{scene} {m}")))
    return out
