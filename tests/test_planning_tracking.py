"""Plans the tracking QP can follow (issue 20: plan + track succeeds where the verdict says feasible).

Three scenes of the family benchmark (``benchmarks/bench_families.py``) where the first planner's
plans were lost by the tracker, each pinning one mechanism:

* the DP's plan swept the self-motion at 2/3 of the speed caps from t = 0 and changed speed in steps
  at the stride boundaries, far past the controller's acceleration bound (``crossing`` 13 of seed 2):
  the plan now leaves rest within the bound and is smoothed;
* the plan brought an obstacle nearer faster than the QP's velocity dampers allow (``crossing`` 1 of
  seed 1): with ``damper_gain`` the DP prefers plans within that bound;
* a lag the dampers started grew past 1 rad with the pull diag(H2) = 1 (``shapes`` 4 of seed 1):
  ``TRACKING_H2`` holds it;
* where no plan keeps to the dampers' bound, the tracker at the configured gain and with the
  predictive rows was held off the passage the plan used (``below`` 6 of seed 2; the Panda's
  ``crossing`` 4 of seed 1): it now tracks with the dampers at the gain the plan needs
  (``Plan.approach_gain``, ``tracking_gain``) and without the predictive rows.
"""

from __future__ import annotations

import functools
import itertools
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
from baxter_redundancy.planning.tracking import (
    TRACKING_GAIN_MARGIN,
    TRACKING_GAIN_MAX,
    TRACKING_H2,
    tracking_gain,
    tracking_objective,
)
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
    assert plan.approach_gain > 1.0  # the plan misses the bound at xi = 1 m/s
    lag0, err0 = _track(s, plan)  # tracked at tracking_gain: the dampers start no lag (0.035 rad)
    assert lag0 < 0.15 and err0 < 0.002
    monkeypatch.setattr(planning, "tracking_gain", lambda plan, xi, **kw: xi)  # the dampers at xi = 1 m/s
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
    assert meta["approach_gain_m_s"] == plan.approach_gain > 1.0
    assert meta["tracking_xi_m_s"] == tracking_gain(plan, 1.0) == TRACKING_GAIN_MARGIN * plan.approach_gain
    assert f"xi = {meta['tracking_xi_m_s']:.3g} m/s" in note and "lag" not in note
    capped = plan_note({**meta, "approach_gain_m_s": 5.0, "tracking_xi_m_s": TRACKING_GAIN_MAX})
    assert capped is not None and "less than the 5 m/s it needs: the tracker may lag it" in capped
    _, free = _plan("shapes", 4, 1)
    assert free.cost >= 0 and free.within_dampers and free.damper_shortfall == 0.0
    assert plan_note(plan_meta(free)) is None and plan_note(None) is None


def _pairs(model: ProximityModel, plan: Plan) -> list[dict[tuple[int, int, int], float]]:
    out = []
    for q, t in zip(plan.q_samples, plan.times, strict=True):
        p = model.compute(q, float(t))
        out.append(
            {
                (int(a), int(b), int(c)): float(x)
                for a, b, c, x in zip(p.kind, p.link, p.other, p.d, strict=True)
            }
        )
    return out


def _keeps_bound(
    pairs: list[dict[tuple[int, int, int], float]], xi: float, d_s: float = 0.005, d_i: float = 0.3
) -> bool:
    """Whether every pair's step keeps to the dampers' discrete bound at gain xi (the planner's decay form)."""
    decay = np.exp(-xi * DT / (d_i - d_s))
    return all(
        d1 - d_s >= (min(a[key], d_i) - d_s) * decay - 1e-12
        for a, b in itertools.pairwise(pairs)
        for key, d1 in b.items()
        if key in a and d1 < min(a[key], d_i)
    )


@pytest.mark.parametrize(("family", "index", "seed"), [("below", 6, 2), ("shapes", 4, 1), ("crossing", 1, 1)])
def test_approach_gain_is_the_least_gain_whose_bound_every_pair_keeps(
    family: str, index: int, seed: int
) -> None:
    s, plan = _plan(family, index, seed, damper_gain=1.0, damper_stop=0.005)
    g = plan.approach_gain
    assert 0.0 < g < 10.0
    pairs = _pairs(ProximityModel(ARM, s.scene, influence=0.3), plan)
    assert _keeps_bound(pairs, g * (1.0 + 1e-6)) and not _keeps_bound(pairs, g * (1.0 - 1e-3))
    assert tracking_gain(plan, 1.0) == pytest.approx(
        max(1.0, min(TRACKING_GAIN_MARGIN * g, TRACKING_GAIN_MAX))
    )
    assert tracking_gain(plan, 100.0) == 100.0  # never below the configured gain


def _run(arm: object, s: F.FamilyScene, plan: Plan) -> dict:
    outcomes: list[int] = []
    run = A.run_scene(arm, s, F._factory(F.config("plan+track"), s.scene, plan, outcomes))
    return F.score(arm, s, run, outcomes)


def test_plans_outside_the_dampers_bound_are_tracked_at_the_gain_they_need(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The two plan + track failures of the family benchmark's 241 planner-feasible scenes (Baxter seed 2
    ``below`` 6, 0.64 m off the path; the Panda's seed 1 ``crossing`` 4, 5.03 mm off): both plans miss the
    bound at xi = 1 m/s (need 1.73 and 1.24 m/s) and are now tracked within 1 mm of the path."""
    from baxter_redundancy import robots
    from baxter_redundancy.control import controller as C

    panda = robots.load("panda")
    for arm, family, index, seed in ((ARM, "below", 6, 2), (panda, "crossing", 4, 1)):
        s = F.generate(arm, family, index, seed)
        plan, _ = F.plan_of(arm, s, F.config("plan+track"))
        assert isinstance(plan, Plan) and not plan.within_dampers and plan.approach_gain > 1.1
        r = _run(arm, s, plan)
        assert r["success_all"] and r["max_path_error_m"] < 0.001, r  # (0.66 mm, 0.32 mm)
        assert r["min_clearance_m"]["obstacle"] > 0.005  # (14 mm, 29 mm)
    # Baxter's below 6 as it was tracked: dampers at xi = 1 m/s, or the predictive rows on
    s = F.generate(ARM, "below", 6, 2)
    plan, _ = F.plan_of(ARM, s, F.config("plan+track"))
    monkeypatch.setattr(planning, "tracking_gain", lambda plan, xi, **kw: xi)
    assert _run(ARM, s, plan)["max_path_error_m"] > 0.1  # (0.64 m: the plan is lost)
    monkeypatch.undo()
    real = C.Controller.__init__

    def with_rows(self: object, *a: object, **kw: object) -> None:
        kw["predict"] = C.PREDICTION_HORIZON
        real(self, *a, **kw)

    monkeypatch.setattr(C.Controller, "__init__", with_rows)
    assert _run(ARM, s, plan)["max_path_error_m"] > 0.1  # (0.50 m at xi = 2.16 m/s with the rows)


def test_tracking_gain_keeps_the_dampers_step_a_contraction_and_does_not_chase_an_unbounded_need() -> None:
    """Raised to at most half of (d_i - d_s) / dt (the one-step factor 1 - xi dt / (d_i - d_s) >= 1/2), and
    not at all for a plan that needs an unbounded gain (found by the seventh adversarial pass)."""
    import dataclasses

    from baxter_redundancy.experiments.runner import plan_meta
    from baxter_redundancy.planning.tracking import TRACKING_STEP_SHARE

    _, plan = _plan("shapes", 4, 1, damper_gain=1.0, damper_stop=0.005)
    need = plan.approach_gain
    assert (
        tracking_gain(plan, 1.0, d_i=0.3, dt=0.01) == tracking_gain(plan, 1.0) == TRACKING_GAIN_MARGIN * need
    )
    slow = tracking_gain(plan, 1.0, d_i=0.3, dt=0.1)  # 0.5 * 0.295 / 0.1 = 1.475 m/s
    assert (
        slow == pytest.approx(TRACKING_STEP_SHARE * 0.295 / 0.1) and 1.0 - slow * 0.1 / 0.295 >= 0.5 - 1e-12
    )
    assert tracking_gain(plan, 2.0, d_i=0.3, dt=0.1) == 2.0  # never below the configured gain
    assert plan_meta(plan, 0.1, 0.3)["tracking_xi_m_s"] == slow
    inf = dataclasses.replace(plan, approach_gain=float("inf"))
    assert tracking_gain(inf, 1.0) == 1.0 and tracking_gain(inf, 1.0, d_i=0.3, dt=0.01) == 1.0
