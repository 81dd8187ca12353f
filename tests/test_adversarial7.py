"""Adversarial review of the tracking gain (``Plan.approach_gain``, ``planning.tracking_gain``, ``track``'s
note): the note must say what the run does, whichever of the plan's two checks of the dampers' bound
(the planner's stride check, ``within_dampers``, and the per-pair, per-step ``approach_gain``) trips."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_families as F
from baxter_redundancy import robots
from baxter_redundancy.cli.demo import plan_note
from baxter_redundancy.experiments.runner import plan_meta
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.planning import Plan, plan_path, tracking_gain
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


def _planned(arm: object, family: str, index: int, seed: int) -> Plan:
    s = F.generate(arm, family, index, seed)
    plan, _ = F.plan_of(arm, s, F.config("plan+track"))
    assert isinstance(plan, Plan)
    return plan


def test_a_raised_gain_is_noted_even_when_the_stride_check_passes() -> None:
    """Seed 1 ``crossing`` 1: the planner's stride check passes (cost 0.12 > 0), but a pair comes nearer
    faster than xi = 1 m/s allows from one step to the next (approach_gain 1.07): the run is tracked at
    1.34 m/s, not at the configured gain, and ``track`` must say so."""
    plan = _planned(ARM, "crossing", 1, 1)
    assert plan.within_dampers and plan.cost > 0.05
    assert plan.approach_gain > 1.03  # (1.071)
    meta = plan_meta(plan)
    assert meta["tracking_xi_m_s"] == tracking_gain(plan, 1.0) > 1.25  # (1.339)
    note = plan_note(meta)
    assert note is not None and f"xi = {meta['tracking_xi_m_s']:.3g} m/s" in note
    assert "xi = 1 m/s" in note and "lag" not in note


def test_the_note_never_claims_a_miss_the_gain_contradicts() -> None:
    """The Panda's seed 1 ``clutter`` 1: the stride check misses the bound (by 1.7 mm in a stride) while every
    pair keeps to it step by step at xi = 1 m/s (approach_gain 0.88): tracked at 1 m/s. The note said "the plan
    brings a shape nearer faster than the dampers at [controller].xi allow ... (it needs 0.878)"."""
    plan = _planned(robots.load("panda"), "clutter", 1, 1)
    assert not plan.within_dampers and plan.approach_gain < 0.95  # (0.878)
    meta = plan_meta(plan)
    assert meta["tracking_xi_m_s"] == 1.0
    note = plan_note(meta)
    assert note is not None and "nearer faster than the dampers" not in note
    assert f"{1e3 * plan.damper_shortfall:.1f} mm in a stride" in note
    assert f"needs {plan.approach_gain:.3g} m/s" in note and "xi = 1 m/s" in note and "lag" not in note


def test_a_plan_inside_the_stopping_distance_is_noted_in_plain_words() -> None:
    """damper_stop (2 cm) above d_min (5 mm): the plan comes nearer a shape inside d_s, which no gain lets the
    dampers follow (approach_gain inf, recorded as null in JSON). The note read "less than the an unbounded gain
    it needs"."""
    s = F.generate(ARM, "shapes", 4, 1)
    model = ProximityModel(ARM, s.scene, influence=0.3)
    plan = plan_path(ARM, s.path, s.q0, model, rate=100.0, d_min=0.005, damper_gain=1.0, damper_stop=0.02)
    assert isinstance(plan, Plan) and plan.min_clearance < 0.02
    assert plan.approach_gain == float("inf")
    meta = plan_meta(plan)
    json.dumps(meta, allow_nan=False)
    assert meta["approach_gain_m_s"] is None and meta["tracking_xi_m_s"] == 1.0  # no gain helps: xi kept
    note = plan_note(meta)
    assert note is not None and "the an " not in note
    assert "stopping distance" in note and "xi = 1 m/s" in note and "may lag it" in note


@pytest.mark.parametrize(
    ("extra", "expect"),
    [
        ({"within_dampers": True, "approach_gain_m_s": 0.5, "tracking_xi_m_s": 1.0}, None),
        ({"within_dampers": True, "approach_gain_m_s": 2.0, "tracking_xi_m_s": 2.5}, "xi = 2.5 m/s"),
        ({"within_dampers": True, "approach_gain_m_s": 4.0, "tracking_xi_m_s": 3.0}, "less than the 4 m/s"),
    ],
)
def test_the_note_follows_the_gains(extra: dict, expect: str | None) -> None:
    note = plan_note({"damper_shortfall_m": 0.0, "damper_gain_m_s": 1.0, **extra})
    assert note is None if expect is None else (note is not None and expect in note)
