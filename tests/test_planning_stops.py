"""Plans with stops for reconfiguration (planning/): where no continuous plan exists, the plan with the
fewest stops, its moves within the caps, the retimed path, and ``[controller] plan = true`` tracking
it to the end clear of everything."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baxter_redundancy.errors import InputError
from baxter_redundancy.experiments import validate
from baxter_redundancy.experiments.runner import build_trajectory, run_config, scene_of
from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere
from baxter_redundancy.kinematics.ik import pose_errors
from baxter_redundancy.loop import Line
from baxter_redundancy.planning import Infeasible, Plan, plan_path
from baxter_redundancy.planning.retiming import Paused, TimeMap
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()
SPEED = 0.6  # m/s: the tool sweeps 0.2 m past the thesis's sphere in 1/3 s


def _config() -> dict:
    """The thesis's start and sphere (Figure 3.2), the line run at 0.6 m/s, and a second sphere beside
    the elbow of the lower self-motion samples at the start: the arm cannot swing its elbow to the
    lower side before the second sphere lets it, nor fast enough once it does (the thesis sphere
    sweeps over the start's side of the self-motion): no continuous plan, one stop passes. The
    acceleration bound is lifted so that the line's own velocity steps (at rest -> 0.6 m/s -> rest)
    leave no transient: the path error left is the tracking's."""
    return {
        "run": {"name": "stop", "arm": "left", "q0": "thesis_start", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "frame": "body", "speed": SPEED, "duration": 0.2 / SPEED},
        "controller": {
            "k1": 5.0,
            "kp": 5.0,
            "ko": 5.0,
            "objective": "none",
            "plan": True,
            "resolver": "qp",
            "d_s": 0.005,
            "max_acceleration": 1000.0,
        },
        "obstacle": [
            {"name": "thesis", "shape": "sphere", "center": [0.5, 0.45, 0.52], "radius": 0.05},
            {"name": "elbow", "shape": "sphere", "center": [0.381, -0.032, 0.447], "radius": 0.04},
        ],
    }


def _scene() -> tuple[Line, np.ndarray, ProximityModel]:
    cfg = validate(_config())
    q0 = ARM.pose("thesis_start")
    return build_trajectory(ARM, q0, cfg["trajectory"]), q0, ProximityModel(ARM, scene_of(cfg, ARM))


def test_no_continuous_plan_but_the_plan_with_the_fewest_stops_passes_within_the_caps() -> None:
    path, q0, model = _scene()
    v = plan_path(ARM, path, q0, model)
    assert isinstance(v, Infeasible) and v.reason == "unreachable" and v.stops == 1
    plan = plan_path(ARM, path, q0, model, allow_stops=True)
    assert isinstance(plan, Plan) and len(plan.stops) == v.stops
    (s,) = plan.stops
    assert s.path_time == pytest.approx(v.stop_times[0]) and 0.0 < s.path_time < v.t
    assert s.from_sample != s.to_sample
    # the move holds the stop's pose, within speed_fraction of the speed and acceleration caps
    dt = 1.0 / plan.options.rate
    T = np.broadcast_to(path.sample(np.array([s.path_time])).poses()[0], (len(s.q), 4, 4))
    dp, ang = pose_errors(ARM, s.q, T)
    assert dp.max() < 1e-8 and ang.max() < 1e-8
    f = plan.options.speed_fraction
    vmax = ARM.velocity_limits
    assert np.all(np.abs(np.diff(s.q, axis=0)) <= f * vmax * dt * (1 + 1e-9))
    assert np.all(
        np.abs(np.diff(s.q, 2, axis=0)) <= f * vmax / plan.options.accel_time * dt * dt * (1 + 1e-9)
    )
    assert s.speed_ratio <= f and s.accel_ratio <= f
    # the moves join the path's postures: it arrives at q[0] and departs from q[-1]
    assert np.array_equal(s.q[-1], plan.q_samples[s.index])
    assert np.abs(s.q[0] - plan.q_samples[s.index - 1]).max() <= vmax.max() * dt
    # clear of everything in the model: the spheres, Baxter's body, the own links
    d = [model.compute(q).d.min(initial=np.inf) for q in np.vstack([plan.q_samples, s.q])]
    assert min(d) >= plan.options.d_min - 1e-6
    assert plan.min_clearance == pytest.approx(min(d), abs=1e-6)
    assert plan.speed_ratio <= 1.0
    # the run's time: the path's plus the pause and its ramps; q(t) is continuous through the stop
    assert plan.run_duration == pytest.approx(plan.duration + s.duration + s.ramp)
    ts = np.arange(0.0, plan.run_duration, 0.002)
    Qt = np.array([plan.q(t) for t in ts])
    assert np.abs(np.diff(Qt, axis=0)).max() <= vmax.max() * 0.002 * 1.01
    m = (len(s.q) - 1) // 2  # a whole step into the pause: its posture of the move
    assert np.allclose(plan.q(s.t + m / plan.options.rate), s.q[m], atol=1e-3)
    # moving obstacles: a stopped plan is not made (their motion during a pause is not checked)
    moving = Scene([*model.scene.obstacles[:1], Obstacle("drift", Sphere([0.38, -0.032, 0.447], 0.04), velocity=[0.0, 0.0, 1e-4])])  # fmt: skip
    w = plan_path(ARM, path, q0, ProximityModel(ARM, moving), allow_stops=True)
    assert isinstance(w, Infeasible) and "fixed obstacles only" in w.message


def test_plan_true_tracks_the_stopped_plan_to_the_end_clear_of_everything() -> None:
    """``[controller] plan = true``: the QP tracks the plan with its stop; the run reaches the path's
    end, clear of the spheres, Baxter's body and its own links, on the path to 2.5 mm (the
    reference waits during the stop: the path's geometry is the same, its time longer), with one
    ``plan_stop`` event, the planner's minimum."""
    cfg = _config()
    path, q0, model = _scene()
    minimum = plan_path(ARM, path, q0, model).stops
    res = run_config(cfg)
    meta = res.meta["plan"]
    assert meta["stops"] == minimum == 1 == res.stats["plan_stops"]
    stops = [e for e in res.events if e.kind == "plan_stop"]
    assert len(stops) == 1 and stops[0].t == pytest.approx(meta["stop_times_s"][0])
    assert res.summary()["events"]["plan_stop"] == 1 and res.ok
    assert res.t[-1] == pytest.approx(meta["run_duration_s"], abs=0.011)
    assert meta["run_duration_s"] > path.duration + meta["stop_durations_s"][0]
    assert res.max_position_error < 2.5e-3
    # it reached the path's end, and its reference was the path (retimed) at every step
    end = path.sample(np.array([path.duration])).p[0]
    assert np.linalg.norm(res.T_des[-1, :3, 3] - end) <= SPEED * 0.011  # the last step's
    assert np.linalg.norm(res.T[-1, :3, 3] - res.T_des[-1, :3, 3]) < 2.5e-3
    off = np.cross(res.T_des[:, :3, 3] - path.sample(np.array([0.0])).p[0], path.direction)
    assert np.linalg.norm(off, axis=1).max() < 1e-9
    # the report draws the plan: the planned arm at the shown frames, its elbow path, the stop marked
    from baxter_redundancy.report import run_data

    page = run_data(res)["plan"]
    assert len(page["arm"]["a"]) == len(run_data(res)["t"]) and len(page["elbow"]) == len(meta["q"])
    assert [s["t"] for s in page["stops"]] == pytest.approx(meta["stop_times_s"])
    planned = np.asarray(meta["q"])
    assert np.abs(planned[0] - ARM.pose("thesis_start")).max() < 1e-5
    k = np.searchsorted(meta["t"], meta["stop_times_s"][0] + meta["stop_durations_s"][0] - 1e-9)
    assert np.abs(res.q[k] - planned[k]).max() < 0.05  # the run followed the plan through the stop
    # no penetration of anything: every pair of the full model over the run
    d = np.array([model.compute(q).d.min(initial=np.inf) for q in res.q])
    assert d.min() > 0.005


def test_the_time_map_pauses_the_path_and_keeps_its_velocity_continuous() -> None:
    q0 = ARM.pose("thesis_start")
    line = Line.along(ARM, q0, axis="y", frame="body", speed=0.1, duration=2.0)
    tm = TimeMap([(0.5, 0.4, 0.2), (1.2, 0.3, 0.5)])
    paused = Paused(line, tm)
    assert paused.duration == pytest.approx(2.0 + 0.6 + 0.8)
    t = np.linspace(0.0, paused.duration + 0.1, 40001)
    tau, rate = tm.path_time(t)
    assert np.all(np.diff(tau) >= 0) and np.all((rate >= 0) & (rate <= 1))
    assert np.abs(np.diff(rate)).max() < 1e-3  # C1: no velocity step
    assert np.allclose(np.gradient(tau, t)[1:-1], rate[1:-1], atol=1e-3)
    assert tau[-1] == pytest.approx(2.1)
    held = (t >= tm.start[0]) & (t < tm.end[0])
    assert np.allclose(tau[held], 0.5) and not rate[held].any()
    ref = paused.sample(t[::100])
    p = paused.sample(t).p
    assert np.allclose(np.gradient(p, t, axis=0)[::100][1:-1], ref.v[1:-1], atol=1e-3)
    assert tm.pause_at(float(tm.start[1]) + 0.1) == (1, pytest.approx(0.1))
    with pytest.raises(InputError, match="order"):
        TimeMap([(0.5, 0.1, 0.4), (0.6, 0.1, 0.4)])


def test_a_slow_arm_stops_once_on_the_thesis_obstacle_run_where_the_verdict_said() -> None:
    """The thesis's obstacle run with 5 % of the speed caps (test_planning's verdict: unreachable, one
    stop): the stopped plan stops there, its move within 5 % of the speed and acceleration caps, the
    path slowed over the full 0.5 s ramp, the segments clear."""
    q0 = ARM.pose("thesis_start")
    path = Line.along(ARM, q0, axis="y", frame="body", speed=0.05, duration=4.0)
    model = ProximityModel(ARM, Scene([Obstacle("o", Sphere([0.5, 0.45, 0.52], 0.05))]))
    v = plan_path(ARM, path, q0, model, speed_fraction=0.05)
    plan = plan_path(ARM, path, q0, model, speed_fraction=0.05, allow_stops=True)
    assert isinstance(v, Infeasible) and isinstance(plan, Plan)
    assert [s.path_time for s in plan.stops] == pytest.approx(list(v.stop_times))
    (s,) = plan.stops
    assert s.ramp == pytest.approx(0.5) and s.speed_ratio <= 0.05 and s.accel_ratio <= 0.05
    assert s.t == pytest.approx(s.path_time + s.ramp / 2)
    assert plan.min_clearance >= plan.options.d_min - 1e-6
    arrive = plan.q_samples.copy()
    arrive[s.index] = s.q[0]
    steps = np.abs(arrive[1:] - plan.q_samples[:-1])
    assert np.all(steps <= ARM.velocity_limits / plan.options.rate * (1 + 1e-9))
    assert plan.speed_ratio <= 1.0


@settings(max_examples=40, deadline=None)
@given(
    gaps=st.lists(st.floats(0.05, 2.0), min_size=1, max_size=4),
    pauses=st.lists(st.floats(0.0, 3.0), min_size=4, max_size=4),
    ramp=st.floats(0.0, 1.0),
)
def test_the_time_map_is_monotone_continuous_and_lengthens_by_its_pauses(gaps, pauses, ramp) -> None:  # type: ignore[no-untyped-def]
    """Property: stops placed as the planner places them (ramps clipped to the gaps): tau(t) never
    goes back, stays within one step's pace of t's, holds at each stop's tau for its pause, and ends
    ``sum(duration + ramp)`` s late."""
    taus = np.cumsum(gaps)
    gap = np.diff(np.r_[-np.inf, taus, np.inf])  # to the previous and the next stop
    ramps = np.minimum.reduce([np.full(len(taus), ramp), 2 * taus, gap[:-1], gap[1:]])
    tm = TimeMap([(float(t), float(d), float(r)) for t, d, r in zip(taus, pauses, ramps, strict=False)])
    end = float(taus[-1] + 1.0)
    t = np.linspace(0.0, end + tm.extra, 20001)
    tau, rate = tm.path_time(t)
    h = t[1] - t[0]
    assert np.all(np.diff(tau) >= -1e-12) and np.all(np.diff(tau) <= h * (1 + 1e-9))
    assert np.all((rate >= 0) & (rate <= 1))
    assert tau[-1] == pytest.approx(end, abs=1e-9)
    for i in range(len(tm)):
        mid = 0.5 * (tm.start[i] + tm.end[i])
        assert tm.path_time(np.array([mid]))[0][0] == pytest.approx(taus[i]) or tm.pause[i] == 0.0
