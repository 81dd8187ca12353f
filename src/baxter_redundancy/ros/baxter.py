"""``BaxterROS``: a real (or served) Baxter behind the :class:`~baxter_redundancy.robots.Robot` protocol.

The adapter talks to Baxter's own topics (:mod:`baxter_redundancy.ros.msgs`) through a
:class:`~baxter_redundancy.ros.transport.Transport`:

* :meth:`~BaxterROS.joint_state` reads the latest ``/robot/joint_states``, picked by the arm's joint
  names. State older than ``stale_after`` s (measured on this machine's monotonic clock from its
  arrival), or a ``/robot/state`` that reports the robot disabled, stopped (e-stop) or in error, is a
  ``stale_state`` / ``robot_stopped`` event: the adapter sends a position hold and raises
  :class:`RobotStoppedError`, which ends the closed loop.
* :meth:`~BaxterROS.command_velocity` applies the simulator's rules
  (:func:`~baxter_redundancy.sim.velocity_mode.check_command`: shape, finite, speed caps,
  limit look-ahead) before it publishes mode 2 (VELOCITY_MODE). A rejected command is never
  published: a zero-velocity command goes in its place, so the arm holds still (the simulator's
  rule) rather than running the previous command until the timeout.
* :meth:`~BaxterROS.step` waits for a monotonic deadline ``dt`` after the previous one; a late step is
  an overrun (:attr:`~BaxterROS.timing`; one later than half the command timeout, when the robot may
  have timed out, is also an ``overrun`` event).
* :meth:`~BaxterROS.start` (or entering the ``with`` block) publishes the command timeout (latched),
  waits for the joint states and the robot state, and checks that the robot is enabled (it enables it
  only with ``enable=True``). :meth:`~BaxterROS.close` (leaving the block by any path: the end, an
  exception, Ctrl-C) sends a position hold at the current angles, as ``baxter_interface``'s
  ``Limb.exit_control_mode`` does.

Example (the sim node or the robot on $ROS_MASTER_URI)::

    from baxter_redundancy.ros import BaxterROS, RospyTransport
    with BaxterROS(RospyTransport(), arms=("left",)) as robot:
        res = loop.run(robot, controller, trajectory)
"""

from __future__ import annotations

import threading
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import BaxterRedundancyError, InputError
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Event, JointState, Robot, positive_real
from baxter_redundancy.robots.velocity_mode import check_speed_limits
from baxter_redundancy.ros import msgs
from baxter_redundancy.ros.transport import RosConnectionError, Transport
from baxter_redundancy.sim.velocity_mode import check_command, command_events

STALE_AFTER = 0.1  # s: joint state older than this stops the run (10 periods of the 100 Hz state)
OVERRUN_EVENT = 0.5  # a step later than this fraction of the command timeout is also an ``overrun`` event
HOLD_REPEATS = 3  # the exit hold is published this many times, 10 ms apart
SDK_SPEED_RATIO = 0.3  # the position-mode speed ratio baxter_interface documents as the default


class RobotStoppedError(BaxterRedundancyError, RuntimeError):
    """The robot cannot be driven on: stale joint state, disabled, e-stop, or not enabled at start-up."""


class Timing(NamedTuple):
    """The timing of a run: steps, overruns, the worst lateness (s), the measured step periods (s), and
    the oldest joint state (s since its arrival) that a read returned."""

    steps: int
    overruns: int
    worst_late: float
    periods: NDArray[np.float64]
    worst_state_age: float


class _Latest:
    __slots__ = ("q", "t", "v")

    def __init__(self, q: NDArray[np.float64], v: NDArray[np.float64], t: float) -> None:
        self.q, self.v, self.t = q, v, t


class BaxterROS(Robot):
    """Baxter over ROS 1 (joint-velocity mode), as a :class:`~baxter_redundancy.robots.Robot`.

    Args:
        transport: where the messages go (:class:`~baxter_redundancy.ros.RospyTransport`,
            :class:`~baxter_redundancy.ros.RoslibpyTransport`, or a dry run).
        arms: the arms to drive: names (``("left",)``) or ``{name: Arm}`` models (default: both arms).
        timeout: the command timeout (s) published to ``joint_command_timeout`` at start-up (0.2: Baxter's).
        stale_after: joint state older than this (s) stops the run.
        horizon: look-ahead (s) of the limit check of a command (default: the last step's dt, 0.01 before).
        enable: enable the robot at start-up if it is not (default: refuse to start).
        wait: seconds to wait at start-up for the joint states, the robot state and the command subscriber.
        own_transport: close the transport in :meth:`close`.

    Raises:
        InputError: an unknown arm, a model whose joints are not that arm's (by name, in order), a
            model without a speed limit on every joint, a timeout /
            stale_after / horizon / wait not a finite number > 0.
    """

    def __init__(
        self,
        transport: Transport,
        arms: Sequence[str] | Mapping[str, Arm] = _baxter.SIDES,
        *,
        timeout: float = _baxter.ROBOT.command_timeout,  # type: ignore[assignment]
        stale_after: float = STALE_AFTER,
        horizon: float | None = None,
        enable: bool = False,
        wait: float = 5.0,
        own_transport: bool = False,
    ) -> None:
        models = dict(arms) if isinstance(arms, Mapping) else {a: _baxter.arm(a) for a in arms}
        for a in models:
            if a not in _baxter.SIDES:
                raise InputError(f"unknown arm {a!r}; expected one of {', '.join(_baxter.SIDES)}")
        if not models:
            raise InputError("arms is empty: name at least one of left, right")
        for a, m in models.items():  # the commands are capped at these before they are published
            if not isinstance(m, Arm):
                raise InputError(f"arms[{a!r}] must be an Arm, got {type(m).__name__}")
            want = tuple(_baxter.arm(a).joint_names)
            if tuple(m.joint_names) != want:  # its commands would name joints the limb does not have
                raise InputError(
                    f"arms[{a!r}] has the joints {', '.join(m.joint_names)}, not Baxter's {a} arm's "
                    f"({', '.join(want)}): the adapter reads and commands the {a} limb by these names"
                )
            check_speed_limits(a, m)
        self._t = transport
        self._models = models
        self.timeout = positive_real(timeout, "timeout", "s")
        self.stale_after = positive_real(stale_after, "stale_after", "s")
        self.horizon = None if horizon is None else positive_real(horizon, "horizon", "s")
        self.wait = positive_real(wait, "wait", "s")
        self.enable = bool(enable)
        self.own_transport = own_transport
        self._lim = {
            a: (np.asarray(m.lower), np.asarray(m.upper), np.asarray(m.velocity_limits))
            for a, m in models.items()
        }
        self._names = {a: list(m.joint_names) for a, m in models.items()}
        self._latest: dict[str, _Latest | None] = dict.fromkeys(models)
        self._index: dict[str, Any] = {}
        self._index_names: tuple[str, ...] | None = None
        self._robot_state: dict[str, Any] | None = None
        self._events: list[Event] = []
        self._lock = threading.Lock()
        self._pub: dict[str, Any] = {}
        self._ratio_pub: dict[str, Any] = {}
        self._velocity_mode = dict.fromkeys(models, False)
        self._commanded = dict.fromkeys(models, False)
        self._next_dt = 0.01
        self._deadline: float | None = None
        self._t0 = transport.clock()
        self._started = self._closed = False
        self._stopped: str | None = None
        self._steps = self._overruns = 0
        self._worst_late = self._worst_age = 0.0
        self._periods: list[float] = []
        self._last_step: float | None = None
        self.record_periods = 100_000  # at most this many periods kept for :attr:`timing`

    # ---- start and stop ---------------------------------------------------------------
    def __enter__(self) -> BaxterROS:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Advertise, set the timeout, wait for state, check (or, if asked, make) the robot enabled.

        Raises:
            RosConnectionError: no joint states or robot state within ``wait`` s, or no subscriber to
                the joint commands (nothing would execute them).
            RobotStoppedError: the robot is disabled (and ``enable`` is False), stopped (e-stop) or in
                error, or does not become enabled within ``wait`` s.
        """
        if self._started:
            return
        self._started = True
        tr = self._t
        for a in self._models:
            self._pub[a] = tr.advertise(msgs.joint_command_topic(a), msgs.TYPES["command"])
            self._ratio_pub[a] = tr.advertise(msgs.speed_ratio_topic(a), msgs.TYPES["float64"], latch=True)
            tr.advertise(msgs.timeout_topic(a), msgs.TYPES["float64"], latch=True)({"data": self.timeout})
        enable_pub = tr.advertise(msgs.SET_SUPER_ENABLE, msgs.TYPES["bool"])
        tr.subscribe(msgs.JOINT_STATES, msgs.TYPES["joint_states"], self._on_joint_states)
        tr.subscribe(msgs.ROBOT_STATE, msgs.TYPES["state"], self._on_robot_state)
        try:
            self._wait_for(lambda: all(v is not None for v in self._latest.values()), msgs.JOINT_STATES)
            self._wait_for(lambda: self._robot_state is not None, msgs.ROBOT_STATE)
            for a in self._models:
                if not tr.wait_for_subscribers(msgs.joint_command_topic(a), self.wait):
                    raise RosConnectionError(
                        f"nobody subscribes to {msgs.joint_command_topic(a)} on {tr.where} within {self.wait:g} s: "
                        "is the robot (or the sim node) running on this master?"
                    )
            rs = self._robot_state or {}
            if rs.get("stopped") or rs.get("error"):
                raise RobotStoppedError(
                    f"{msgs.ROBOT_STATE} says stopped={rs.get('stopped')} error={rs.get('error')} "
                    f"(estop_button={rs.get('estop_button')}): release the e-stop and reset the robot first"
                )
            if not rs.get("enabled"):
                if not self.enable:
                    raise RobotStoppedError(
                        f"the robot is not enabled ({msgs.ROBOT_STATE} enabled=false): enable it "
                        "(`rosrun baxter_tools enable_robot.py -e`) or pass enable=True (--enable)"
                    )
                enable_pub({"data": True})
                self._wait_for(lambda: bool((self._robot_state or {}).get("enabled")), "enabled robot")
        except BaseException:
            self._close_transport()
            raise

    def _wait_for(self, ready: Any, what: str) -> None:
        tr = self._t
        end = tr.clock() + self.wait
        while not ready():
            if tr.clock() > end:
                raise RosConnectionError(
                    f"no {what} within {self.wait:g} s on {tr.where}: is the robot (or `baxter-redundancy "
                    "sim-node`) running on this master?"
                )
            tr.sleep_until(tr.clock() + 0.005)

    def close(self) -> None:
        """Send a position hold at the current angles on each arm (once), then let go of the transport."""
        if self._closed or not self._started:
            return
        self._closed = True
        try:
            for _ in range(HOLD_REPEATS):
                self._hold_all()
                self._t.sleep_until(self._t.clock() + 0.01)
        finally:
            self._close_transport()

    def _close_transport(self) -> None:
        if self.own_transport:
            self._t.close()

    def _hold_all(self) -> None:
        for a, pub in self._pub.items():
            s = self._latest[a]
            if s is not None:
                pub({"mode": msgs.POSITION_MODE, "command": s.q.tolist(), "names": self._names[a]})

    def _stop(self, arm: str, kind: str, detail: str) -> RobotStoppedError:
        if self._stopped is None:
            self._stopped = detail
            self._events.append(Event(self.time, arm, kind, -1, detail))
            self._hold_all()
        return RobotStoppedError(self._stopped)

    # ---- incoming -----------------------------------------------------------------
    def _on_joint_states(self, m: dict[str, Any]) -> None:
        t = self._t.clock()
        names = tuple(m.get("name", ()))
        if names != self._index_names:
            idx = {}
            for a, jn in self._names.items():
                try:
                    idx[a] = np.array([names.index(n) for n in jn])
                except ValueError:
                    idx[a] = None  # this message does not carry the arm: ignore it for the arm
            self._index, self._index_names = idx, names
        pos = np.asarray(m.get("position", ()), dtype=np.float64)
        vel = np.asarray(m.get("velocity", ()), dtype=np.float64)
        for a, ix in self._index.items():
            if ix is None or pos.shape[0] != len(names):
                continue
            v = vel[ix] if vel.shape[0] == len(names) else np.zeros(len(ix))
            if not (np.isfinite(pos[ix]).all() and np.isfinite(v).all()):
                continue  # not a state (the limit check would compare NaN): the last one ages, then stale
            self._latest[a] = _Latest(pos[ix], v, t)  # one assignment: readers see old or new

    def _on_robot_state(self, m: dict[str, Any]) -> None:
        self._robot_state = m

    def _fresh(self, arm: str) -> _Latest:
        if arm not in self._models:
            raise InputError(f"unknown arm {arm!r}; expected one of {', '.join(self._models)}")
        if not self._started:
            raise InputError("BaxterROS is not started: use it in a `with` block (or call start())")
        if self._stopped is not None:
            raise RobotStoppedError(self._stopped)
        s = self._latest[arm]
        assert s is not None  # start() waited for it
        age = self._t.clock() - s.t
        if age > self._worst_age:
            self._worst_age = age
        if age > self.stale_after:
            raise self._stop(
                arm,
                "stale_state",
                f"{msgs.JOINT_STATES} is {age:.3f} s old (bound {self.stale_after:g} s): the robot's state "
                "stopped arriving; position hold sent",
            )
        rs = self._robot_state or {}
        if not rs.get("enabled", True) or rs.get("stopped") or rs.get("error"):
            raise self._stop(
                arm,
                "robot_stopped",
                f"{msgs.ROBOT_STATE} says enabled={rs.get('enabled')} stopped={rs.get('stopped')} "
                f"error={rs.get('error')}: the robot stopped; position hold sent",
            )
        return s

    # ---- protocol -----------------------------------------------------------------
    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self._models)

    @property
    def time(self) -> float:
        """Seconds on this machine's monotonic clock since the adapter was made."""
        return self._t.clock() - self._t0

    @property
    def events(self) -> list[Event]:
        return self._events

    def model(self, arm: str) -> Arm:
        """The kinematic model of ``arm``.

        Raises:
            InputError: an arm the adapter does not drive.
        """
        try:
            return self._models[arm]
        except (KeyError, TypeError):  # (a list is no arm's name)
            raise InputError(f"unknown arm {arm!r}; expected one of {', '.join(self._models)}") from None

    @property
    def stopped(self) -> str | None:
        """Why the robot was stopped (None while it runs)."""
        return self._stopped

    def joint_state(self, arm: str) -> JointState:
        """The latest measured joint state of ``arm`` (time: :attr:`time` at its arrival).

        Raises:
            RobotStoppedError: the state is stale or the robot stopped (an event is recorded, a hold sent).
        """
        s = self._fresh(arm)
        return JointState(s.q.copy(), s.v.copy(), s.t - self._t0)

    def command_velocity(self, arm: str, qdot: ArrayLike, horizon: float | None = None) -> bool:
        """Check a joint-velocity command (n,) (rad/s) by the simulator's rules, then publish it (mode 2).

        The joint limits are checked over the horizon from the latest state's posture advanced by its
        measured velocity over the state's age (up to ``stale_after``): where the arm is now.

        Returns False (with a ``rejected`` event) when the rules reject it: it is not published, a
        zero-velocity command goes instead.

        Raises:
            InputError: ``qdot`` not real numbers, an invalid horizon.
            RobotStoppedError: the state is stale or the robot stopped.
        """
        s = self._fresh(arm)
        h = positive_real(horizon, "horizon", "s") if horizon is not None else (self.horizon or self._next_dt)
        lo, hi, vmax = self._lim[arm]
        # the state is up to stale_after old: the limits are checked from where its measured velocity has
        # taken the arm since (the one posture the robot can be in now), not from where it was then
        age = max(0.0, self._t.clock() - s.t)
        q_now = s.q + s.v * age if np.all(np.isfinite(s.v)) else s.q
        check = check_command(q_now, qdot, h, lo, hi, vmax, self._names[arm])
        self._events.extend(command_events(check, self.time, arm, vmax, self._names[arm]))
        cmd = check.command if check.accepted else None
        pub = self._pub[arm]
        if cmd is None:
            pub(
                {
                    "mode": msgs.VELOCITY_MODE,
                    "command": [0.0] * len(self._names[arm]),
                    "names": self._names[arm],
                }
            )
            return False
        pub({"mode": msgs.VELOCITY_MODE, "command": cmd.tolist(), "names": self._names[arm]})
        if not self._velocity_mode[arm]:
            self._velocity_mode[arm] = True
            self._events.append(Event(self.time, arm, "velocity_mode", -1, "entered joint-velocity mode"))
        return True

    def step(self, dt: float) -> None:
        """Wait until ``dt`` s after the previous step's deadline (monotonic clock); record an overrun.

        A step that starts past its deadline does not wait; the next deadline is then counted from now
        (no burst of short steps to catch up).

        Raises:
            InputError: ``dt`` not a finite number > 0 or not below the command timeout.
        """
        dt = positive_real(dt, "dt", "s")
        if dt >= self.timeout:
            raise InputError(
                f"dt = {dt} s is not below the {self.timeout} s command timeout: every step would time out"
            )
        self._next_dt = dt
        tr = self._t
        now = tr.clock()
        if self._deadline is None:
            self._deadline = now
        self._deadline += dt
        late = now - self._deadline
        if late > 0:
            self._overruns += 1
            self._worst_late = max(self._worst_late, late)
            if late > dt:
                self._events.append(
                    Event(
                        self.time,
                        "",
                        "overrun",
                        -1,
                        f"control step {late * 1e3:.1f} ms late (period {dt * 1e3:g} ms)",
                    )
                )
            self._deadline = now
        else:
            tr.sleep_until(self._deadline)
        t = tr.clock()
        if self._last_step is not None and len(self._periods) < self.record_periods:
            self._periods.append(t - self._last_step)
        self._last_step = t
        self._steps += 1

    @property
    def timing(self) -> Timing:
        """Steps, overruns, the worst lateness (s), the measured step periods (s), the oldest state read (s)."""
        return Timing(self._steps, self._overruns, self._worst_late, np.array(self._periods), self._worst_age)

    def move_to(
        self, arm: str, q: ArrayLike, speed: float = 0.3, tolerance: float = 1e-3, dt: float = 0.01
    ) -> None:
        """Drive ``arm`` to the joint angles ``q`` (n,) in the robot's position mode, each joint at most
        ``speed`` rad/s; for getting a run's start posture.

        As ``baxter_interface``'s ``move_to_joint_positions`` does: the speed ratio
        (``/robot/limb/<side>/set_speed_ratio``) is set to ``speed`` over the arm's fastest joint
        limit, and the target is sent in ``POSITION_MODE`` every ``dt`` s until every joint is within
        ``tolerance`` rad; the ratio is then set back to the SDK's default 0.3. The arm then holds the
        target (position mode has no timeout).

        Raises:
            InputError: an unknown arm, the adapter not started, a bad speed, tolerance or dt.
            JointLimitError: ``q`` outside the limits. RobotStoppedError: the robot stopped on the way.
            RosConnectionError: not there within the time of the move at the ratio's speeds plus 10 s.
        """
        target = self.model(arm).check(q)  # InputError: an unknown arm
        if not self._started:
            raise InputError("BaxterROS is not started: use it in a `with` block (or call start())")
        speed = positive_real(speed, "speed", "rad/s")
        tolerance = positive_real(tolerance, "tolerance", "rad")
        dt = positive_real(dt, "dt", "s")
        if not np.all(np.isfinite(target)):
            raise InputError(f"move_to: the target of the {arm} arm is not finite")
        _, _, vmax = self._lim[arm]
        ratio = min(1.0, speed / float(np.max(vmax)))
        self._ratio_pub[arm]({"data": ratio})
        d0 = float(np.max(np.abs(target - self.joint_state(arm).position)))
        end = self.time + d0 / (ratio * float(np.min(vmax))) + 10.0
        pub = self._pub[arm]
        command = {"mode": msgs.POSITION_MODE, "command": target.tolist(), "names": self._names[arm]}
        try:
            while True:
                e = target - self.joint_state(arm).position  # (a stale state or a stopped robot raises)
                if float(np.max(np.abs(e))) <= tolerance:
                    break
                if self.time > end:
                    raise RosConnectionError(
                        f"move_to: {arm} arm not within {tolerance:g} rad of the target in time"
                    )
                pub(command)
                self.step(dt)
        finally:
            self._ratio_pub[arm]({"data": SDK_SPEED_RATIO})
        self._deadline = None
        self._velocity_mode[arm] = False  # the run that follows records its own velocity_mode event
