"""The closed loop's parts (issue 19): the Robot protocol's declared accessors, run's arm from the
controller, the named parts of the step, and the one command check of every backend."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from numpy.typing import ArrayLike

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.control.resolvers import buffer as S
from baxter_redundancy.errors import InputError
from baxter_redundancy.loop import Line, run
from baxter_redundancy.loop.runner import _ReferenceStream, _TrackingMonitor
from baxter_redundancy.robots import Event, JointState, Robot
from baxter_redundancy.robots.velocity_mode import VelocityMode, check_command, command_events
from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot

ARM = br.baxter.left_arm()
Q0 = ARM.pose("thesis_start")


class SixMemberRobot(Robot):
    """A third-party robot written against the protocol's six abstract members only (as before the
    optional accessors were declared): no ``positions``, ``velocities`` or ``executes_exactly``, and a
    ``command_velocity`` without ``horizon``."""

    def __init__(self, q: ArrayLike) -> None:
        self.q = np.array(q, dtype=float)
        self.v = np.zeros(7)
        self.t = 0.0
        self._events: list[Event] = []
        self.calls = 0

    arms = ("left",)  # type: ignore[assignment]

    @property
    def time(self) -> float:
        return self.t

    def joint_state(self, arm: str) -> JointState:
        return JointState(self.q.copy(), self.v.copy(), self.t)

    def command_velocity(self, arm: str, qdot: ArrayLike) -> bool:  # no horizon
        self.calls += 1
        self.v = np.array(qdot)
        return True

    def step(self, dt: float) -> None:
        self.q += self.v * dt
        self.t += dt

    @property
    def events(self) -> list[Event]:
        return self._events


def _line() -> Line:
    return Line.along(ARM, Q0, "y", "body", 0.1, 1.0)


def test_the_declared_accessors_default_to_the_joint_state() -> None:
    robot = SixMemberRobot(Q0)
    robot.v[:] = 0.25
    assert robot.executes_exactly is False
    assert np.array_equal(robot.positions("left"), Q0)
    assert np.array_equal(robot.velocities("left"), np.full(7, 0.25))
    sim = SimulatedBaxter({"left": Q0})
    assert sim.executes_exactly is True
    assert sim.positions("left") is sim.joint_positions("left")  # the live view, no copy


def test_a_robot_of_the_six_members_runs_as_the_simulator_does() -> None:
    ctl = Controller(ARM, Manipulability(), k1=5.0, dt=0.01)
    robot = SixMemberRobot(Q0)
    res = run(robot, ctl, _line())
    ref = run(SimulatedBaxter({"left": Q0}), Controller(ARM, Manipulability(), k1=5.0, dt=0.01), _line())
    assert robot.calls == res.stats["steps"] + res.stats["stop_steps"]  # every step was commanded
    assert np.allclose(res.q, ref.q, atol=1e-12)
    assert np.allclose(res.qdot, ref.qdot, atol=1e-12)
    assert res.stats["ok"] and ref.stats["ok"]


def test_run_takes_the_arm_from_the_controller_and_the_old_form_warns() -> None:
    new = run(SimulatedBaxter({"left": Q0}), Controller(ARM, k1=2.0, dt=0.01), _line(), 0.5)
    with pytest.warns(DeprecationWarning, match="arm_name"):
        old = run(SimulatedBaxter({"left": Q0}), "left", Controller(ARM, k1=2.0, dt=0.01), _line(), 0.5)
    assert new.stats == old.stats
    for f in ("t", "q", "qdot", "qdot_cmd", "position_error", "w"):
        assert np.array_equal(getattr(new, f), getattr(old, f)), f
    assert new.events == old.events
    assert new.stats["steps"] == 50
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new form does not warn
        run(SimulatedBaxter({"left": Q0}), Controller(ARM, dt=0.01), _line(), duration=0.1)


def test_run_names_the_arm_when_the_robot_calls_it_otherwise() -> None:
    robot = SimulatedRobot({"mine": ARM}, {"mine": Q0})
    with pytest.raises(InputError, match="arm="):
        run(robot, Controller(ARM, dt=0.01), _line(), 0.1)
    res = run(robot, Controller(ARM, dt=0.01), _line(), 0.1, arm="mine")
    assert res.meta["arm"]["name"] == "mine"
    with pytest.raises(InputError, match="one duration"):
        run(robot, Controller(ARM, dt=0.01), _line(), 0.1, duration=0.1, arm="mine")


def test_the_reference_stream_crosses_its_chunks_as_the_trajectory_samples() -> None:
    line = Line.along(ARM, Q0, "y", "body", 0.05, 50.0)
    dt = 0.01
    stream = _ReferenceStream(line, dt, 5000, None, chunk=1000)  # several chunks (of 4096 in a run)
    got = np.array([stream.at(k) for k in range(3500)])
    want = line.sample(np.arange(3500) * dt).packed()
    assert np.array_equal(got, want)
    live = _ReferenceStream(line, dt, 10, lambda k: np.full(18, float(k)))
    assert live.at(7)[0] == 7.0


def test_the_tracking_monitor_loses_and_recovers_with_hysteresis() -> None:
    ctl = Controller(ARM, dt=0.01)
    n = ARM.n
    events: list[Event] = []
    mon = _TrackingMonitor(ctl, "left", [], 0, events, (0.01, np.inf, 0.05, False), 100, 0.01)
    ref = np.zeros(18)
    ref[:3] = ARM.fk(Q0)[:3, 3]
    out = np.zeros(n + S.N_DIAG)
    out[n + S.SCALE] = 1.0
    out[n + S.CLEARANCE] = np.inf
    errors = [0.0, 0.005, 0.02, 0.03, 0.009, 0.0079, 0.0, 0.02]  # lost at 2, 0.009 still lost, back at 5
    for k, e in enumerate(errors):
        out[n + S.EP] = e
        out[n + S.W] = 0.1 - 0.01 * k
        mon.update(k, Q0, ref, out)
    assert [(e.kind, e.t) for e in events] == [
        ("tracking_lost", 0.02),
        ("tracking_recovered", 0.05),
        ("tracking_lost", 0.07),
    ]
    assert mon.lost_steps == 3  # steps 2, 3 and 7 (0.009 is within the tolerance, not yet recovered)
    assert mon.ep_max == 0.03 and mon.w_min == pytest.approx(0.03)
    assert mon.reason == "tracking" and mon.t_lost == 0.02
    # past the task's end (the braking) the errors are not scored
    out[n + S.EP] = 1.0
    mon.update(101, Q0, ref, out)
    assert mon.ep_max == 0.03 and len(events) == 3


def test_the_closed_forms_declare_no_braking_rows() -> None:
    ctl = Controller(ARM, dt=0.01)
    n = ARM.n
    out = np.zeros(n + S.N_DIAG)
    assert not ctl.brakes_with_rows and not ctl.threatened(Q0)
    assert ctl.step_status(out) == 0
    out[n + S.FALLBACK] = 1.0
    assert ctl.step_status(out) == 2
    target = np.full(n, 0.1)
    ctl.brake_into(Q0, target, out)
    assert np.all(out[:n] == 0.0)  # no rows: the braking command stands
    ctl.brake_into(Q0, target, out, always=True)
    assert np.array_equal(out[:n], target)


COMMANDS = [
    np.full(7, 0.1),  # accepted: velocity_mode
    np.full(7, 3.0),  # capped: saturated
    np.array([0.1, np.nan, 0, 0, 0, 0, 0]),  # not finite: rejected, no saturation
    np.zeros(6),  # wrong shape: rejected
    np.array([0, 0, 0, -200.0, 0, 0, 0]),  # capped, then past e1's lower limit: rejected
    np.array([0, 0, 0, 1.0, 0, 0, 0]),  # accepted
]


def _events(robot: Robot) -> list[tuple[bool, list[tuple[str, int, str]]]]:
    out = []
    for v in COMMANDS:
        n0 = len(robot.events)
        ok = robot.command_velocity("left", v, horizon=0.05)  # type: ignore[call-arg]
        out.append((ok, [(e.kind, e.joint, e.detail) for e in robot.events[n0:]]))
    return out


def test_the_simulator_and_mujoco_check_a_command_with_the_same_rules_and_events() -> None:
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter

    q0 = ARM.pose("neutral")
    q0[3] = ARM.lower[3] + 0.01  # e1 near its lower limit
    sim = _events(SimulatedBaxter({"left": q0}))
    with MujocoBaxter({"left": q0}) as robot:
        mj = _events(robot)
    assert sim == mj
    assert [ok for ok, _ in sim] == [True, True, False, False, False, True]
    assert [k for _, ev in sim for k, _, _ in ev] == [
        "velocity_mode", "saturated", "rejected", "rejected", "saturated", "rejected",
    ]  # fmt: skip
    # the plain check (the ROS adapter's) gives the same events
    plain = []
    for v in COMMANDS:
        c = check_command(q0, v, 0.05, ARM.lower, ARM.upper, ARM.velocity_limits, ARM.joint_names)
        plain.append(
            [
                (e.kind, e.joint, e.detail)
                for e in command_events(c, 0.0, "left", ARM.velocity_limits, ARM.joint_names)
            ]
        )
    assert plain[1:5] == [ev for _, ev in sim[1:5]]


def test_the_look_ahead_is_the_given_horizon_else_the_robots_else_the_last_step() -> None:
    mode = VelocityMode(0.2, [])
    assert mode.look_ahead() == 0.01
    mode.step_length(0.004)
    assert mode.look_ahead() == 0.004
    mode.horizon = 0.03
    assert mode.look_ahead() == 0.03 and mode.look_ahead(0.5) == 0.5
    with pytest.raises(InputError, match="horizon"):
        mode.look_ahead(-1.0)
    with pytest.raises(InputError, match="not below the"):
        mode.step_length(0.2)
