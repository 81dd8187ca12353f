"""Plans the tracking QP can follow (issue 20: plan + track succeeds where the verdict says feasible).

Three scenes of the family benchmark (``benchmarks/bench_families.py``) where the first planner's
plans were lost by the tracker, each pinning one mechanism:

* the DP's plan swept the self-motion at 2/3 of the speed caps from t = 0 and changed speed in steps
  at the stride boundaries, far past the controller's acceleration bound (``crossing`` 13 of seed 2):
  the plan now leaves rest within the bound and is smoothed;
* the plan brought an obstacle nearer faster than the QP's velocity dampers allow (``crossing`` 1 of
  seed 1): with ``damper_gain`` the DP prefers plans within that bound;
* a lag the dampers started grew past 1 rad with the pull diag(H2) = 1 (``shapes`` 4 of seed 1):
  ``TRACKING_H2`` holds it.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import baxter_redundancy.planning as planning
import bench_families as F
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.planning import Plan, plan_path
from baxter_redundancy.planning.tracking import TRACKING_H2, tracking_objective
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()
DT = 0.01
VMAX = ARM.velocity_limits
AMAX = VMAX / 0.25  # the controller's default max_acceleration


def _plan(family: str, index: int, seed: int, **kw: object) -> tuple[F.FamilyScene, Plan]:
    s = F.generate(ARM, family, index, seed)
    model = ProximityModel(ARM, s.scene, influence=0.3)
    plan = plan_path(ARM, s.path, s.q0, model, rate=1.0 / DT, samples=64, d_min=0.01, **kw)
    assert isinstance(plan, Plan)
    return s, plan


def _first_step(plan: Plan) -> float:
    """The first step's largest share of a speed cap (the arm is at rest before it)."""
    return float(np.max(np.abs(plan.q_samples[1] - plan.q_samples[0]) / (VMAX * DT)))


def _accel(plan: Plan) -> float:
    """The largest change of step between steps, as a share of the acceleration bound."""
    return float(np.max(np.abs(np.diff(plan.q_samples, 2, axis=0)) / (AMAX * DT * DT)))


def _approach(plan: Plan, xi: float = 1.0, d_s: float = 0.005, d_i: float = 0.3) -> float:
    """The planned clearance's fastest fall as a share of the dampers' bound xi (d - d_s) / (d_i - d_s)."""
    d = plan.clearance
    bound = xi * (d[:-1] - d_s) / (d_i - d_s)
    fall = -np.diff(d) / DT
    return float(np.max(np.where(d[:-1] < d_i, fall / bound, 0.0)))


def _track(s: F.FamilyScene, plan: Plan) -> tuple[float, float]:
    """plan + track as the benchmark runs it: (the largest lag |q - q_p| (rad), the largest path error (m))."""
    run = A.run_scene(ARM, s, F._factory(F.config("plan+track"), s.scene, plan, []))
    assert not run.error
    lag = np.linalg.norm(run.q - plan.q_samples[: len(run.q)], axis=1)
    return float(lag.max()), float(run.position_error.max())


def test_the_plan_leaves_rest_within_the_acceleration_bound_and_its_speed_changes_are_smoothed() -> None:
    s, raw = _plan("crossing", 13, 2, smooth=False, start_at_rest=False)
    _, rest = _plan("crossing", 13, 2, smooth=False)
    _, plan = _plan("crossing", 13, 2)
    # the first planner's plan: 0.67 of a cap at once, speed steps 16.7 times the acceleration bound
    assert _first_step(raw) > 0.5 and _accel(raw) > 5.0
    # leaving rest: the DP's first step 0.05 of a cap; smoothed: every change within half the bound
    assert _first_step(rest) < 0.1
    assert _accel(plan) < 1.0 and _first_step(plan) < 0.5  # (0.46, 0.31)
    assert plan.speed_ratio <= 1.0 and plan.min_clearance >= 0.01
    assert plan.position_error.max() < 1e-8
    lag, err = _track(s, plan)  # the first plan: 9.8 mm off the path at 0.4 s
    assert lag < 0.15 and err < 0.002  # (0.037 rad, 0.5 mm)


def test_the_planner_prefers_plans_that_keep_to_the_dampers_approach_rate() -> None:
    _, free = _plan("crossing", 1, 1)
    s, plan = _plan("crossing", 1, 1, damper_gain=1.0, damper_stop=0.005)
    assert _approach(free) > 1.2  # (1.30)
    assert _approach(plan) < 1.15 and plan.cost > 0.05  # (1.05, 0.12): nearly within, as clear
    lag, err = _track(s, plan)  # the first plan: 19 mm off the path at 2.14 s, 28 relaxed QP steps
    assert lag < 0.15 and err < 0.002  # (0.034 rad, 0.6 mm)


def test_tracking_h2_holds_a_lag_the_dampers_start(monkeypatch: pytest.MonkeyPatch) -> None:
    assert tracking_objective.__defaults__[0] == TRACKING_H2 and 30.0 * TRACKING_H2 * DT < 1.0
    s = F.generate(ARM, "shapes", 4, 1)
    plan, _ = F.plan_of(ARM, s, F.config("plan+track"))
    lag, err = _track(s, plan)
    assert lag < 0.5 and err < 0.003  # (0.24 rad, 1.3 mm)
    monkeypatch.setattr(planning, "tracking_objective", functools.partial(tracking_objective, h2=1.0))
    lag1, err1 = _track(s, plan)
    assert lag1 > 1.0 and err1 > A.SUCCESS_PATH_ERROR  # (4.5 rad, 76 mm): the plan is lost


def test_a_plan_that_misses_the_dampers_bound_says_so() -> None:
    """Seed 1 ``shapes`` 4: no plan keeps to the approach bound (the DP's best misses it by 0.033 d_ref);
    the plan says so, its run's metadata records it and ``track`` prints a note. Planned without the
    dampers' gain the same scene has nothing to miss."""
    from baxter_redundancy.cli.demo import plan_note
    from baxter_redundancy.experiments.runner import plan_meta

    _, plan = _plan("shapes", 4, 1, damper_gain=1.0, damper_stop=0.005)
    assert plan.cost < -0.01
    assert not plan.within_dampers
    assert plan.damper_shortfall == pytest.approx(-plan.cost * plan.options.d_ref, rel=1e-12)
    assert plan.damper_shortfall > 5e-4
    meta = plan_meta(plan)
    assert meta["within_dampers"] is False and meta["damper_shortfall_m"] == plan.damper_shortfall
    note = plan_note(meta)
    assert note is not None and f"{1e3 * plan.damper_shortfall:.1f} mm" in note
    _, free = _plan("shapes", 4, 1)
    assert free.cost >= 0 and free.within_dampers and free.damper_shortfall == 0.0
    assert plan_note(plan_meta(free)) is None and plan_note(None) is None
