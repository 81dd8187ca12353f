"""Simulated Baxter velocity mode, trajectories, the runner and its Result."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability, so3_log
from baxter_redundancy.errors import InputError, JointLimitError
from baxter_redundancy.loop import Circle, Line, PointToPoint, Result, Waypoints, run
from baxter_redundancy.robots import Event, JointState, Robot
from baxter_redundancy.sim import COMMAND_TIMEOUT, SimulatedBaxter

ARM = br.baxter.left_arm()
Q0 = ARM.pose("thesis_start")


def kinds(robot: SimulatedBaxter) -> list[str]:
    return [e.kind for e in robot.events]


# ---- velocity-mode rules -------------------------------------------------------------
def test_timeout_holds_position_and_leaves_velocity_mode() -> None:
    robot = SimulatedBaxter({"left": Q0})
    v = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -0.2])
    assert robot.command_velocity("left", v)
    assert robot.in_velocity_mode("left")
    for _ in range(35):  # 0.35 s without renewing the command
        robot.step(0.01)
    assert kinds(robot) == ["velocity_mode", "timeout"]
    ev = robot.events[1]
    assert ev.t == pytest.approx(COMMAND_TIMEOUT) and ev.arm == "left"
    # it moved for exactly 0.2 s, then held
    assert np.allclose(robot.joint_state("left").position, Q0 + v * 0.2, atol=1e-12)
    assert not robot.in_velocity_mode("left")
    assert np.all(robot.joint_state("left").velocity == 0.0)
    # a new command re-enters velocity mode
    assert robot.command_velocity("left", v)
    assert robot.in_velocity_mode("left") and kinds(robot)[-1] == "velocity_mode"


def test_renewed_commands_never_time_out() -> None:
    robot = SimulatedBaxter({"left": Q0})
    v = np.full(7, 0.05)
    for k in range(100):
        if k % 19 == 0:  # every 0.19 s < 0.2 s
            assert robot.command_velocity("left", v)
        robot.step(0.01)
    assert "timeout" not in kinds(robot)
    assert np.allclose(robot.joint_state("left").position, Q0 + v * 1.0, atol=1e-12)


def test_command_past_a_joint_limit_is_rejected_whole() -> None:
    q = Q0.copy()
    q[3] = ARM.upper[3] - 0.001  # e1 1 mrad below its upper limit
    robot = SimulatedBaxter({"left": q})
    v = np.array([0.1, 0.1, 0.0, 0.2, 0.0, 0.0, 0.0])  # e1 would pass the limit within 0.01 s
    assert not robot.command_velocity("left", v, horizon=0.01)
    ev = robot.events[-1]
    assert ev.kind == "rejected" and ev.joint == 3 and "left_e1" in ev.detail
    for _ in range(10):
        robot.step(0.01)
    assert np.array_equal(robot.joint_state("left").position, q)  # no joint was commanded
    # the same command over a shorter horizon is fine
    assert robot.command_velocity("left", v, horizon=0.004)


def test_rejected_command_stops_a_running_one() -> None:
    robot = SimulatedBaxter({"left": Q0})
    assert robot.command_velocity("left", np.full(7, 0.1))
    robot.step(0.01)
    assert not robot.command_velocity("left", np.full(7, np.nan))
    q = robot.joint_state("left").position
    robot.step(0.01)
    assert np.array_equal(robot.joint_state("left").position, q)
    assert not robot.command_velocity("left", np.ones(3))
    assert kinds(robot).count("rejected") == 2


def test_speeds_are_capped_per_table_1_4() -> None:
    robot = SimulatedBaxter({"left": Q0})
    v = np.array([5.0, 0, 0, 0, -9.0, 0, 0])
    assert robot.command_velocity("left", v, horizon=0.001)
    assert robot.events[0].kind == "saturated" and robot.events[0].joint == 0
    robot.step(0.001)
    qd = robot.joint_state("left").velocity
    assert qd[0] == 2.0 and qd[4] == -4.0


def test_arms_are_independent() -> None:
    robot = SimulatedBaxter({"left": Q0})
    qr = robot.joint_state("right").position
    assert np.allclose(qr, br.baxter.right_arm().pose("neutral"))
    assert robot.command_velocity("left", np.full(7, 0.1))
    for k in range(40):
        if k % 10 == 0:
            robot.command_velocity("right", np.full(7, -0.05))
        robot.step(0.01)
    assert [e.arm for e in robot.events if e.kind == "timeout"] == ["left"]
    assert np.allclose(robot.joint_state("right").position, qr - 0.05 * 0.4, atol=1e-12)
    assert robot.in_velocity_mode("right") and not robot.in_velocity_mode("left")


def test_simulator_validates_its_input() -> None:
    q = Q0.copy()
    q[1] = 2.0
    with pytest.raises(JointLimitError, match="left_s1"):
        SimulatedBaxter({"left": q})
    with pytest.raises(InputError, match="unknown arm"):
        SimulatedBaxter({"middle": Q0})
    robot = SimulatedBaxter()
    with pytest.raises(InputError, match="unknown arm"):
        robot.joint_state("torso")
    with pytest.raises(InputError, match="dt"):
        robot.step(0.0)
    view = robot.joint_positions("left")
    with pytest.raises(ValueError):
        view[0] = 1.0


# ---- trajectories ----------------------------------------------------------------
def test_line_along_body_axis() -> None:
    line = Line.along(ARM, Q0, "-z", "body", speed=0.05, duration=2.0)
    ref = line.sample(np.array([0.0, 1.0, 2.0, 3.0]))
    R_B0 = ARM.T_body_base[:3, :3]
    assert np.allclose(R_B0 @ (ref.p[1] - ref.p[0]), [0, 0, -0.05])
    assert np.allclose(ref.p[3], ref.p[2]) and np.all(ref.v[3] == 0)  # holds after the end
    assert np.allclose(ref.R, ARM.fk(Q0)[:3, :3])


def _check_derivatives(traj, t: np.ndarray) -> None:
    h = 1e-6
    a, b, c = traj.sample(t - h), traj.sample(t + h), traj.sample(t)
    assert np.allclose((b.p - a.p) / (2 * h), c.v, atol=1e-6)
    # omega in {0}: R(t+h) R(t-h)^T = exp(2h [omega])
    dR = b.R @ np.swapaxes(a.R, 1, 2)
    assert np.allclose(so3_log(dR) / (2 * h), c.omega, atol=1e-6)


def test_point_to_point_quintic_slerp() -> None:
    from baxter_redundancy.control import so3_exp

    T0 = ARM.fk(Q0)
    T1 = T0.copy()
    T1[:3, 3] += [0.1, -0.05, 0.08]
    T1[:3, :3] = so3_exp([0.3, 0.2, -0.4]) @ T0[:3, :3]
    p2p = PointToPoint(T0, T1, 2.0)
    ref = p2p.sample(np.array([0.0, 2.0]))
    assert np.allclose(ref.poses()[0], T0) and np.allclose(ref.poses()[1], T1, atol=1e-12)
    assert np.allclose(ref.v, 0) and np.allclose(ref.omega, 0)  # rest to rest
    _check_derivatives(p2p, np.linspace(0.1, 1.9, 7))


def test_circle_and_waypoints() -> None:
    T0 = ARM.fk(Q0)
    c = Circle(T0, radius=0.05, normal=(0, 0, 1), speed=0.05, duration=2 * np.pi)
    t = np.linspace(0, 2 * np.pi, 50)
    ref = c.sample(t)
    assert np.allclose(np.linalg.norm(ref.p - c.center, axis=1), 0.05)
    assert np.allclose(ref.p[0], T0[:3, 3]) and np.allclose(ref.p[-1], T0[:3, 3])
    assert np.allclose(np.linalg.norm(ref.v[:-1], axis=1), 0.05)
    _check_derivatives(c, t[1:-1])
    pts = [T0[:3, 3] + [0.05, 0, 0], T0[:3, 3] + [0.05, 0.05, 0]]
    wp = Waypoints(T0, pts, [1.0, 2.0])
    assert wp.duration == 3.0
    r = wp.sample(np.array([1.0, 3.0]))
    assert np.allclose(r.p, pts) and np.allclose(r.v, 0)
    _check_derivatives(wp, np.array([0.3, 0.7, 1.5, 2.5]))


# ---- runner -------------------------------------------------------------------------
def _run(k1: float = 5.0, **kw) -> Result:
    robot = SimulatedBaxter({"left": Q0})
    ctl = Controller(ARM, Manipulability(), k1=k1, dt=0.01)
    return run(robot, ctl, Line.along(ARM, Q0, "y", "body", 0.1, 2.0), name="t", **kw)


def test_runner_is_deterministic_and_tracks() -> None:
    a, b = _run(), _run()
    for name in ("q", "qdot", "T", "w", "position_error"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # the line starts at 0.1 m/s with the arm at rest: the acceleration bound (8 rad/s^2)
    # makes the tool lag about 0.27 mm while it speeds up, then it tracks to < 0.1 mm
    assert a.max_position_error < 5e-4
    assert np.all(a.position_error[(a.t > 0.5) & (a.t < 2.0 + 1e-9)] < 1e-4)  # the braking after: below
    # 200 steps of the line, then the arm is braked to rest within the acceleration bound
    ns = a.stats["stop_steps"]
    assert 1 < ns <= 26 and a.q.shape == (201 + ns, 7) and a.t[200] == pytest.approx(2.0)
    assert a.t[-1] == pytest.approx(2.0 + ns * 0.01)
    assert np.allclose(a.T[:201, :3, 3], a.T_des[:201, :3, 3], atol=5e-4)
    assert a.stats["stop_distance_m"] < 0.1 * 0.26  # at most 0.1 m/s for 0.26 s
    assert np.all(a.qdot[-1] == 0.0) and a.event_counts() == {"velocity_mode": 1}
    # the braking steps change the command by at most the bound, and end at rest
    dq = np.abs(np.diff(a.qdot_cmd[199:], axis=0))
    amax = np.array([8.0, 8.0, 8.0, 8.0, 16.0, 16.0, 16.0])  # the default bound
    assert np.all(dq <= amax * 0.01 * (1 + 1e-9) + 1e-15) and np.all(a.qdot_cmd[-2] == 0.0)
    # recorded errors are the measured ones
    assert np.allclose(
        np.linalg.norm(a.T[:, :3, 3] - a.T_des[:, :3, 3], axis=1), a.position_error, atol=1e-12
    )


def test_record_every_keeps_whole_run_extrema() -> None:
    full, thin = _run(), _run(record_every=7)
    ns = full.stats["stop_steps"]  # every braking step is recorded, whatever record_every
    idx = np.r_[np.arange(0, 200, 7), np.arange(200, 201 + ns)]
    assert len(thin.t) == len(idx) and thin.t[-1] == full.t[-1]
    assert thin.max_position_error == full.max_position_error
    assert np.array_equal(thin.q, full.q[idx])


def test_result_save_and_load(tmp_path) -> None:
    res = _run(obstacle_distance=lambda arm, Q: np.linalg.norm(Q, axis=1))
    d = res.save(tmp_path / "run")
    header = (d / "timeseries.csv").read_text().splitlines()[0].split(",")
    for col in ["t", *(f"q{i}" for i in range(1, 8)), "x", "y", "z", "w", "obstacle_distance_m"]:
        assert col in header
    back = Result.load(d)
    assert np.allclose(back.q, res.q, atol=1e-9) and np.allclose(back.T, res.T, atol=1e-8)
    assert back.events == res.events and back.summary()["min_w"] == pytest.approx(res.min_w)
    assert back.meta["controller"]["k1"] == 5.0 and "versions" in back.meta


class MinimalRobot(Robot):
    """A robot with only the protocol (as a hardware adapter would be)."""

    def __init__(self, q: ArrayLike) -> None:
        self.q = np.array(q, dtype=float)
        self.v = np.zeros(7)
        self.t = 0.0
        self._events: list[Event] = []

    arms = ("left",)  # type: ignore[assignment]

    @property
    def time(self) -> float:
        return self.t

    def joint_state(self, arm: str) -> JointState:
        return JointState(self.q.copy(), self.v.copy(), self.t)

    def command_velocity(self, arm: str, qdot: ArrayLike) -> bool:
        self.v = np.array(qdot)
        return True

    def step(self, dt: float) -> None:
        self.q += self.v * dt
        self.t += dt

    @property
    def events(self) -> list[Event]:
        return self._events


def test_runner_drives_any_robot_of_the_protocol() -> None:
    ctl = Controller(ARM, Manipulability(), k1=5.0, dt=0.01)
    res = run(MinimalRobot(Q0), ctl, Line.along(ARM, Q0, "y", "body", 0.1, 2.0))
    assert np.allclose(res.q, _run().q, atol=1e-12)


def test_ten_seconds_at_one_kilohertz_runs_every_step() -> None:
    """A 10 s run at 1 kHz takes all 10^4 steps and tracks the line (its speed is in
    benchmarks/bench_control.py, not a timed test)."""
    ctl = Controller(ARM, Manipulability(), k1=5.0, dt=0.001)
    traj = Line.along(ARM, Q0, "y", "body", 0.04, 10.0)
    res = run(SimulatedBaxter({"left": Q0}), ctl, traj)
    assert res.stats["steps"] == 10_000
    assert np.max(res.position_error) < 1e-3
