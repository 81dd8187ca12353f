"""Joint-velocity mode, written once for every backend (Baxter's rules, thesis §1.3).

Every backend checks a command before it leaves with this module: the kinematic simulator
(:class:`~baxter_redundancy.sim.SimulatedRobot`), MuJoCo (:class:`~baxter_redundancy.mujoco.MujocoRobot`)
and the ROS adapter. It sits below both backends (``robots``), so neither imports the other for it.

* :class:`VelocityRules`: a robot's rules as data (the command timeout; who and where from).
* :func:`check_command`: the plain check of one command against an arm's limits: finite,
  of the right shape, each joint speed capped at its maximum (Table 1.4), and rejected whole
  if any joint would pass its limit within the look-ahead ``horizon``; :func:`command_events`
  its events. The ROS adapter calls them before it publishes.
* :class:`VelocityMode`: the rules with their state and events, per arm (:class:`ArmMode`):
  the command's conversion (:func:`as_command`) and look-ahead (the robot's ``horizon``, else the
  last step's dt), entering velocity mode, the accepted (capped) command, the command timeout
  after which the arm holds its angles, the check of a step's length against the timeout, and
  the ``saturated``, ``rejected``, ``velocity_mode`` and ``timeout`` events. The simulated
  backends both keep one.
* :func:`scale_within`: a command scaled (the whole vector, its direction kept) within speeds
  below the caps (MuJoCo's servo margin).
* :func:`arm_arguments`: a backend's ``arms``, ``q0`` and ``rules`` arguments, checked.

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.robots.velocity_mode import check_command
    >>> arm = br.baxter.left_arm()
    >>> c = check_command(arm.pose("neutral"), np.full(7, 3.0), 0.01, arm.lower, arm.upper,
    ...                   arm.velocity_limits, arm.joint_names)
    >>> c.accepted, float(c.command[0]), c.saturated
    (True, 2.0, 0)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.chain import as_real
from baxter_redundancy.robots import _command_kernels as _k
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.description import robot as _description
from baxter_redundancy.robots.robot import Event, Robot, positive_real

__all__ = [
    "DEFAULT_TIMEOUT",
    "ArmMode",
    "CommandCheck",
    "VelocityMode",
    "VelocityModeRobot",
    "VelocityRules",
    "arm_arguments",
    "as_command",
    "check_command",
    "check_speed_limits",
    "command_events",
    "rules_of",
    "scale_within",
    "start_pose",
]

DEFAULT_TIMEOUT = 0.2  # s: a generic arm's command timeout (Baxter's 5 Hz rule, thesis §1.3)
FIRST_HORIZON = 0.01  # s: the look-ahead before the first step (when the robot has no horizon)


def _seconds(value: float, name: str) -> float:
    return positive_real(value, name, "s")  # refuses str, bool, complex, non-finite, <= 0


@dataclass(frozen=True)
class VelocityRules:
    """The velocity-mode rules of a robot, as data.

    Attributes:
        timeout: the command timeout (s), finite and > 0: an arm whose command is not renewed within
            it leaves velocity mode and holds its angles.
        robot: who the rules are (named in messages), e.g. ``"Baxter"``.
        source: where the figures come from (for the record).
    """

    timeout: float = DEFAULT_TIMEOUT
    robot: str = "the robot"
    source: str = "generic velocity mode (Baxter's rules, thesis §1.3)"

    def __post_init__(self) -> None:
        object.__setattr__(self, "timeout", _seconds(self.timeout, "timeout"))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> VelocityRules:
        """Rules from a mapping (``{"timeout": 0.2, ...}``, e.g. a TOML table).

        Raises:
            InputError: an unknown key or a bad value.
        """
        unknown = set(data) - {"timeout", "robot", "source"}
        if unknown:
            raise InputError(
                f"unknown velocity-mode rule(s) {sorted(unknown)}; expected timeout, robot, source"
            )
        return cls(**dict(data))

    def to_json(self) -> dict[str, Any]:
        """The rules as JSON-ready data (for run metadata)."""
        return {"timeout": self.timeout, "robot": self.robot, "source": self.source}


def start_pose(arm: Arm) -> NDArray[np.float64]:
    """An arm's default start posture (rad), (n,): its ``neutral`` pose, else the named pose of the
    largest manipulability (iiwa14's ``ready``, not its stretched-out ``zeros``), else the middle of
    its joint range."""
    if "neutral" in arm.poses:
        return np.asarray(arm.pose("neutral"), dtype=np.float64)
    if arm.poses:
        best = max(arm.poses, key=lambda p: float(arm.manipulability(arm.pose(p), check_limits=False)))
        return np.asarray(arm.pose(best), dtype=np.float64)
    return 0.5 * (np.asarray(arm.lower) + np.asarray(arm.upper))


def rules_of(arms: Arm | Mapping[str, Arm]) -> VelocityRules:
    """The velocity-mode rules of the arms' robot, from its description.

    The timeout is :attr:`RobotDescription.command_timeout
    <baxter_redundancy.robots.description.RobotDescription.command_timeout>` with its source (Baxter:
    0.2 s, thesis §1.3), or :data:`~baxter_redundancy.robots.description.DEFAULT_COMMAND_TIMEOUT` (0.2 s) where the description gives none (every URDF
    arm, Sawyer's included). Arms of several robots in one simulator share the shortest of their timeouts
    (the strictest rule).

    Args:
        arms: an arm, or ``{name: Arm}``.

    Example:
        >>> import baxter_redundancy as br
        >>> rules_of(br.baxter.left_arm()).timeout, rules_of(br.panda.arm()).source[:8]
        (0.2, 'default:')
    """
    models = [arms] if isinstance(arms, Arm) else list(dict(arms).values())
    robots = list(dict.fromkeys(str(a.robot) for a in models))
    found = sorted((*_description(r).timeout, r) for r in robots)
    timeout, source, _ = found[0]
    return VelocityRules(timeout, " and ".join(robots) or "the robot", source)


def check_speed_limits(name: str, arm: Arm) -> None:
    """Refuse an arm without a finite speed limit > 0 on every joint: every command is capped at them.

    Raises:
        InputError: naming the arm and the joints without a limit (a URDF with no ``<limit velocity>``,
            or 0, reads as inf).
    """
    vmax = np.asarray(arm.velocity_limits, dtype=np.float64)
    bad = [j for j, v in zip(arm.joint_names, vmax, strict=True) if not (np.isfinite(v) and v > 0)]
    if bad:
        raise InputError(
            f"arm {name!r} has no speed limit for {', '.join(bad)} (its description gives none: no URDF "
            "<limit velocity>, or 0): velocity mode caps every command at each joint's limit; give "
            "velocity_limits= (rad/s) to Arm.from_urdf"
        )


def arm_arguments(
    arms: Arm | Mapping[str, Arm],
    q0: ArrayLike | Mapping[str, ArrayLike] | None,
    rules: VelocityRules | Mapping[str, Any] | None,
) -> tuple[dict[str, Arm], dict[str, NDArray[np.float64]], VelocityRules]:
    """A backend's arguments, checked: ``({name: Arm}, {name: start angles (n,) (rad)}, rules)``.

    Args:
        arms: the arm, or ``{name: Arm}`` (a single arm is named by ``arm.name``).
        q0: one (n,) array for a single arm, or ``{name: q}`` (default: :func:`start_pose`).
        rules: a :class:`VelocityRules`, a mapping of its fields, or None (the robot's own, from its
            description: :func:`rules_of`).

    Raises:
        InputError: no arm or not Arms, an arm without a finite speed limit > 0 on every joint (the
            commands are capped at them), an unknown arm in q0, bad rules, a q0 that is not n real numbers.
        JointLimitError: a start posture outside the limits.
    """
    try:
        models = {arms.name: arms} if isinstance(arms, Arm) else dict(arms)
    except (TypeError, ValueError):  # None, a list of Arms, ...
        models = {}
    if not models or not all(isinstance(m, Arm) for m in models.values()):
        raise InputError("arms must be an Arm or a non-empty mapping of names to Arms")
    for name, model in models.items():  # every command is capped at these: an arm without one is refused
        check_speed_limits(name, model)
    if q0 is None:
        q0 = {}
    elif not isinstance(q0, Mapping):
        if len(models) != 1:
            raise InputError(f"q0 must be a mapping {{name: q}} for the arms {sorted(models)}")
        q0 = {next(iter(models)): q0}
    q0 = dict(q0)
    unknown = set(q0) - set(models)
    if unknown:
        raise InputError(f"unknown arm(s) {sorted(unknown)}; expected {sorted(models)}")
    if rules is None:
        rules = rules_of(models)
    elif not isinstance(rules, VelocityRules):
        rules = VelocityRules.from_mapping(rules)
    start = {
        name: np.asarray(model.check(q0[name] if name in q0 else start_pose(model)), dtype=np.float64)
        for name, model in models.items()
    }  # InputError, JointLimitError
    return models, start, rules


class CommandCheck(NamedTuple):
    """The outcome of :func:`check_command`.

    Attributes:
        accepted: whether the command may be sent.
        command: the speed-capped command (n,) (rad/s); zeros when rejected.
        saturated: index of the first joint whose speed was capped, or -1.
        joint: index of the joint that got the command rejected, or -1 (also for a wrong shape).
        reason: '' when accepted, else one sentence naming the joint, the value and the rule.
    """

    accepted: bool
    command: NDArray[np.float64]
    saturated: int
    joint: int
    reason: str


def as_command(qdot: ArrayLike) -> NDArray[np.float64]:
    """A command as real numbers (any shape: the shape is a rule of the check, not an error).

    Raises:
        InputError: ``qdot`` not real numbers (a string, a boolean, a complex value: numpy would
            drop an imaginary part with only a warning): a programming error, not a rejection.
    """
    if type(qdot) is np.ndarray and qdot.dtype == np.float64:  # the loop's case, already real
        return qdot
    return as_real(qdot, "qdot")


def _shape_reason(expected: tuple[int, ...], got: tuple[int, ...]) -> str:
    return f"command must have shape {expected}, got {got}"


def _finite_reason(name: str, value: float) -> str:
    return f"{name} velocity is {value}: commands must be finite"


def _limit_reason(name: str, qn: float, lo: float, hi: float, h: float) -> str:
    if not np.isfinite(qn):  # the angle (or a limit) is not a number: nothing can be checked
        return f"{name} would reach {qn} rad: the angle is not finite, so no command is safe"
    return f"{name} would reach {qn:.6g} rad outside [{lo:.6g}, {hi:.6g}] within {h:.3g} s"


def _saturated_detail(name: str, vmax: float) -> str:
    return f"{name} speed capped at {vmax} rad/s"


def check_command(
    q: ArrayLike,
    qdot: ArrayLike,
    horizon: float,
    lower: ArrayLike,
    upper: ArrayLike,
    velocity_limits: ArrayLike,
    joint_names: Sequence[str] | None = None,
) -> CommandCheck:
    """Check a joint-velocity command ``qdot`` (n,) (rad/s) at ``q`` (n,) (rad) over ``horizon`` (s).

    Args:
        q: the joint angles now (rad), (n,).
        qdot: the command (rad/s), (n,).
        horizon: the look-ahead (s) of the limit check, > 0.
        lower, upper: the joint limits (rad), (n,).
        velocity_limits: the maximum joint speeds (rad/s), (n,).
        joint_names: names for the messages (default ``joint 0`` ...).

    Returns:
        A :class:`CommandCheck`: rejected when ``qdot`` has the wrong shape or a non-finite
        value, or when the capped command would carry a joint outside ``[lower, upper]``
        within ``horizon``; each speed is capped at its maximum.

        A ``q`` that is not finite (a NaN angle) rejects every command: nothing can be checked.

    Raises:
        InputError: ``qdot`` not real numbers (a string, a boolean, a complex value), ``horizon``
            not a finite real number of seconds > 0 (a NaN, 0 or negative look-ahead would pass a
            command that carries a joint past its limit), ``q`` not a vector (n,) of real numbers, or
            ``lower``, ``upper``, ``velocity_limits`` not of ``q``'s shape.
    """
    h = _seconds(horizon, "horizon")
    qa = np.ascontiguousarray(as_real(q, "q"))
    if qa.ndim != 1:
        raise InputError(f"q must be the joint angles (n,), got shape {qa.shape}")
    v = as_real(qdot, "qdot")

    def name(j: int) -> str:  # only for a rejection's message; a short list of names: the rest by index
        return str(joint_names[j]) if joint_names is not None and j < len(joint_names) else f"joint {j}"

    # the kernel reads every limit at q's indices: a shorter array (or one number) would be read past its end
    lo, hi, vmax = (
        np.ascontiguousarray(as_real(a, what))
        for a, what in ((lower, "lower"), (upper, "upper"), (velocity_limits, "velocity_limits"))
    )
    for a, what in ((lo, "lower"), (hi, "upper"), (vmax, "velocity_limits")):
        if a.shape != qa.shape:
            raise InputError(f"{what} must have q's shape {qa.shape} (one per joint), got {a.shape}")
    zero = np.zeros_like(qa)
    if v.shape != qa.shape:
        return CommandCheck(False, zero, -1, -1, _shape_reason(qa.shape, v.shape))
    cmd = np.empty_like(qa)
    status, j, sat = _k.check_command(qa, np.ascontiguousarray(v, dtype=np.float64), lo, hi, vmax, h, cmd)
    if status == _k.NOT_FINITE:
        return CommandCheck(False, zero, -1, j, _finite_reason(name(j), v[j]))
    if status == _k.PAST_LIMIT:
        return CommandCheck(False, zero, sat, j, _limit_reason(name(j), qa[j] + cmd[j] * h, lo[j], hi[j], h))
    return CommandCheck(True, cmd, sat, -1, "")


def command_events(
    check: CommandCheck, t: float, arm: str, velocity_limits: ArrayLike, joint_names: Sequence[str]
) -> list[Event]:
    """The events of a checked command, as :class:`VelocityMode` records them: ``saturated`` (a speed
    was capped; not for a non-finite command) then ``rejected`` (naming the joint and the rule)."""
    out = []
    if check.saturated >= 0:
        j = check.saturated
        vmax = np.asarray(velocity_limits, dtype=np.float64)
        out.append(Event(t, arm, "saturated", j, _saturated_detail(joint_names[j], vmax[j])))
    if not check.accepted:
        out.append(Event(t, arm, "rejected", check.joint, check.reason))
    return out


def scale_within(qdot: NDArray[np.float64], speeds: NDArray[np.float64]) -> NDArray[np.float64]:
    """``qdot`` (n,) (rad/s) scaled (one factor, its direction kept) until every joint is within
    ``speeds`` (n,) (rad/s); ``qdot`` itself when it already is."""
    with np.errstate(divide="ignore"):
        scale = float(np.min(np.where(qdot != 0.0, speeds / np.abs(qdot), np.inf), initial=1.0))
    return qdot * scale if scale < 1.0 else qdot


class ArmMode:
    """The velocity-mode state of one arm (a backend may add its own slots in a subclass).

    Attributes:
        arm: the kinematic model (limits, speeds, joint names).
        lower, upper, vmax: its limits (rad) and maximum speeds (rad/s), (n,).
        qdot: the accepted command now running (n,) (rad/s), 0 when holding.
        velocity_mode: whether the arm is in velocity mode.
        last_command: robot time (s) of the last accepted command (-inf before the first).
    """

    __slots__ = ("arm", "last_command", "lower", "qdot", "upper", "velocity_mode", "vmax")

    def __init__(self, arm: Arm) -> None:
        self.arm = arm
        self.lower = np.asarray(arm.lower)
        self.upper = np.asarray(arm.upper)
        self.vmax = np.asarray(arm.velocity_limits)
        self.qdot = np.zeros(arm.n)
        self.velocity_mode = False
        self.last_command = -np.inf


class VelocityMode:
    """The rules of Baxter's joint-velocity mode, applied to :class:`ArmMode` states.

    Args:
        timeout: the command timeout (s) (0.2 on the real robot), validated by the caller.
        events: the list the events are appended to (the backend's ``events``).
        horizon: the look-ahead (s) of the limit check of a command, finite and > 0; None uses
            the duration of the last step (:meth:`step_length`; 0.01 s before the first).

    Raises:
        InputError: a horizon that is not a finite real number of seconds > 0.
    """

    __slots__ = ("_horizon", "events", "next_dt", "timeout")

    def __init__(self, timeout: float, events: list[Event], horizon: float | None = None) -> None:
        self.timeout = timeout
        self.events = events
        self.horizon = horizon
        self.next_dt = FIRST_HORIZON  # s: the last step's dt, the default look-ahead

    @property
    def horizon(self) -> float | None:
        """The look-ahead (s) of the limit check of a command (None: the last step's dt)."""
        return self._horizon

    @horizon.setter
    def horizon(self, value: float | None) -> None:
        self._horizon = None if value is None else _seconds(value, "horizon")

    def look_ahead(self, horizon: float | None = None) -> float:
        """The look-ahead (s) of one command: ``horizon`` (checked), else the robot's, else the last step's dt.

        Raises:
            InputError: ``horizon`` not a finite real number of seconds > 0.
        """
        if horizon is not None:
            return _seconds(horizon, "horizon")  # a float > 0 takes its fast path
        return self._horizon if self._horizon is not None else self.next_dt

    def step_length(self, dt: float, robot: str = "the robot") -> float:
        """``dt`` (s) of a step, checked against the timeout; it becomes the default look-ahead.

        Raises:
            InputError: ``dt`` not a finite real number of seconds > 0, or not below the command
                timeout (a step that long would time the arm out every time).
        """
        dt = _seconds(dt, "dt")
        if dt >= self.timeout:
            raise InputError(
                f"dt = {dt} s is not below the {self.timeout} s command timeout: {robot} stops an arm "
                "whose command is not renewed within the timeout, so every step would time out"
            )
        self.next_dt = dt
        return dt

    def command(
        self,
        s: ArmMode,
        name: str,
        q: NDArray[np.float64],
        qdot: ArrayLike,
        horizon: float | None,
        t: float,
    ) -> bool:
        """Check and apply the command ``qdot`` at ``q`` over ``horizon`` (s; see :meth:`look_ahead`), at ``t``.

        Accepted: the capped command becomes ``s.qdot`` (a ``saturated`` event if a speed was
        capped; ``velocity_mode`` on entering it). Rejected (wrong shape, not finite, past a
        limit): ``s.qdot`` is zero, the arm holds still, and a ``rejected`` event names the joint.

        Raises:
            InputError: ``qdot`` not real numbers, or an invalid ``horizon`` (errors of the caller,
                not rejections).
        """
        v = as_command(qdot)
        h = self.look_ahead(horizon)
        if v.shape != q.shape:
            self.reject(s, name, -1, _shape_reason(q.shape, v.shape), t)
            return False
        cmd = np.empty_like(q)
        status, j, sat = _k.check_command(q, v, s.lower, s.upper, s.vmax, float(h), cmd)
        if status == _k.NOT_FINITE:
            self.reject(s, name, j, _finite_reason(s.arm.joint_names[j], v[j]), t)
            return False
        if sat >= 0:
            self.events.append(
                Event(t, name, "saturated", sat, _saturated_detail(s.arm.joint_names[sat], s.vmax[sat]))
            )
        if status == _k.PAST_LIMIT:
            detail = _limit_reason(s.arm.joint_names[j], q[j] + cmd[j] * h, s.lower[j], s.upper[j], h)
            self.reject(s, name, j, detail, t)
            return False
        if not s.velocity_mode:
            s.velocity_mode = True
            self.events.append(Event(t, name, "velocity_mode", -1, "entered joint-velocity mode"))
        s.qdot = cmd
        s.last_command = t
        return True

    def reject(self, s: ArmMode, name: str, joint: int, detail: str, t: float) -> None:
        """Record a rejected command: no joint is commanded (``s.qdot`` = 0)."""
        s.qdot = np.zeros_like(s.qdot)
        self.events.append(Event(t, name, "rejected", joint, detail))

    def expiry(self, s: ArmMode, t_next: float) -> float | None:
        """The time (s) at which the arm's command times out before ``t_next``, or None.

        None when the arm is not in velocity mode or its command is renewed in time.
        """
        t_out = s.last_command + self.timeout
        return t_out if t_out < t_next - 1e-12 else None

    def time_out(self, s: ArmMode, name: str, t_out: float) -> None:
        """The arm leaves velocity mode at ``t_out`` (s) and holds its angles: a ``timeout`` event."""
        s.qdot = np.zeros_like(s.qdot)
        s.velocity_mode = False
        self.events.append(
            Event(t_out, name, "timeout", -1, f"no command for {self.timeout} s: holding position")
        )


class VelocityModeRobot(Robot):
    """What the simulated velocity-mode backends share (:class:`~baxter_redundancy.sim.SimulatedRobot`,
    :class:`~baxter_redundancy.mujoco.MujocoRobot`): their arms, time, events, timeout and horizon,
    and each arm's model, running command and mode.

    A subclass sets ``_arms`` (``{name: ArmMode}``), ``_t`` (s), ``_events`` and ``_mode`` (a
    :class:`VelocityMode` on ``_events``) and checks every command with ``_mode.command``.
    """

    _arms: Mapping[str, Any]
    _t: float
    _events: list[Event]
    _mode: VelocityMode

    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self._arms)

    @property
    def time(self) -> float:
        return self._t

    @property
    def events(self) -> list[Event]:
        return self._events

    @property
    def timeout(self) -> float:
        """The command timeout (s): 0.2 on the real Baxter."""
        return self._mode.timeout

    @property
    def horizon(self) -> float | None:
        """The look-ahead (s) of the joint-limit check of a command (None: the last step's dt)."""
        return self._mode.horizon

    @horizon.setter
    def horizon(self, value: float | None) -> None:
        self._mode.horizon = value  # checked: a finite real number of seconds > 0, or None

    def _get(self, arm: str) -> Any:
        try:
            return self._arms[arm]
        except (KeyError, TypeError):  # (a list is no arm's name)
            raise InputError(f"unknown arm {arm!r}; expected one of {', '.join(self._arms)}") from None

    def model(self, arm: str) -> Arm:
        """The kinematic model of ``arm``."""
        return self._get(arm).arm  # type: ignore[no-any-return]

    def commanded_velocity(self, arm: str) -> NDArray[np.float64]:
        """The accepted command now running on ``arm`` (n,) (rad/s), after speed caps (0: none)."""
        return self._get(arm).qdot.copy()  # type: ignore[no-any-return]

    def in_velocity_mode(self, arm: str) -> bool:
        """Whether ``arm`` is in velocity mode (False before the first command and after a timeout)."""
        return bool(self._get(arm).velocity_mode)
