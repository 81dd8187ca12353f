"""Any arm (or arms) in the MuJoCo physics engine, in joint-velocity mode: :class:`MujocoRobot`.

It implements :class:`~baxter_redundancy.robots.Robot` with the same velocity-mode rules as
:class:`~baxter_redundancy.sim.SimulatedRobot` (:mod:`baxter_redundancy.robots.velocity_mode`: the
command timeout, whole-command rejection past a limit, speed caps, events), but the joints are
driven by actuators under gravity, inertia, damping and contact instead of following the
command exactly (the model: :mod:`.model`, built from each arm's description).
:class:`~baxter_redundancy.mujoco.MujocoBaxter` is this backend with Baxter's two arms, body and rules.

* An accepted command becomes the velocity of each joint's servo reference (MuJoCo integrates
  it into the ``intvelocity`` activation) and its velocity feed-forward, scaled within
  ``1 - SERVO_MARGIN`` of the speed caps, the reference kept near the joint so that the servo's
  catch-up cannot pass them (:data:`SERVO_MARGIN`).
* A start with an arm in contact is refused (:class:`StartContactError`): the contact solver would
  throw the arm out at many times its caps.
* Zero command, a rejected command and a timeout hold: the reference is set to the measured
  angles and the feed-forward to zero (the arm holds where it is, against gravity via gravcomp).
* ``joint_state(arm).velocity`` is the measured joint velocity (MuJoCo's qvel) after the step.
* Contacts (arm with obstacle, with another arm, with its own non-adjacent links, with the
  body) are events: ``contact`` when a pair of geoms starts touching (its detail updated with
  the deepest penetration while it lasts) and ``contact_end`` when it separates, with the
  depth; :attr:`MujocoRobot.contacts` lists them as :class:`Contact` records. An arm without a
  capsule model has no collision geoms (see :func:`~baxter_redundancy.mujoco.model.build_model`).

Example:
    >>> import numpy as np, baxter_redundancy as br
    >>> from baxter_redundancy.mujoco import MujocoRobot
    >>> robot = MujocoRobot(br.panda.arm())
    >>> robot.arms
    ('panda',)
    >>> robot.command_velocity("panda", np.full(7, 0.1))
    True
    >>> for _ in range(30):
    ...     robot.step(0.01)
    >>> [e.kind for e in robot.events]
    ['velocity_mode', 'timeout']
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.mujoco import _kernels as _mk
from baxter_redundancy.mujoco.model import TIMESTEP, MujocoModel, Servo, Sphere, build_model
from baxter_redundancy.robots._command_kernels import OK as _OK
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.robot import Event, JointState, positive_real
from baxter_redundancy.robots.velocity_mode import (
    ArmMode,
    VelocityMode,
    VelocityModeRobot,
    VelocityRules,
    arm_arguments,
    as_command,
    scale_within,
)

__all__ = ["SERVO_MARGIN", "Contact", "MujocoRobot", "StartContactError"]

# The servo's share of each speed cap: an accepted command is scaled (the whole vector) until every
# joint is within (1 - SERVO_MARGIN) of its cap, and each servo reference is kept close enough to
# its joint that the servo's catch-up stays within that speed too (the kernels' ``wind_up``), so
# that the executed speed stays below the cap. Measured (each joint from rest to its cap at the
# neutral pose, alone): without either, a ramp at the controller's default bound (full speed in
# 0.25 s) overshot by 2.2 % of the cap and a step by up to 74 % (s0); with them, at most 0.952 and
# 0.966 of the cap. The margin also covers the reaction of the other joints (20 random fast lines:
# 1.004 of the cap at 3 %, within at 5 %). A contact can still throw the arm past its caps: the
# closed loop records that as ``speed_exceeded`` (the run is then not ok).
SERVO_MARGIN = 0.05


class StartContactError(InputError):
    """The MuJoCo model would start with the arm in contact (penetrating an obstacle, the other arm,
    its own links or the body): the contact solver would throw the arm at the first step."""


@dataclass
class Contact:
    """A contact between two geoms, from its first to its last physics step.

    Attributes:
        t_start, t_end: robot time (s) (``t_end`` None while it lasts).
        a, b: ``(owner, part)`` of the two geoms, e.g. ``("left", "forearm")``, ``("obstacle", "sphere 0")``.
        depth: the deepest penetration (m) so far, >= 0.
    """

    t_start: float
    t_end: float | None
    a: tuple[str, str]
    b: tuple[str, str]
    depth: float


def _span(idx: NDArray[np.intp]) -> slice | NDArray[np.intp]:
    """A slice for consecutive indices (numpy views, no copy), else the index array."""
    return (
        slice(int(idx[0]), int(idx[-1]) + 1)
        if np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size))
        else idx
    )


class _MjArm(ArmMode):
    __slots__ = (
        "act",
        "act_view",
        "cmd",
        "ctrl_feed",
        "ctrl_servo",
        "dof",
        "fast",
        "feed",
        "feed_gain",
        "limits",
        "q_view",
        "qd_view",
        "qpos",
        "servo",
    )

    def __init__(self, arm: Arm, bm: MujocoModel, name: str, margin: float) -> None:
        super().__init__(arm)
        m = bm.model
        self.qpos = bm.qpos[name]
        self.dof = bm.dof[name]
        self.servo = bm.servo[name]
        self.act = m.actuator_actadr[self.servo].astype(np.intp)
        self.feed = bm.feed[name]
        # the feed-forward velocity: v (1 + b / kv) also cancels the joint damping b at speed v
        kv = m.actuator_gainprm[self.feed, 0] if self.feed.size else np.ones(arm.n)
        self.feed_gain = 1.0 + bm.damping_of.get(name, bm.damping) / kv
        self.qpos, self.dof, self.act = _span(self.qpos), _span(self.dof), _span(self.act)
        self.servo = _span(self.servo)
        self.feed = _span(self.feed) if self.feed.size else self.feed
        self.q_view = self.qd_view = None
        self.fast: tuple | None = None
        # kv / kp of each joint's servos (0 without the feed-forward: the plain servo needs its lag)
        kp = m.actuator_gainprm[bm.servo[name], 0]
        ratio = kv / kp if bm.feed[name].size else np.zeros(arm.n)
        # the compiled command path's inputs: lower, upper, speeds, feed-forward gains, servo speeds,
        # kv / kp (6, n)
        self.limits = np.ascontiguousarray(
            np.stack([self.lower, self.upper, self.vmax, self.feed_gain, (1.0 - margin) * self.vmax, ratio])
        )
        self.cmd = np.zeros(arm.n)


def _seconds(value: float, name: str) -> float:
    return positive_real(value, name, "s")


class MujocoRobot(VelocityModeRobot):
    """One or more arms of any robot in the MuJoCo physics engine, in joint-velocity mode.

    Args:
        arms: the arm, or ``{name: Arm}`` (a single arm is named by ``arm.name``); Baxter's arms are
            named ``"left"``/``"right"``.
        q0: initial joint angles: one (n,) array for a single arm, or ``{name: q}`` (default:
            :func:`~baxter_redundancy.robots.velocity_mode.start_pose`); within the limits.
        spheres: sphere obstacles in {B} (:class:`~baxter_redundancy.mujoco.model.Sphere` or
            ``(center, radius[, velocity])``); a moving one follows its velocity (a mocap body).
        scene: a :class:`~baxter_redundancy.geometry.Scene` (spheres, capsules, boxes; fixed or
            moving: velocity or waypoints, mocap bodies placed at every physics step).
        body: the robot's body shapes from its description (Baxter: torso, upper torso, head,
            pedestal; Sawyer: head, pedestal, controller box) in the model (None: when every arm is
            one robot whose description has a body).
        servo: the actuator gains (:class:`~baxter_redundancy.mujoco.model.Servo`).
        timestep: the physics step (s); every :meth:`step` must be a whole number of them.
        horizon: the look-ahead (s) of the limit check (None: the last step's dt, 0.01 s at first).
        rules: the velocity-mode rules (:class:`~baxter_redundancy.robots.velocity_mode.VelocityRules` or a
            mapping of its fields; default: a 0.2 s timeout).
        timeout: the command timeout (s), replacing the rules' (None: the rules').
        video: an MP4 file to record the run to (rendered off-screen, ``video_fps`` frames per
            second of robot time); finished by :meth:`close`.
        video_fps: frames per second of the video.
        viewer: open MuJoCo's passive viewer (needs a display) and update it as the run goes.
        servo_margin: the fraction of each speed cap kept free for the servo's overshoot, in
            [0, 0.5) (see :data:`SERVO_MARGIN`).
        allow_start_contact: accept a start with an arm in contact (for a still of a posture, a
            probe of the contacts); by default it is refused: a contact at the start, deep
            already, would have MuJoCo's contact solver push the arm out at many times its
            speed caps and past its limits.
        dynamics: per arm name, the inertials and damping to use instead of its URDF's
            (:func:`~baxter_redundancy.mujoco.model.build_model`).

    Raises:
        InputError: an unknown arm, bad obstacles, a bad timeout, horizon, timestep or servo
            margin, an arm whose model cannot be built, or a q0 that is not n real numbers.
        JointLimitError: a start posture outside the limits.
        StartContactError: an arm starts in contact (unless ``allow_start_contact``); the
            message names the two parts and the depth.
    """

    def __init__(
        self,
        arms: Arm | Mapping[str, Arm],
        q0: ArrayLike | Mapping[str, ArrayLike] | None = None,
        spheres: Sequence[Sphere | tuple] = (),
        *,
        scene: Any = None,
        body: bool | None = None,
        servo: Servo | None = None,
        timestep: float = TIMESTEP,
        horizon: float | None = None,
        rules: VelocityRules | Mapping[str, Any] | None = None,
        timeout: float | None = None,
        video: str | Path | None = None,
        video_fps: float = 30.0,
        viewer: bool = False,
        servo_margin: float = SERVO_MARGIN,
        allow_start_contact: bool = False,
        dynamics: Mapping[str, Any] | None = None,
    ) -> None:
        if (
            isinstance(servo_margin, bool)
            or not isinstance(servo_margin, int | float)
            or not 0.0 <= servo_margin < 0.5
        ):
            raise InputError(f"servo_margin must be a number in [0, 0.5), got {servo_margin!r}")
        self.servo_margin = float(servo_margin)
        models, start, rules = arm_arguments(arms, q0, rules)  # InputError, JointLimitError
        if timeout is not None:
            rules = VelocityRules(_seconds(timeout, "timeout"), rules.robot, rules.source)
        self.rules = rules
        self._bm = build_model(models, spheres, servo, timestep, scene=scene, body=body, dynamics=dynamics)
        self.mj_model = self._bm.model
        self.mj_data = mujoco.MjData(self.mj_model)
        self._ts = float(self.mj_model.opt.timestep)
        self._events: list[Event] = []
        self._mode = VelocityMode(rules.timeout, self._events, horizon)  # the shared rules and check
        self._arms: dict[str, _MjArm] = {}
        self._feed = bool(self._bm.feed[next(iter(models))].size)
        for name, arm in models.items():
            s = _MjArm(arm, self._bm, name, self.servo_margin)
            self.mj_data.qpos[s.qpos] = start[name]
            self.mj_data.act[s.act] = start[name]
            self._arms[name] = s
        self._arm_modes = tuple(self._arms.values())
        self._mocap = [(mid, self._bm.obstacles[k]) for k, mid in self._bm.mocap.items()]
        self._move_obstacles(0.0)
        mujoco.mj_forward(self.mj_model, self.mj_data)
        if not allow_start_contact:
            self._refuse_start_contact()
        d = self.mj_data
        for s in self._arms.values():
            # live views into MjData (its array properties build a new wrapper on every access)
            v = d.qpos[s.qpos]
            if isinstance(s.qpos, slice):
                v.flags.writeable = False
                s.q_view = v
            v = d.qvel[s.dof]
            if isinstance(s.dof, slice):
                v.flags.writeable = False
                s.qd_view = v
            s.act_view = d.act[s.act] if isinstance(s.act, slice) else None
            s.ctrl_servo = d.ctrl[s.servo] if isinstance(s.servo, slice) else None
            s.ctrl_feed = d.ctrl[s.feed] if isinstance(s.feed, slice) else None
            # the compiled command path: the live angles, the arm's actuator inputs (servos, then the
            # feed-forwards when they follow them) and the servo references, all views of MjData
            s.fast = None
            if s.q_view is not None and s.act_view is not None and s.ctrl_servo is not None:
                n = s.arm.n
                if s.ctrl_feed is None:
                    s.fast = (s.q_view, s.ctrl_servo, s.act_view)
                elif isinstance(s.servo, slice) and s.feed.start == s.servo.start + n:
                    s.fast = (s.q_view, d.ctrl[s.servo.start : s.servo.start + 2 * n], s.act_view)
        self._t = 0.0
        # called with the arm's name before each velocity command (TorqueDrive: it ends torque mode)
        self._before_command: Callable[[str], None] | None = None
        self._k = 0  # physics steps done
        self._active: dict[tuple[int, int], tuple[Contact, list[int]]] = {}
        self.contacts: list[Contact] = []
        self._last_dt, self._last_n = -1.0, 0
        self._video = None
        self._frame_every = 0
        if video is not None:
            from baxter_redundancy.mujoco.render import VideoRecorder

            fps = positive_real(video_fps, "video_fps", "1/s")
            self._video = VideoRecorder(video, fps)  # InputError: a folder, or no such folder
            self._frame_every = max(1, round(1.0 / (fps * self._ts)))
            try:
                self._video.frame(self.mj_model, self.mj_data)
            except BaseException:
                self._video.abort()  # no temporary left behind
                raise
        self._viewer: Any = None
        if viewer:
            from baxter_redundancy.mujoco.viewer import open_viewer

            self._viewer = open_viewer(self.mj_model, self.mj_data)
        # no mocap obstacle, video or viewer: step() has a short path for one physics step
        self._plain = not self._mocap and self._video is None and self._viewer is None

    # ---- protocol ---------------------------------------------------------------
    @property
    def timestep(self) -> float:
        """The physics step (s)."""
        return self._ts

    @property
    def obstacles(self) -> tuple[Any, ...]:
        """The obstacles of the model (geometry Obstacles: the spheres first, then the scene's)."""
        return self._bm.obstacles

    def joint_state(self, arm: str) -> JointState:
        """Measured joint angles (rad) and velocities (rad/s) (n,) after the last step."""
        s = self._get(arm)
        return JointState(self.mj_data.qpos[s.qpos].copy(), self.mj_data.qvel[s.dof].copy(), self._t)

    def positions(self, arm: str) -> NDArray[np.float64]:
        """Measured joint angles (n,) (rad): a live read-only view when possible (the fast path).

        (This robot does not execute its commands exactly: :attr:`Robot.executes_exactly` is False.)
        """
        s = self._get(arm)
        return s.q_view if s.q_view is not None else self.mj_data.qpos[s.qpos]

    def velocities(self, arm: str) -> NDArray[np.float64]:
        """Measured joint velocities (n,) (rad/s) after the last step: a live read-only view when
        possible (the loop's fast path for recording what was executed)."""
        s = self._get(arm)
        return s.qd_view if s.qd_view is not None else self.mj_data.qvel[s.dof]

    def tool_pose(self, arm: str) -> NDArray[np.float64]:
        """MuJoCo's pose of the tool site in {B} (4, 4)."""
        sid = self._bm.site[arm]
        T = np.eye(4)
        T[:3, :3] = self.mj_data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = self.mj_data.site_xpos[sid]
        return T

    def command_velocity(self, arm: str, qdot: ArrayLike, horizon: float | None = None) -> bool:
        """Send a joint-velocity command; False (and a ``rejected`` event) if invalid (see SimulatedRobot).

        Raises:
            InputError: ``qdot`` not real numbers, or an invalid ``horizon``.
        """
        try:
            s = self._arms.get(arm)
        except TypeError:  # (a list is no arm's name)
            s = None
        if s is None:
            s = self._get(arm)  # raises
        if self._before_command is not None:  # a TorqueDrive: a velocity command ends torque mode
            self._before_command(arm)
        v = as_command(qdot)
        h = self._mode.look_ahead(horizon)
        fast = s.fast
        if fast is not None and v.shape == fast[0].shape:
            # the fast path: check and actuator writes compiled in one call; an accepted, uncapped
            # command in velocity mode has no event, anything else goes through VelocityMode below
            q, ctrl, act = fast
            status, _, sat = _mk.command(q, v, s.limits, h, s.cmd, ctrl, act)
            if status == _OK and sat < 0 and s.velocity_mode:
                s.qdot = s.cmd  # (VelocityMode rebinds qdot before any other change of cmd)
                s.last_command = self._t
                return True
            ok = self._mode.command(s, arm, q, v, h, self._t)  # the same check, with its events
            self._apply(s, hold=not ok)
            return ok
        ok = self._mode.command(s, arm, self.mj_data.qpos[s.qpos], v, h, self._t)
        self._apply(s, hold=not ok)
        return ok

    def _apply(self, s: _MjArm, hold: bool) -> None:
        """Write the arm's accepted command into the actuators (or hold where it is), scaled within
        the servo speeds (see :data:`SERVO_MARGIN`)."""
        d = self.mj_data
        if hold:
            d.act[s.act] = d.qpos[s.qpos]
        else:
            s.qdot = scale_within(s.qdot, s.limits[4])
            act = np.array(d.act[s.act])
            _mk.wind_up(np.array(d.qpos[s.qpos]), s.qdot, s.limits, act)
            d.act[s.act] = act
        d.ctrl[s.servo] = s.qdot
        if self._feed:
            d.ctrl[s.feed] = s.qdot * s.feed_gain

    def step(self, dt: float) -> None:
        """Advance by ``dt`` s (a whole number of physics steps), applying the timeout and recording contacts.

        Raises:
            InputError: ``dt`` not a finite number of seconds > 0, not below the timeout, or not a
                whole number of physics steps.
        """
        if dt != self._last_dt or type(dt) is not float:
            dt = self._mode.step_length(dt, self.rules.robot)
            n = round(dt / self._ts)
            if n < 1 or abs(n * self._ts - dt) > 1e-9 * max(1.0, dt):
                raise InputError(f"dt = {dt} s is not a whole number of {self._ts} s physics steps")
            self._last_dt, self._last_n = dt, n
        n = self._last_n
        self._mode.next_dt = dt
        m, d = self.mj_model, self.mj_data
        t_next = self._t + dt
        if n == 1 and self._plain:
            # the 1 kHz loop's case (one physics step, nothing moved by hand, nothing recorded):
            # the same sequence as below without its bookkeeping
            tmo = self._mode.timeout
            for s in self._arm_modes:
                if s.velocity_mode and s.last_command + tmo < t_next - 1e-12:
                    break
            else:
                mujoco.mj_step(m, d)
                self._k += 1
                if d.ncon or self._active:
                    self._contacts(t_next)
                self._t = t_next
                return
        expiring = []
        for name, s in self._arms.items():
            if s.velocity_mode and s.last_command + self._mode.timeout < t_next - 1e-12:
                expiring.append((s.last_command + self._mode.timeout, name, s))
        ts = self._ts
        for i in range(n):
            t = self._t + i * ts
            for t_out, name, s in expiring:
                if s.velocity_mode and t_out <= t + 1e-12:
                    self._mode.time_out(s, name, t_out)
                    self._apply(s, hold=True)
            if self._mocap:
                self._move_obstacles(t + ts)
            mujoco.mj_step(m, d)
            self._k += 1
            if d.ncon or self._active:
                self._contacts(t + ts)
            if self._video is not None and self._k % self._frame_every == 0:
                self._video.frame(m, d)
        for t_out, name, s in expiring:  # a timeout at the very end of the step
            if s.velocity_mode and t_out <= t_next + 1e-12:
                self._mode.time_out(s, name, t_out)
                self._apply(s, hold=True)
        self._t = t_next
        if self._viewer is not None and self._viewer.is_running():
            self._viewer.sync()

    def _refuse_start_contact(self) -> None:
        """Raise :class:`StartContactError` if a geom of an arm touches anything at the start."""
        d, owner = self.mj_data, self._bm.geom_owner
        worst: tuple[float, tuple[str, str], tuple[str, str]] | None = None
        for c in d.contact[: d.ncon]:
            a, b = owner.get(c.geom1, ("world", "?")), owner.get(c.geom2, ("world", "?"))
            if a[0] not in self._arms and b[0] not in self._arms:
                continue
            depth = max(0.0, -float(c.dist))
            if worst is None or depth > worst[0]:
                worst = (depth, a, b) if a[0] in self._arms else (depth, b, a)
        if worst is not None:
            depth, mine, other = worst
            rec = Contact(0.0, None, mine, other, depth)
            detail = _describe(rec, mine[0]).split(" at t = ")[0]
            raise StartContactError(
                f"the MuJoCo run would start in contact: the {mine[0]} arm's {detail} "
                f"({depth * 1e3:.3g} mm deep); move the obstacle or the start posture"
            )

    def _move_obstacles(self, t: float) -> None:
        """Place the moving obstacles (mocap bodies) at time ``t`` (s)."""
        d = self.mj_data
        for mid, ob in self._mocap:
            d.mocap_pos[mid] = ob.shape.center + ob.motion(t)[0]

    def _contacts(self, t: float) -> None:
        d, owner = self.mj_data, self._bm.geom_owner
        now: dict[tuple[int, int], float] = {}
        for c in d.contact[: d.ncon]:
            key = (min(c.geom1, c.geom2), max(c.geom1, c.geom2))
            depth = max(0.0, -float(c.dist))
            now[key] = max(now.get(key, 0.0), depth)
        for key, depth in now.items():
            if key in self._active:
                rec, idx = self._active[key]
                if depth > rec.depth:
                    rec.depth = depth
                    for i in idx:
                        e = self._events[i]
                        self._events[i] = e._replace(detail=_describe(rec, e.arm))
                continue
            a, b = owner.get(key[0], ("world", "?")), owner.get(key[1], ("world", "?"))
            rec = Contact(t, None, a, b, depth)
            self.contacts.append(rec)
            idx = []
            for who, part in {a[0]: a[1], b[0]: b[1]}.items():
                if who in self._arms:
                    idx.append(len(self._events))
                    joint = self._bm.part_joint.get((who, part), -1)
                    self._events.append(Event(t, who, "contact", joint, _describe(rec, who)))
            self._active[key] = (rec, idx)
        for key in [k for k in self._active if k not in now]:
            rec, idx = self._active.pop(key)
            rec.t_end = t
            for i in idx:
                arm = self._events[i].arm
                part = rec.a[1] if rec.a[0] == arm else rec.b[1]
                joint = self._bm.part_joint.get((arm, part), -1)
                self._events.append(Event(t, arm, "contact_end", joint, _describe(rec, arm)))

    @property
    def max_contact_depth(self) -> float:
        """The deepest penetration (m) of any contact so far (0 without contact)."""
        return max((c.depth for c in self.contacts), default=0.0)

    def render(
        self, path: str | Path | None = None, width: int = 640, height: int = 480
    ) -> NDArray[np.uint8]:
        """A still of the current state (height, width, 3) from the ``front`` camera; PNG to ``path`` if given."""
        from baxter_redundancy.mujoco.render import render_still

        return render_still(self.mj_model, self.mj_data, path, width, height)

    def close(self) -> Path | None:
        """Finish the video (if any) and close the viewer; returns the video's path."""
        out = None
        self._plain = not self._mocap
        if self._video is not None:
            out = self._video.close()
            self._video = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        return out

    def __enter__(self) -> MujocoRobot:
        return self

    def __exit__(self, *exc: object) -> None:
        if exc[0] is not None and self._video is not None:
            self._video.abort()
            self._video = None
        self.close()


def _describe(rec: Contact, arm: str) -> str:
    mine, other = (rec.a, rec.b) if rec.a[0] == arm else (rec.b, rec.a)
    who = other[1] if other[0] in ("obstacle", "body") else f"the {other[0]} arm's {other[1]}"
    if other[0] == arm:
        who = f"its own {other[1]}"
    end = "" if rec.t_end is None else f", ended at t = {rec.t_end:.4g} s"
    return (
        f"{mine[1]} touches {who} at t = {rec.t_start:.4g} s: depth {rec.depth * 1e3:.3g} mm "
        f"(deepest so far){end}"
    ).replace(" (deepest so far), ended", " (deepest), ended")
