"""The closed loop: read the joint state, compute the command, send it, step the robot.

Besides the robot's own events, the loop watches the tracking error at every step: when the
tool position error exceeds ``position_tolerance`` (or, for a pose task, the orientation
error exceeds ``orientation_tolerance``) it records a ``tracking_lost`` event whose detail
starts with the reason (see :data:`REASONS`), and ``tracking_recovered`` once both errors are
back below :data:`RECOVER_FRACTION` of their tolerances. ``Result.stats["ok"]`` is whether the
run stayed within its tolerances at every step, ``Result.stats["reason"]`` the reason of the
latest loss, the one still in force at the end if any (None when ok). The loop also records
``task_infeasible`` when the controller cannot keep the task direction within the joint
boxes (a joint clamped at a limit costs the task its rank) and ``task_feasible`` when it can again.

The written run is checked against the robot's limits: a recorded angle past a joint limit is a
``limit_exceeded`` event, a recorded executed speed past the joint's cap (the arm's velocity
limit) a ``speed_exceeded`` event, each naming the joint, its worst value and the limit (one per
joint and episode). On a robot that does not execute its commands exactly (MuJoCo, ROS) every
step is checked, also those that ``record_every`` leaves out of the written run. A physics backend can carry the arm there (a contact, an impact, the servo's
overshoot); the kinematic backend never does. Such a run is not ok: ``stats["reason"]`` is then
``exceeded`` (whatever the tracking did), ``stats["t_tracking_lost_s"]`` the earliest of the
first loss and the first breach, and ``stats["limits_exceeded"]``, ``stats["max_limit_excess_rad"]``
(< 0: the closest approach, within the limits) and ``stats["max_speed_ratio"]`` say by how much.

Example:
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control import Controller, Manipulability
    >>> from baxter_redundancy.loop import Line, run
    >>> from baxter_redundancy.sim import SimulatedBaxter
    >>> arm = br.baxter.left_arm()
    >>> q0 = arm.pose("thesis_start")
    >>> robot = SimulatedBaxter({"left": q0})
    >>> ctl = Controller(arm, Manipulability(), k1=2.0, dt=0.01)
    >>> res = run(robot, ctl, Line.along(arm, q0, "y", speed=0.05, duration=1.0))
    >>> res.max_position_error < 1e-3, len(res.t), res.stats["ok"]
    (True, 103, True)
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.control.controller import Controller
from baxter_redundancy.control.params import MIN_DT  # noqa: F401 (s; re-exported, defined with the rule of dt)
from baxter_redundancy.control.resolvers import buffer as S  # the public diagnostic slots
from baxter_redundancy.errors import InputError
from baxter_redundancy.loop.result import (
    STATUS_FALLBACK,
    STATUS_NAMES,
    STATUS_RELAXED,
    STATUS_SOLVED,
    Result,
    versions,
)
from baxter_redundancy.loop.trajectory import Trajectory
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Event, Robot, positive_real

DistanceFn = Callable[[Arm, NDArray[np.float64]], NDArray[np.float64]]
Sink = Callable[[Result], None]

POSITION_TOLERANCE = 0.01  # m: the thesis runs stay below 0.3 mm (see the README)
ORIENTATION_TOLERANCE = 0.05  # rad (about 2.9 deg), pose tasks only
RECOVER_FRACTION = 0.8  # hysteresis: recovered when both errors are below 0.8 x their tolerances
SIGMA_SINGULAR = 0.02  # smallest singular value of J below which a loss is put down to a singularity
REACH_FRACTION = 0.85  # the tool beyond this fraction of the reach bound is at the workspace boundary
MAX_STEPS = 100_000_000
REASONS = {
    "workspace": "the target is beyond the arm's reach (or the stretched arm cannot follow it outward)",
    "singular": "the arm is at or near a singular configuration (sigma_min of J small)",
    "acceleration": "the acceleration bound held the joints back (the trajectory asks for a velocity jump)",
    "limits": "joint or speed limits scaled the command down, or the task is infeasible within them",
    "obstacle": (
        "an obstacle held the arm back: the collision dampers (an obstacle, the other arm, its own links) "
        "scaled the command down or made the task infeasible, or the arm touches something (a contact)"
    ),
    "rejected": "the robot rejected the commands or timed out (executed 0 while commanded non-zero)",
    "exceeded": (
        "the written run holds a joint past its position limit or an executed speed past its cap "
        "(a contact, an impact or the servo carried it there; limit_exceeded / speed_exceeded events)"
    ),
    "tracking": "none of the above: the error feedback did not keep up (gains or trajectory too fast)",
}
_BLOCK = 4096  # recorded samples post-processed (and streamed) at once: memory stays flat


def reach(arm: Arm) -> tuple[NDArray[np.float64], float]:
    """The shoulder point (origin of frame {1}, fixed in {0}) and an upper bound of the reach (m).

    The bound is the sum of the distances between consecutive frame origins from {1} to {7}
    plus the tool offset: no configuration puts the tool farther from the shoulder.
    """
    F = arm.frames(np.clip(np.zeros(arm.n), arm.lower, arm.upper))  # (8, 4, 4)
    O = F[:, :3, 3]
    p = arm.fk(np.clip(np.zeros(arm.n), arm.lower, arm.upper))[:3, 3]
    return O[1].copy(), float(
        np.linalg.norm(np.diff(O[1:], axis=0), axis=1).sum() + np.linalg.norm(p - O[-1])
    )


def diagnose(
    arm: Arm,
    q: NDArray[np.float64],
    p_des: NDArray[np.float64],
    scale: float,
    rejected: bool,
    accel_limited: bool = False,
    infeasible: bool = False,
    clearance: float = math.inf,
    influence: float = 0.0,
    clamped: int = 0,
    touching: str | None = None,
) -> tuple[str, str]:
    """Why the task cannot be followed at ``q``: ``(reason, detail)``, the reason one of :data:`REASONS`.

    Checked in this order: the robot did not execute the command (``rejected``); the arm in
    contact with something (``touching``: the contact's description; ``obstacle``); the target
    beyond the reach bound, or the tool near the boundary with the error pointing outward
    (``workspace``); sigma_min of J below :data:`SIGMA_SINGULAR` (``singular``); the task
    scaled below 1 or infeasible while no joint is clamped at its box and a pair the collision
    dampers watch is within their influence distance (``clearance`` < ``influence`` (m):
    ``obstacle``); the task infeasible within the joint boxes (``limits``); the controller's
    acceleration bound active (``acceleration``); the task scaled below 1 (``limits``); else
    ``tracking``.
    """
    shoulder, R = reach(arm)
    p = arm.fk(q, check_limits=False)[:3, 3]
    e = p_des - p
    r_tool = float(np.linalg.norm(p - shoulder))
    r_des = float(np.linalg.norm(p_des - shoulder))
    outward = float(e @ (p - shoulder)) / max(r_tool, 1e-12) > 0.5 * float(np.linalg.norm(e))
    smin = float(np.linalg.svd(arm.jacobian(q, check_limits=False), compute_uv=False)[-1])
    if rejected:
        return "rejected", "the robot did not execute the last command"
    if touching is not None:
        return "obstacle", f"the arm is in contact: {touching}"
    if r_des > R or (r_tool > REACH_FRACTION * R and outward):
        return "workspace", (
            f"target {r_des:.3f} m from the shoulder, tool at {r_tool:.3f} m, reach bound {R:.3f} m"
        )
    if smin < SIGMA_SINGULAR:
        return "singular", f"sigma_min of J = {smin:.3g} (singular below {SIGMA_SINGULAR:g})"
    if (infeasible or scale < 1.0) and clamped == 0 and clearance < influence:
        held = "made the task infeasible" if infeasible else f"scaled the command by {scale:.3g}"
        return "obstacle", (
            f"the collision dampers {held}: the nearest watched pair is {clearance * 1e3:.1f} mm apart "
            f"(influence distance {influence:g} m) and no joint is at its bound"
        )
    if infeasible:
        return "limits", "the task is infeasible within the joint, speed and acceleration limits"
    if accel_limited:
        return "acceleration", "the joint acceleration bound held the command back"
    if scale < 1.0:
        return "limits", f"command scaled by {scale:.3g} to respect the joint and speed limits"
    return "tracking", "the error feedback does not keep up with the trajectory"


def braking_plan(
    v: NDArray[np.float64],
    q: NDArray[np.float64],
    amax: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    dt: float,
) -> tuple[int, bool]:
    """The stop of a run's end from the joint velocity ``v`` (n,) (rad/s) at ``q`` (n,) (rad).

    The coordinated stop scales the whole velocity vector down in ``n`` equal steps of ``dt`` s
    (the command of braking step i = 1..n is ``v (1 - i / n)``): the joint with the longest stop
    at its bound ``amax`` (rad/s^2) sets ``n = ceil(max_j |v_j| / amax_j / dt)``, so every joint
    decelerates within its bound and the joints keep their proportions: the tool stops on its
    path. Each joint then travels ``|v_j| dt (n - 1) / 2``; a joint that the joint boxes let come
    closer to its limit (``lower``, ``upper`` (rad)) than that cannot take this stop, and then
    each joint brakes at its own bound instead (its shortest stop, which the boxes' braking rule
    keeps clear of the limit; the tool leaves the path by a little).

    Returns:
        ``(n, coordinated)``: the number of braking steps (0: already at rest) and whether the
        stop is the coordinated one.
    """
    a = np.broadcast_to(np.asarray(amax, dtype=np.float64), v.shape)
    speed = np.abs(v)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_stop = float(np.max(np.where(speed > 0.0, speed / a, 0.0), initial=0.0))
    if not math.isfinite(t_stop) or t_stop <= 0.0:
        return 0, True
    n = math.ceil(t_stop / dt * (1.0 - 1e-12))
    room = np.where(v > 0.0, np.asarray(upper) - q, q - np.asarray(lower))  # (n,) rad to the limit ahead
    travel = speed * dt * (n - 1) / 2.0
    return n, bool(np.all((travel <= room) | (speed == 0.0)))


def run(
    robot: Robot,
    controller: Controller,
    trajectory: Trajectory,
    *args: Any,
    duration: float | None = None,
    arm: str | None = None,
    record_every: int = 1,
    obstacle_distance: DistanceFn | None = None,
    name: str = "run",
    meta: dict[str, Any] | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
    position_tolerance: float = POSITION_TOLERANCE,
    orientation_tolerance: float = ORIENTATION_TOLERANCE,
    sink: Sink | None = None,
    keep: int = 100_000,
    stop: bool = True,
    arm_name: str | None = None,
) -> Result:
    """Run the loop for ``duration`` s (default: the trajectory's) at the controller's dt.

    ``run(robot, controller, trajectory[, duration])`` drives the arm the controller's model
    describes: the robot's arm named ``controller.arm.name`` (``"left"``, ``"panda"``, ...), or
    ``arm``. The earlier form ``run(robot, arm_name, controller, trajectory[, duration])`` still
    works and warns (DeprecationWarning), and so does its keyword form
    ``run(robot, arm_name=..., controller=..., trajectory=...)`` (``arm_name`` is then ``arm``).

    Args:
        robot: the robot (e.g. a :class:`~baxter_redundancy.sim.SimulatedBaxter`).
        controller: computes each command; its arm model describes the arm driven.
        trajectory: the desired tool trajectory in {0}.
        duration: the run length (s), also the fourth positional argument; default: the
            trajectory's.
        arm: the arm's name on the robot when it is not ``controller.arm.name``.
        record_every: keep every k-th sample in the Result (the whole-run extrema in
            ``Result.stats`` and the tracking check still cover every step).
        obstacle_distance: ``f(arm, Q (N, n)) -> (N,)`` minimum link-obstacle distance (m), or
            ``f(arm, Q, t)`` with the samples' times t (N,) (s) when it has a third parameter (moving
            obstacles).
        name, meta, seed: stored in the Result's metadata (the loop itself is deterministic).
        progress: called as ``progress(step, steps)`` about a hundred times.
        position_tolerance: tool position error (m) beyond which tracking is lost.
        orientation_tolerance: tool orientation error (rad) beyond which tracking is lost
            (pose tasks only).
        sink: called with each block of recorded samples (a :class:`Result` of up to 4096
            samples, e.g. a :class:`~baxter_redundancy.loop.result.TimeseriesWriter`) as the run
            goes; the returned Result then keeps at most ``keep`` of the recorded samples
            (evenly spaced, the last included), so memory stays flat however long the run.
        keep: with a sink, the most samples the returned Result holds.
        stop: end at rest: after the duration the loop brakes the arm within the controller's
            acceleration bound (one scale for the whole joint velocity, so that the tool stops on
            its path; see :func:`braking_plan`), recording every braking step, and the final
            sample is at rest. The braking is not scored as tracking
            (``stats["stop_time_s"]``, ``stats["stop_distance_m"]`` say how long and how far). Without
            it (or with no acceleration bound) the run ends with the arm at speed, as a robot
            that simply stops being commanded would (Baxter's timeout then holds it at once).
        arm_name: deprecated (the earlier signature's keyword): as ``arm``.

    Raises:
        InputError: a duration that is not positive or shorter than dt, more than
            :data:`MAX_STEPS` steps, ``record_every`` below 1 or a tolerance not positive; an arm
            the robot does not have; a controller whose model's joints are not the robot's arm's
            (``robot.model(arm)``, where the robot gives it); arguments of neither form.
    """
    if arm_name is not None:  # the earlier signature's keyword
        warnings.warn(
            "run(..., arm_name=...) is deprecated: use run(robot, controller, trajectory), which drives the "
            "controller's arm (arm= names it when the robot calls it otherwise)",
            DeprecationWarning,
            stacklevel=2,
        )
        if arm is not None:
            raise InputError("give arm= (or the deprecated arm_name=), not both")
        arm = arm_name
    arm_name, controller, trajectory, duration = _run_arguments(
        robot, controller, trajectory, args, duration, arm
    )
    loop = _ArmLoop(
        robot, arm_name, controller, trajectory, duration, record_every, obstacle_distance, name, meta,
        seed, progress, position_tolerance, orientation_tolerance, sink, keep, stop,
    )  # fmt: skip
    advance, dt = robot.step, loop.dt
    for _ in loop.steps():  # each step's command has been sent: let the robot execute it
        advance(dt)
    assert loop.result is not None
    return loop.result


def _run_arguments(
    robot: Robot,
    controller: Any,
    trajectory: Any,
    args: tuple[Any, ...],
    duration: float | None,
    arm: str | None,
) -> tuple[str, Controller, Trajectory, float | None]:
    """``run``'s arguments of either form as ``(arm_name, controller, trajectory, duration)``."""
    if isinstance(
        controller, str
    ):  # the earlier form: run(robot, arm_name, controller, trajectory[, duration])
        warnings.warn(
            "run(robot, arm_name, controller, trajectory) is deprecated: use run(robot, controller, "
            "trajectory), which drives the controller's arm (arm= names it when the robot calls it otherwise)",
            DeprecationWarning,
            stacklevel=3,
        )
        if len(args) > 2 or not args or (len(args) == 2 and duration is not None) or arm is not None:
            raise InputError(
                "run(robot, arm_name, controller, trajectory[, duration]) takes one trajectory and one duration"
            )
        arm_name, controller, trajectory = controller, trajectory, args[0]
        if len(args) == 2:
            duration = args[1]
        _check_types(controller, trajectory, "run(robot, arm_name, controller, trajectory[, duration])")
        return arm_name, controller, trajectory, duration
    if len(args) > 1 or (args and duration is not None):
        raise InputError("run(robot, controller, trajectory[, duration]) takes one duration")
    if args:
        duration = args[0]
    _check_types(controller, trajectory, "run(robot, controller, trajectory[, duration])")
    if arm is None:
        arm = controller.arm.name
        if arm not in robot.arms:
            raise InputError(
                f"the controller's arm {arm!r} is not one of the robot's arms {robot.arms}: "
                "name the robot's arm with run(..., arm=NAME)"
            )
    return arm, controller, trajectory, duration


def _check_types(controller: Any, trajectory: Any, form: str) -> None:
    """A Controller and a Trajectory where ``form`` puts them (arguments of neither form: InputError)."""
    for what, value, kind in (("controller", controller, Controller), ("trajectory", trajectory, Trajectory)):
        if not isinstance(value, kind):
            raise InputError(f"{form}: {what} must be a {kind.__name__}, got {type(value).__name__}")


def _distances(d: Any, n: int) -> NDArray[np.float64]:
    """An ``obstacle_distance`` callback's answer for n samples as (n,) float64 (m; +inf: nothing near)."""
    try:
        out = np.asarray(d, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"obstacle_distance returned {type(d).__name__}, not distances (m)") from None
    if out.shape != (n,):
        raise InputError(f"obstacle_distance returned shape {out.shape} for {n} samples: expected ({n},)")
    if np.isnan(out).any():
        raise InputError("obstacle_distance returned NaN distances")
    return out


def _check_model(robot: Robot, arm_name: str, controller: Controller) -> None:
    """Refuse a controller whose model is not the robot's arm (its joints by name, in order): the
    commands would be computed with another arm's kinematics (Baxter's left model on the right arm,
    a Panda's on Baxter) and the run's tool poses, from that model, would not be the arm's. Only a
    robot that gives its arms' models (``robot.model(arm)``) is checked; the tool may differ."""
    model = getattr(robot, "model", None)
    if not callable(model) or arm_name not in robot.arms:
        return
    own = tuple(model(arm_name).joint_names)
    theirs = tuple(controller.arm.joint_names)
    if own != theirs:
        raise InputError(
            f"the controller's model ({controller.arm.name!r}: joints {', '.join(theirs)}) is not the "
            f"robot's arm {arm_name!r} (joints {', '.join(own)}): its commands would move the arm with "
            "another arm's kinematics; make the Controller with robot.model(arm)"
        )


class _ArmLoop:
    """One arm's share of the loop: the checked arguments, then :meth:`steps`, a generator.

    The generator reads the state, computes and sends the command, and yields: the caller then
    advances the robot (once for all the arms it drives) and resumes it, which records what was
    executed. Its parts: :class:`_ReferenceStream` (the reference of each step),
    :class:`_TrackingMonitor` (the tracking check and its events), :class:`_StepOutcomes` (the
    controller's diagnostics, counted, and their events), :class:`_Brake` (the stop at the end)
    and :class:`_Recorder` (the recorded samples, a block at a time, to :class:`_Post`).
    """

    def __init__(
        self,
        robot: Robot,
        arm_name: str,
        controller: Controller,
        trajectory: Trajectory,
        duration: float | None,
        record_every: int,
        obstacle_distance: DistanceFn | None,
        name: str,
        meta: dict[str, Any] | None,
        seed: int,
        progress: Callable[[int, int], None] | None,
        position_tolerance: float,
        orientation_tolerance: float,
        sink: Sink | None,
        keep: int,
        stop: bool,
        other: str | None = None,
        live_reference: Callable[[int], NDArray[np.float64]] | None = None,
    ) -> None:
        _check_model(robot, arm_name, controller)
        for what, f in (("obstacle_distance", obstacle_distance), ("progress", progress), ("sink", sink)):
            if f is not None and not callable(f):
                raise InputError(f"{what} must be a function or None, got {type(f).__name__}")
        dt = controller.dt
        T_run = trajectory.duration if duration is None else positive_real(duration, "duration", "s")
        if T_run < dt:
            raise InputError(f"duration {T_run:g} s is shorter than dt {dt:g} s: the run would have no step")
        if (
            isinstance(record_every, bool)
            or not isinstance(record_every, int | np.integer)
            or record_every < 1
        ):
            raise InputError(f"record_every must be an integer >= 1, got {record_every!r}")
        position_tolerance = positive_real(position_tolerance, "position_tolerance", "m", allow_inf=True)
        orientation_tolerance = positive_real(
            orientation_tolerance, "orientation_tolerance", "rad", allow_inf=True
        )
        steps = round(T_run / dt)
        if steps > MAX_STEPS:
            raise InputError(
                f"duration / dt = {T_run:g} / {dt:g} = {steps} steps; at most {MAX_STEPS} allowed"
            )
        if isinstance(keep, bool) or not isinstance(keep, int | np.integer) or keep < 2:
            raise InputError(f"keep must be an integer >= 2, got {keep!r}")
        record_every = int(record_every)
        arm = controller.arm
        pose_task = controller.task == "pose"
        tol_p, tol_o = float(position_tolerance), float(orientation_tolerance) if pose_task else math.inf
        nrec = steps // record_every + 1 + (1 if steps % record_every else 0)
        stride = 1 if sink is None else max(1, -(-nrec // keep))  # samples kept in memory: every stride-th

        post = _Post(arm, controller, trajectory, obstacle_distance, name, sink, stride, nrec, arm_name)
        self.robot, self.arm_name, self.controller, self.trajectory = robot, arm_name, controller, trajectory
        self.dt, self.T_run, self.steps_n, self.record_every, self.nrec, self.stride = (
            dt,
            T_run,
            steps,
            record_every,
            nrec,
            stride,
        )
        self.tol = (tol_p, tol_o, float(orientation_tolerance), pose_task)
        self.post, self.meta, self.seed, self.progress = post, meta, seed, progress
        self.other, self.live_reference, self.stop, self.stride = other, live_reference, stop, stride
        self.result: Result | None = None
        self.done = False

    def steps(self) -> Iterator[None]:
        """Run the arm's steps; yields after each command is sent (the caller advances the robot).

        Each step: read the angles, take the step's reference (:class:`_ReferenceStream`), compute
        the command, brake after the duration (:class:`_Brake`), watch the tracking
        (:class:`_TrackingMonitor`) and the step's status (:class:`_StepOutcomes`), record the
        sample (:class:`_Recorder`), send the command and yield; resumed, record what was executed.
        """
        robot, arm_name, controller = self.robot, self.arm_name, self.controller
        dt, steps, record_every = self.dt, self.steps_n, self.record_every
        n = controller.arm.n
        exact = robot.executes_exactly  # a robot that executes its accepted commands exactly
        # a robot that does not execute its commands exactly (MuJoCo, ROS) is checked against its
        # limits and caps at every step, also those that record_every leaves out of the written run
        every_step = not exact and record_every > 1
        reference = _ReferenceStream(self.trajectory, dt, steps, self.live_reference)
        recorder = _Recorder(self.post, n, dt, self.nrec, self.live_reference is not None, every_step)
        n_events0 = len(robot.events)
        own_events: list[Event] = []  # the loop's events, in the order they happen
        monitor = _TrackingMonitor(
            controller, arm_name, robot.events, n_events0, own_events, self.tol, steps, dt
        )
        outcomes = _StepOutcomes(n, arm_name, steps, dt, own_events)
        brake = _Brake(controller, steps, self.stop, self.post, self.nrec)

        out = np.empty(n + S.N_DIAG)
        cmd_out, diag_out = out[:n], out[n:]  # views: the command, the diagnostics
        read_q, read_qd = robot.positions, robot.velocities
        send, state = robot.command_velocity, robot.joint_state
        kw = {"horizon": dt} if exact else {}  # SimulatedRobot: check one step ahead
        step_into, status_of, reset = controller.step_into, controller.step_status, controller.reset
        # the time, and the other arm's state, for moving obstacles (skipped when nothing watches them)
        observe = controller.observe if controller.needs_time else None
        other, progress = self.other, self.progress
        every = max(1, steps // 100)
        clock = time.perf_counter
        reference_at, watch, count = reference.at, monitor.update, outcomes.update  # called at every step
        record, check_q, check_qd = recorder.sample, recorder.check_position, recorder.check_velocity
        reset(state(arm_name).velocity)  # the acceleration bound starts from the robot's executed velocity
        rejected = 0
        k = -1
        while True:
            k += 1
            q = read_q(arm_name)
            if every_step:
                check_q(k, q)
            ref_k = reference_at(k)
            if observe is not None:
                observe(k * dt, None if other is None else _other_state(state(other)))
            t_clock = clock()
            step_into(q, ref_k, out)
            t_step = clock() - t_clock
            if brake.n_extra:
                brake.hold = np.array(out[:n])  # the QP's step holding the final pose
            st_k = status_of(out)
            if k == steps:
                brake.q_task_end = np.array(q)
                if brake.stop:
                    brake.plan(q, brake.last_cmd if brake.last_cmd is not None else state(arm_name).velocity)
            if brake.n_stop and k >= steps:
                st_k = brake.command(k, q, out, st_k)
            watch(k, q, ref_k, out)
            is_rec = k % record_every == 0 or k >= steps  # every braking step is recorded
            if is_rec:
                record(k, q, diag_out, ref_k, st_k, t_step)
            if k == brake.k_end:  # the final sample: measured, not commanded
                brake.q_final = np.array(q)
                recorder.final()
                break
            count(k, st_k, out)
            n_ev = len(robot.events)
            accepted = send(arm_name, cmd_out, **kw)
            if not accepted:
                rejected += 1
                monitor.last_reject = k
            yield
            # the robot did not take the command as sent: rejected, or an event (capped, timed out)
            evented = not accepted or len(robot.events) != n_ev
            if evented:
                reset(state(arm_name).velocity)  # the next change is bounded from what was executed
            if k == steps - 1:  # the braking starts from the last command, as the acceleration bound would
                brake.last_cmd = None if evented else np.array(cmd_out)
            if every_step:
                qd_k = read_qd(arm_name)
                check_qd(qd_k)
            if is_rec:
                # what the robot executed (0 if rejected or timed out): its joint state after the step.
                # SimulatedRobot executes an accepted command exactly unless it records an event
                # (capped, rejected, timed out), so there the state is read only when one was recorded.
                if every_step:
                    recorder.executed(cmd_out, qd_k)
                elif not exact or evented:
                    recorder.executed(cmd_out, read_qd(arm_name))
                else:
                    recorder.executed(cmd_out, cmd_out)
            if progress is not None and k % every == 0:
                progress(min(k, steps), steps)
        recorder.flush()
        if progress is not None:
            progress(steps, steps)
        self.result = self._finish(monitor, outcomes, brake, own_events, n_events0, rejected)
        self.done = True

    def _finish(
        self,
        monitor: _TrackingMonitor,
        outcomes: _StepOutcomes,
        brake: _Brake,
        own_events: list[Event],
        n_events0: int,
        rejected: int,
    ) -> Result:
        """The run's Result: its events in time order, its stats and metadata."""
        robot, arm_name, controller, post = self.robot, self.arm_name, self.controller, self.post
        arm, dt, steps = controller.arm, self.dt, self.steps_n
        tol_p, _, orientation_tolerance, pose_task = self.tol
        robot_events = [e for e in robot.events[n_events0:] if e.arm == arm_name]
        # stable: robot events first at a tie, then the loop's, then the written run's checks
        events = sorted(robot_events + own_events + post.breaches, key=lambda e: e.t)
        reason, t_lost = monitor.reason, monitor.t_lost
        if post.breaches:  # the written run holds a joint past its limit or a speed past its cap
            reason = "exceeded"
            t_first = min(e.t for e in post.breaches)
            t_lost = t_first if t_lost is None else min(t_lost, t_first)
        n_brake = brake.n_stop + brake.n_extra
        stats: dict[str, Any] = {
            "steps": steps,
            "stop_steps": n_brake,
            "stop_time_s": n_brake * dt,
            "stop_extra_steps": brake.n_extra,
            "stop_coordinated": bool(brake.coordinated),
            "stop_distance_m": float(
                np.linalg.norm(
                    arm.fk(brake.q_final, check_limits=False)[:3, 3]
                    - arm.fk(brake.q_task_end, check_limits=False)[:3, 3]
                )
            ),
            "dt": dt,
            "max_position_error_m": float(monitor.ep_max),
            "max_orientation_error_rad": float(monitor.eo_max),
            "min_w": float(monitor.w_min),
            "min_sigma": post.smin_min,
            "max_condition_number": post.cond_max,
            "scaled_steps": outcomes.scaled,
            "svd_branch_steps": outcomes.svd_steps,
            "rejected_commands": rejected,
            "clamped_steps": outcomes.clamped_steps,
            "acceleration_limited_steps": outcomes.accel_steps,
            "infeasible_steps": outcomes.infeasible_steps,
            "ok": reason is None,
            "limits_exceeded": len(post.breaches),
            "max_limit_excess_rad": post.max_excess,
            "max_speed_ratio": post.max_speed_ratio,
            "reason": reason,
            "t_tracking_lost_s": t_lost,
            "lost_steps": monitor.lost_steps,
            "position_tolerance_m": tol_p,
            "orientation_tolerance_rad": float(orientation_tolerance) if pose_task else None,
            "recorded_samples": self.nrec + n_brake,
            "status_steps": dict(zip(STATUS_NAMES, outcomes.status_steps, strict=True)),
            **post.clearance_stats(),
            "samples_in_memory_every": self.stride,
        }
        info = {
            "controller": controller.describe(),
            "trajectory": self.trajectory.describe(),
            "arm": {**arm.describe(), "name": arm_name},  # rebuilds the arm (robots.from_description)
            "q0": post.q0.tolist(),
            "record_every": self.record_every,
            "seed": self.seed,
            "versions": versions(),
            **(self.meta or {}),
        }
        return post.result(events, stats, info)


class _ReferenceStream:
    """The task's packed reference (18,) at each step k (time k dt): sampled from the trajectory
    chunk by chunk (memory stays flat for long runs; past the end it holds its final pose), or
    computed at each step by ``live(k)`` (a relative task: from the other arm's state)."""

    __slots__ = (
        "chunk",
        "dt",
        "k0",
        "live",
        "ref",
        "trajectory",
    )

    def __init__(
        self,
        trajectory: Trajectory,
        dt: float,
        steps: int,
        live: Callable[[int], NDArray[np.float64]] | None,
        chunk: int = 4096,
    ) -> None:
        self.trajectory, self.dt, self.live, self.chunk = trajectory, dt, live, chunk
        self.k0 = 0  # the step of the chunk's first row
        if live is None:
            self.ref = trajectory.sample(
                np.arange(0, min(self.chunk, steps + 1)) * dt
            ).packed()  # (chunk, 18)
        else:
            self.ref = np.empty((0, 18))  # not used: the live reference replaces the chunks

    def at(self, k: int) -> NDArray[np.float64]:
        """The reference (18,) of step ``k``; steps are asked for in order."""
        if self.live is not None:
            return self.live(k)
        if k - self.k0 == len(self.ref):
            self.k0 = k
            self.ref = self.trajectory.sample(np.arange(k, k + self.chunk) * self.dt).packed()
        return self.ref[k - self.k0]


class _TrackingMonitor:
    """The tracking check of every step: the run's largest errors and smallest w, and the
    ``tracking_lost`` (with its reason, :func:`diagnose`) and ``tracking_recovered`` events.

    The task ends at the duration (step ``steps``): the braking after it is not scored. Set
    :attr:`last_reject` to the step of a rejected command (a rejection within the last 0.2 s
    explains a loss).
    """

    __slots__ = (
        "arm",
        "arm_name",
        "dt",
        "eo_max",
        "ep_max",
        "events",
        "i_accel",
        "i_clamped",
        "i_clear",
        "i_eo",
        "i_ep",
        "i_fallback",
        "i_lost",
        "i_scale",
        "i_w",
        "influence",
        "last_reject",
        "lost",
        "lost_steps",
        "n_events0",
        "reason",
        "recent",
        "robot_events",
        "steps",
        "t_lost",
        "tol_o",
        "tol_p",
        "w_min",
    )

    def __init__(
        self,
        controller: Controller,
        arm_name: str,
        robot_events: list[Event],
        n_events0: int,
        events: list[Event],
        tol: tuple[float, float, float, bool],
        steps: int,
        dt: float,
    ) -> None:
        n = controller.arm.n
        self.arm, self.arm_name, self.robot_events, self.n_events0 = (
            controller.arm,
            arm_name,
            robot_events,
            n_events0,
        )
        self.events, self.steps, self.dt = events, steps, dt
        self.tol_p, self.tol_o = tol[0], tol[1]
        self.influence = float(controller.dampers[0])  # m: the collision dampers' d_i
        self.i_ep, self.i_eo, self.i_w, self.i_scale = n + S.EP, n + S.EO, n + S.W, n + S.SCALE
        self.i_clamped, self.i_accel, self.i_fallback = n + S.CLAMPED, n + S.ACCEL, n + S.FALLBACK
        self.i_clear = n + S.CLEARANCE
        self.ep_max = self.eo_max = 0.0
        self.w_min = np.inf
        self.lost_steps = 0
        self.lost = False
        self.reason: str | None = None  # the latest loss's: the one in force at the end, if any
        self.t_lost: float | None = None  # s: the first loss
        self.i_lost = -1  # index in events of the current loss's event
        self.last_reject = -(10**18)
        self.recent = max(1, round(0.2 / dt))  # a rejection within the last 0.2 s explains a loss

    def update(
        self, k: int, q: NDArray[np.float64], ref_k: NDArray[np.float64], out: NDArray[np.float64]
    ) -> None:
        """Step ``k``'s errors (in the controller's output ``out``) at ``q`` against the reference ``ref_k``."""
        if k > self.steps:
            return  # the braking after the task is not scored
        ep = out[self.i_ep]
        eo = out[self.i_eo]
        if ep > self.ep_max:
            self.ep_max = ep
        if eo > self.eo_max:
            self.eo_max = eo
        w = out[self.i_w]
        if w < self.w_min:
            self.w_min = w
        tol_p, tol_o = self.tol_p, self.tol_o
        if ep > tol_p or eo > tol_o:
            self._missed(k, q, ref_k, out, ep, eo)
        elif self.lost and ep < RECOVER_FRACTION * tol_p and eo < RECOVER_FRACTION * tol_o:
            self.lost = False
            self.events.append(
                Event(
                    k * self.dt,
                    self.arm_name,
                    "tracking_recovered",
                    -1,
                    f"position error {ep:.4g} m, orientation error {eo:.4g} rad: back within tolerance",
                )
            )

    def _missed(
        self,
        k: int,
        q: NDArray[np.float64],
        ref_k: NDArray[np.float64],
        out: NDArray[np.float64],
        ep: float,
        eo: float,
    ) -> None:
        """A step beyond the tolerances: the loss's event, or its reason revised (see :meth:`update`)."""
        self.lost_steps += 1
        if not self.lost:
            self.lost = True
            why, detail = self._diagnose(k, q, ref_k, out, bool(out[self.i_accel]))
            self.reason = why
            if self.t_lost is None:
                self.t_lost = k * self.dt
            self.i_lost = len(self.events)
            self.events.append(
                Event(
                    k * self.dt,
                    self.arm_name,
                    "tracking_lost",
                    -1,
                    f"{why}: position error {ep:.4g} m (tolerance {self.tol_p:g} m), orientation error "
                    f"{eo:.4g} rad (tolerance {self.tol_o:g} rad); {detail}",
                )
            )
        elif self.reason == "acceleration" and not out[self.i_accel]:
            # the start-up lag is over but the task is still missed: say what holds it now
            why, detail = self._diagnose(k, q, ref_k, out, False)
            if why != "tracking":
                self.reason = why
                e0 = self.events[self.i_lost]
                self.events[self.i_lost] = e0._replace(
                    detail=f"{why}: {e0.detail.partition(': ')[2]}; at t = {k * self.dt:g} s still lost: {detail}"
                )

    def _diagnose(
        self,
        k: int,
        q: NDArray[np.float64],
        ref_k: NDArray[np.float64],
        out: NDArray[np.float64],
        accel: bool,
    ) -> tuple[str, str]:
        return diagnose(
            self.arm,
            np.array(q),
            ref_k[:3],
            out[self.i_scale],
            k - self.last_reject <= self.recent,
            accel,
            bool(out[self.i_fallback]),
            out[self.i_clear],
            self.influence,
            int(out[self.i_clamped]),
            _touching(self.robot_events, self.n_events0, self.arm_name),
        )


class _StepOutcomes:
    """The controller's diagnostics of each commanded step: the run's counts (scaled, SVD branch,
    clamped, acceleration-limited, infeasible steps; steps per status) and the events
    ``collision_relaxed`` / ``collision_stop`` (the QP's stage changed) and ``task_infeasible`` /
    ``task_feasible`` (the latter after 0.1 s feasible again)."""

    __slots__ = (
        "accel_steps",
        "arm_name",
        "clamped_steps",
        "dt",
        "events",
        "feasible_for",
        "i_accel",
        "i_clamped",
        "i_clear",
        "i_fallback",
        "i_scale",
        "i_sing",
        "infeasible",
        "infeasible_steps",
        "scaled",
        "settle",
        "status_prev",
        "status_steps",
        "steps",
        "svd_steps",
    )

    def __init__(self, n: int, arm_name: str, steps: int, dt: float, events: list[Event]) -> None:
        self.arm_name, self.steps, self.dt, self.events = arm_name, steps, dt, events
        self.i_scale, self.i_sing, self.i_clamped = n + S.SCALE, n + S.SING, n + S.CLAMPED
        self.i_accel, self.i_fallback, self.i_clear = n + S.ACCEL, n + S.FALLBACK, n + S.CLEARANCE
        self.status_steps = [0] * len(STATUS_NAMES)
        self.status_prev = STATUS_SOLVED
        self.scaled = self.svd_steps = self.clamped_steps = self.accel_steps = self.infeasible_steps = 0
        self.infeasible = False
        self.feasible_for = 0
        self.settle = max(1, round(0.1 / dt))

    def update(self, k: int, st_k: int, out: NDArray[np.float64]) -> None:
        """Step ``k`` of status ``st_k`` (:data:`~baxter_redundancy.loop.result.STATUS_NAMES`),
        the controller's output ``out``; the task's steps are those before ``steps`` (not the braking)."""
        self.status_steps[st_k] += 1
        if st_k != self.status_prev and st_k >= STATUS_RELAXED and st_k != STATUS_FALLBACK:
            what = (
                "moving-obstacle rows relaxed by the least each needs (fixed obstacles, the body and "
                "own links kept)"
                if st_k == STATUS_RELAXED
                else "no command keeps the fixed collision rows within the limits: stopping within "
                "the speed caps and the acceleration bound (task dropped)"
            )
            self.events.append(
                Event(
                    k * self.dt,
                    self.arm_name,
                    "collision_relaxed" if st_k == STATUS_RELAXED else "collision_stop",
                    -1,
                    f"infeasible QP: {what}; nearest watched pair {out[self.i_clear] * 1e3:.1f} mm",
                )
            )
        self.status_prev = st_k
        if k >= self.steps:
            return
        if out[self.i_scale] < 1.0:
            self.scaled += 1
        if out[self.i_sing]:
            self.svd_steps += 1
        if out[self.i_clamped] > 0:
            self.clamped_steps += 1
        if out[self.i_accel]:
            self.accel_steps += 1
        if out[self.i_fallback]:
            self.infeasible_steps += 1
            if not self.infeasible:
                self.infeasible = True
                self.events.append(
                    Event(
                        k * self.dt,
                        self.arm_name,
                        "task_infeasible",
                        -1,
                        "the task direction cannot be kept within the joint position, speed and "
                        f"acceleration limits ({int(out[self.i_clamped])} joint(s) clamped at a bound); "
                        "the command realises what the free joints can",
                    )
                )
            self.feasible_for = 0
        elif self.infeasible:
            self.feasible_for += 1
            if self.feasible_for >= self.settle:  # hysteresis: feasible again for 0.1 s
                self.infeasible = False
                self.events.append(
                    Event(k * self.dt, self.arm_name, "task_feasible", -1, "the task direction is kept again")
                )


class _Brake:
    """The stop at the end of a run (``stop``): planned at the duration (step ``steps``) from the last
    command (:attr:`last_cmd`, when the robot took it as sent) or the executed velocity, within the
    controller's acceleration bound (:func:`braking_plan`), then one braking command per step.

    With a controller that keeps its collision rows while braking (:attr:`Controller.brakes_with_rows`)
    a moving obstacle is evaded within the limits: while a moving shape closes in within the
    influence distance past the planned stop, the arm holds the final pose with the QP's own step
    (:attr:`hold`), then brakes to rest; each such step past the plan moves :attr:`k_end` later
    (:attr:`n_extra`, at most 4 s of them).
    """

    __slots__ = (
        "amax",
        "arm",
        "controller",
        "coordinated",
        "dt",
        "extra_max",
        "hold",
        "k_end",
        "last_cmd",
        "n_extra",
        "n_hold",
        "n_stop",
        "nrec",
        "post",
        "q_final",
        "q_task_end",
        "rows",
        "steps",
        "stop",
        "v_stop",
    )

    def __init__(self, controller: Controller, steps: int, stop: bool, post: _Post, nrec: int) -> None:
        self.controller, self.steps, self.post, self.nrec = controller, steps, post, nrec
        self.arm, self.dt, n = controller.arm, controller.dt, controller.arm.n
        self.amax = controller.max_acceleration  # rad/s^2 (n,)
        self.stop = bool(stop) and self.amax is not None  # brake after the duration (plan, then command)
        self.rows = controller.brakes_with_rows  # braking that keeps the collision rows (the QP)
        self.k_end = steps  # the final, measured sample; a braking phase moves it later
        self.v_stop = np.zeros(n)
        self.n_stop = 0  # the planned braking steps (0: none)
        self.coordinated = True
        self.n_extra = 0  # braking steps past the plan: the rows kept the arm from being at rest
        self.extra_max = max(1, round(2.0 / self.dt))
        self.n_hold = 0
        self.hold = np.zeros(n)
        self.last_cmd: NDArray[np.float64] | None = None  # the task's last command, when taken as sent
        self.q_task_end = np.zeros(n)  # rad: the angles at the duration
        self.q_final = np.zeros(n)  # rad: the final, measured angles

    def plan(self, q: NDArray[np.float64], v: ArrayLike) -> None:
        """Plan the stop at ``q`` (n,) (rad) from the velocity ``v`` (n,) (rad/s).

        Brake from the last command (its change within the bound), or from what the robot executed
        when it did not take that command as sent (rejected, capped, a contact): n_stop steps,
        coordinated when it can be. (A physics backend or a real robot executes a lagging velocity:
        braking from that made the first braking command jump, 2.1x the bound on MuJoCo from a
        joint at its cap.)
        """
        v_stop = v if v is self.last_cmd else np.array(v, dtype=np.float64)
        # (a physics backend may have executed more than a cap: start within the caps, one scale)
        over = float(np.max(np.abs(v_stop) / self.controller.speed_limits, initial=0.0))
        if over > 1.0:
            v_stop /= over
        arm = self.arm
        n_stop, self.coordinated = braking_plan(v_stop, np.array(q), self.amax, arm.lower, arm.upper, self.dt)
        if n_stop > 1:
            self.k_end = self.steps + n_stop
            self.post.nrec = self.nrec + n_stop
        else:
            n_stop = 0
        self.v_stop, self.n_stop = v_stop, n_stop

    def command(self, k: int, q: NDArray[np.float64], out: NDArray[np.float64], st_k: int) -> int:
        """Write braking step ``k``'s command (k >= steps) into ``out[:n]``; returns the step's status."""
        n = self.arm.n
        i_brake = k - self.steps + 1  # 1 .. n_stop: the last command is 0
        v_stop = self.v_stop
        if self.coordinated:
            # one scale for the whole velocity vector: the joints keep their proportions, so
            # the tool stops on its path (its direction only turns as J does)
            out[:n] = v_stop * max(1.0 - i_brake / self.n_stop, 0.0)
        else:
            # each joint at its own bound: the shortest stop of each joint, the fallback when
            # a joint close to a limit could not take the coordinated stop's longer travel
            dv = np.asarray(self.amax) * self.dt * i_brake
            out[:n] = np.sign(v_stop) * np.maximum(np.abs(v_stop) - dv, 0.0)
        ctl = self.controller
        if self.rows:
            # the QP's collision rows stay in force while braking (a moving obstacle is evaded
            # within the limits): while a moving shape closes in within the influence distance
            # past the planned stop, the arm holds the final pose with the QP's own step
            # (dampers and objective); then it brakes to rest (each joint within its bound)
            threat = self.n_hold < self.extra_max and ctl.threatened(q)
            if self.n_extra and threat:
                self.n_hold += 1
                out[:n] = self.hold
            elif self.n_extra:
                ctl.brake_into(q, np.zeros(n), out, always=True)
            else:
                ctl.brake_into(q, np.array(out[:n]), out)
            if not threat:
                st_k = ctl.step_status(out)
            if k == self.k_end and self.n_extra < 2 * self.extra_max and (threat or np.any(out[:n] != 0.0)):
                self.k_end += 1
                self.n_extra += 1
                self.post.nrec += 1
        ctl.reset(out[:n])
        return st_k


class _Recorder:
    """The recorded samples, buffered and handed to :class:`_Post` a block at a time (memory stays
    flat), and, on a robot that does not execute its commands exactly with ``record_every`` > 1
    (``every_step``), every step's angles and executed velocities for the limit and cap check."""

    __slots__ = (
        "B",
        "Bc",
        "Cq",
        "Cqd",
        "Ct",
        "D",
        "K",
        "Q",
        "QC",
        "QX",
        "R",
        "S",
        "T",
        "dt",
        "every_step",
        "nb",
        "nc",
        "post",
    )

    def __init__(self, post: _Post, n: int, dt: float, nrec: int, live: bool, every_step: bool) -> None:
        self.post, self.dt = post, dt
        B = self.B = min(_BLOCK, nrec)
        self.K = np.empty(B, dtype=np.int64)  # step index of each buffered sample
        self.Q = np.empty((B, n))
        self.QC = np.zeros((B, n))  # commanded
        self.QX = np.zeros((B, n))  # executed
        self.D = np.empty((B, S.N_DIAG))
        self.S = np.zeros(B, dtype=np.int64)  # the step's status (loop.result.STATUS_NAMES)
        self.T = np.zeros(B)  # the step's compute time (s): recorded, never a bound
        self.R = np.empty((B, 18)) if live else None  # the live references, recorded
        self.nb = 0  # samples in the buffer
        post.check_blocks = not every_step
        self.every_step = every_step
        Bc = self.Bc = _BLOCK if every_step else 0
        self.Ct, self.Cq, self.Cqd = np.empty(Bc), np.empty((Bc, n)), np.zeros((Bc, n))
        self.nc = 0  # steps in the check's buffer

    def sample(
        self,
        k: int,
        q: NDArray[np.float64],
        diag: NDArray[np.float64],
        ref_k: NDArray[np.float64],
        status: int,
        t_step: float,
    ) -> None:
        """Step ``k``'s recorded sample, before its command is sent (then :meth:`executed` or :meth:`final`)."""
        nb = self.nb
        self.K[nb] = k
        self.Q[nb] = q
        self.D[nb] = diag
        if self.R is not None:
            self.R[nb] = ref_k
        self.S[nb] = status
        self.T[nb] = t_step

    def executed(self, cmd: NDArray[np.float64], qx: NDArray[np.float64]) -> None:
        """The sample's command (n,) and what the robot executed (n,) (rad/s): the sample is complete."""
        nb = self.nb
        self.QC[nb] = cmd
        self.QX[nb] = qx
        self.nb = nb = nb + 1
        if nb == self.B:
            self._block()

    def final(self) -> None:
        """The final sample: measured, not commanded (command and executed velocity 0)."""
        nb = self.nb
        self.QC[nb] = 0.0
        self.QX[nb] = 0.0
        self.nb = nb + 1
        if self.every_step:
            self.Cqd[self.nc] = 0.0
            self.nc += 1

    def check_position(self, k: int, q: NDArray[np.float64]) -> None:
        """Step ``k``'s angles for the every-step check (then :meth:`check_velocity`)."""
        self.Ct[self.nc] = k * self.dt
        self.Cq[self.nc] = q

    def check_velocity(self, qd: NDArray[np.float64]) -> None:
        """The executed velocity of the step whose angles :meth:`check_position` took."""
        nc = self.nc
        self.Cqd[nc] = qd
        self.nc = nc = nc + 1
        if nc == self.Bc:
            self.post._check(self.Ct, self.Cq, self.Cqd)
            self.nc = 0

    def flush(self) -> None:
        """Hand over what the buffers still hold (the run has ended)."""
        if self.nb:
            self._block()
        nc = self.nc
        if nc:
            self.post._check(self.Ct[:nc], self.Cq[:nc], self.Cqd[:nc])

    def _block(self) -> None:
        nb = self.nb
        self.post.block(
            self.K[:nb] * self.dt,
            self.Q[:nb],
            self.QC[:nb],
            self.QX[:nb],
            self.D[:nb],
            None if self.R is None else self.R[:nb],
            self.S[:nb],
            self.T[:nb],
        )
        self.nb = 0


def _timed(f: Callable[..., Any]) -> bool:
    """Whether a distance function takes the samples' times as a third argument."""
    import inspect

    try:
        return len(inspect.signature(f).parameters) >= 3
    except (TypeError, ValueError):  # pragma: no cover - a builtin without a signature
        return False


def _touching(events: list[Event], start: int, arm: str) -> str | None:
    """The detail of the arm's latest contact still in force among ``events[start:]``, or None."""
    open_: dict[str, str] = {}
    for e in events[start:]:
        if e.arm != arm:
            continue
        if e.kind == "contact":
            open_[e.detail.partition(" at t = ")[0]] = e.detail
        elif e.kind == "contact_end":
            open_.pop(e.detail.partition(" at t = ")[0], None)
    return next(reversed(open_.values()), None)


def _other_state(js: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(q, qdot) of the other arm from its joint state: positions and executed velocities."""
    return np.asarray(js.position, dtype=np.float64), np.asarray(js.velocity, dtype=np.float64)


def _poses(refs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses (N, 4, 4) of packed references (N, 18)."""
    T = np.zeros((len(refs), 4, 4))
    T[:, :3, 3] = refs[:, :3]
    T[:, :3, :3] = refs[:, 3:12].reshape(-1, 3, 3)
    T[:, 3, 3] = 1.0
    return T


class _Post:
    """Post-processing of the recorded samples, block by block (batched kinematics)."""

    def __init__(
        self,
        arm: Arm,
        controller: Controller,
        trajectory: Trajectory,
        obstacle_distance: DistanceFn | None,
        name: str,
        sink: Sink | None,
        stride: int,
        nrec: int,
        arm_name: str = "",
    ) -> None:
        self.arm, self.controller, self.trajectory = arm, controller, trajectory
        self.obstacle_distance, self.name, self.sink, self.stride, self.nrec = (
            obstacle_distance,
            name,
            sink,
            stride,
            nrec,
        )
        self.arm_name = arm_name
        self.kept: list[Result] = []
        # the written run's checks: joints past their limits, executed speeds past their caps
        self.breaches: list[Event] = []
        self._open: dict[tuple[str, int], int] = {}  # (kind, joint) -> index of its open event
        self._worst: dict[int, float] = {}  # event index -> the episode's worst value
        self.max_excess = -math.inf  # rad: the recorded angles' largest excess past a limit (< 0: within)
        self.max_speed_ratio = 0.0  # the largest recorded |executed speed| / cap
        self.check_blocks = True  # the recorded samples are checked (False: the loop checks every step)
        self.i0 = 0  # index of the block's first sample among all recorded samples
        self.smin_min = math.inf
        self.cond_max = 0.0
        self.q0 = np.zeros(arm.n)
        self.pair_names: list[str] = []  # the names nearest_pair indexes
        self._pair_index: dict[str, int] = {}
        self.min_clearance = math.inf
        self.min_clearance_pair: str | None = None
        self.min_clearance_t: float | None = None

    def block(
        self,
        t: NDArray[np.float64],
        Q: NDArray[np.float64],
        QC: NDArray[np.float64],
        QX: NDArray[np.float64],
        D: NDArray[np.float64],
        refs: NDArray[np.float64] | None = None,
        status: NDArray[np.int64] | None = None,
        step_time: NDArray[np.float64] | None = None,
    ) -> None:
        arm, ctl = self.arm, self.controller
        N = len(t)
        if self.i0 == 0:
            self.q0 = Q[0].copy()
        T = arm.fk(Q, check_limits=False)
        J = arm.jacobian(Q, check_limits=False)
        s = np.linalg.svd(J, compute_uv=False)  # (N, 6)
        smin = s[:, -1]
        with np.errstate(divide="ignore"):
            cond = np.where(smin > 0, s[:, 0] / np.where(smin > 0, smin, 1.0), np.inf)
        obj = ctl.objective
        objective = obj.value(arm, Q) if obj is not None else np.full(N, np.nan)
        f = self.obstacle_distance
        dist = None if f is None else _distances(f(arm, Q, t) if _timed(f) else f(arm, Q), N)
        res = Result(
            name=self.name,
            t=t.copy(),
            q=Q.copy(),
            qdot=QX.copy(),
            qdot_cmd=QC.copy(),
            T_des=self.trajectory.sample(t).poses() if refs is None else _poses(refs),
            T=T,
            position_error=D[:, S.EP].copy(),
            orientation_error=D[:, S.EO].copy() if ctl.task == "pose" else np.zeros(N),
            w=D[:, S.W].copy(),
            sigma_min=smin,
            condition=cond,
            objective=np.asarray(objective, dtype=np.float64),
            joint_names=arm.joint_names,
            lower=np.asarray(arm.lower),
            upper=np.asarray(arm.upper),
            velocity_limits=ctl.speed_limits.copy(),
            obstacle_distance=None if dist is None else np.asarray(dist, dtype=np.float64),
            status=None if status is None else np.asarray(status, dtype=np.int64).copy(),
            step_time=None if step_time is None else np.asarray(step_time, dtype=np.float64).copy(),
        )
        res.clearance, res.nearest_pair = self._nearest(t, Q, D)
        if self.check_blocks:  # (else the loop checks every step itself)
            self._check(t, Q, QX)
        self.smin_min = min(self.smin_min, float(np.min(smin)))
        self.cond_max = max(self.cond_max, float(np.max(cond)))
        if self.sink is not None:
            self.sink(res)
            if self.stride > 1:
                idx = np.arange(self.i0, self.i0 + N)
                sel = (idx % self.stride == 0) | (idx == self.nrec - 1)
                res = res.take(np.flatnonzero(sel))
        self.kept.append(res)
        self.i0 += N

    def _nearest(
        self, t: NDArray[np.float64], Q: NDArray[np.float64], D: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.int64] | None]:
        """Each sample's smallest clearance (m) and its pair (an index into :attr:`pair_names`, -1: none).

        From the controller's proximity model (its public ``compute`` and ``pair_name``) at the
        sample's time: every pair it watches within its influence. Without such a model (or with
        another arm, whose state the samples do not hold): the dampers' clearance, no pair.
        """
        model = self.controller.proximity
        if (
            model is None
            or not callable(getattr(model, "pair_name", None))
            or getattr(model, "other_arm", None) is not None
        ):
            return D[:, S.CLEARANCE].copy(), None
        N = len(t)
        clear, idx = np.full(N, np.inf), np.full(N, -1, dtype=np.int64)
        for i in range(N):
            p = model.compute(Q[i], float(t[i]))
            if len(p.d):
                j = int(np.argmin(p.d))
                clear[i] = float(p.d[j])
                name = model.pair_name(p, j)
                k = self._pair_index.get(name)
                if k is None:
                    k = self._pair_index[name] = len(self.pair_names)
                    self.pair_names.append(name)
                idx[i] = k
                if clear[i] < self.min_clearance:
                    self.min_clearance, self.min_clearance_pair = clear[i], name
                    self.min_clearance_t = float(t[i])
        return clear, idx

    def clearance_stats(self) -> dict[str, Any]:
        """The run's smallest recorded clearance, its pair and time (``Result.stats``)."""
        return {
            "min_clearance_m": self.min_clearance,
            "min_clearance_pair": self.min_clearance_pair,
            "t_min_clearance_s": self.min_clearance_t,
        }

    def _check(self, t: NDArray[np.float64], Q: NDArray[np.float64], QX: NDArray[np.float64]) -> None:
        """Record the block's joints past a limit (``limit_exceeded``) and executed speeds past a cap
        (``speed_exceeded``): one event per joint and episode (consecutive samples past, across
        blocks), at its first sample, its detail naming the episode's worst value and the limit."""
        arm = self.arm
        lo, hi, cap = np.asarray(arm.lower), np.asarray(arm.upper), np.asarray(arm.velocity_limits)
        excess = np.maximum(Q - hi, lo - Q)  # (N, n) rad past the nearer limit (< 0 within)
        ratio = np.abs(QX) / cap  # (N, n)
        self.max_excess = max(self.max_excess, float(excess.max(initial=-np.inf)))
        self.max_speed_ratio = max(self.max_speed_ratio, float(ratio.max(initial=0.0)))
        names = arm.joint_names
        for kind, value, over in (
            ("limit_exceeded", excess, excess > 0.0),
            ("speed_exceeded", ratio, ratio > 1.0),
        ):
            if not over.any():
                for key in [key for key in self._open if key[0] == kind]:
                    del self._open[key]
                continue
            for j in range(arm.n):
                col, key = over[:, j], (kind, j)
                if not col[0]:
                    self._open.pop(key, None)  # an episode of the previous block ended there
                # the episodes: runs of consecutive samples past the limit
                edges = np.flatnonzero(np.diff(np.r_[0, col.astype(np.int8), 0]))
                for i, end in zip(edges[::2], edges[1::2], strict=True):
                    w = i + int(np.argmax(value[i:end, j]))  # the episode's worst sample
                    k = self._open.get(key)
                    if k is None:
                        k = self._open[key] = len(self.breaches)
                        self.breaches.append(Event(float(t[i]), self.arm_name, kind, j, ""))
                        self._worst[k] = -np.inf
                    if value[w, j] > self._worst[k]:
                        self._worst[k] = float(value[w, j])
                        if kind == "limit_exceeded":
                            side, lim = ("upper", hi[j]) if Q[w, j] > hi[j] else ("lower", lo[j])
                            detail = (
                                f"{names[j]} = {Q[w, j]:.6g} rad at t = {t[w]:.4g} s: past its {side} limit "
                                f"{lim:.6g} rad by {value[w, j]:.3g} rad"
                            )
                        else:
                            detail = (
                                f"{names[j]} executed {QX[w, j]:.6g} rad/s at t = {t[w]:.4g} s: past its "
                                f"cap {cap[j]:.6g} rad/s ({value[w, j]:.4g}x)"
                            )
                        self.breaches[k] = self.breaches[k]._replace(detail=detail)
                    if end < len(col):
                        del self._open[key]  # ended within the block

    def result(self, events: list[Event], stats: dict[str, Any], meta: dict[str, Any]) -> Result:
        out = Result.concatenate(self.kept)
        out.events, out.stats, out.meta = events, stats, meta
        out.pair_names = list(self.pair_names)
        return out
