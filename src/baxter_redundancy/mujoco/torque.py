"""Joint torque mode on the MuJoCo Baxter (``JointCommand`` mode 3): :class:`TorqueDrive`.

Baxter's torque mode takes a torque per joint (N m) that the robot adds to its own gravity
compensation (the arm floats where it is under zero torque). Here the command is applied to the
arm's joints as a generalised force (MuJoCo's ``qfrc_applied``) while the arm's servo actuators
are switched off (each arm's actuators in an actuator group of their own, disabled through
``opt.disableactuator``); the model's body gravity compensation (``gravcomp = 1``) stays on, so a
zero command floats the arm as on the robot, and the joint damping and hard stops of the model
act as before.

Checked before a command reaches the physics:

* shape (n,) and every value finite, or the command is ``rejected`` (an event) and the arm holds
  where it is in position mode;
* each joint within its peak torque (thesis Table 1.7: 50 N m for s0..e1, 15 N m for w0..w2):
  a larger value is clipped to the limit, with a ``saturated`` event naming the joints (once per
  new command: a command renewed unchanged says nothing again);
* before every physics step, each joint's speed after the step, predicted from the present forces
  (MuJoCo's forward dynamics with the torque applied) as the implicit-fast integrator steps them,
  ``(M + h D) dv = h f`` (mass matrix M, joint damping D, step h; exact to rounding here): a
  joint that would pass Baxter's speed limit gets the torque that takes it to the limit instead (a
  speed-dependent torque limit, the coupling of the arm's joints included, within the peak
  torques), and after that step torque mode ends (a ``speed_exceeded`` event) and the arm holds.
  On the light wrist 15 N m from rest passes w2's 4 rad/s within one 1 ms step (11.8 rad/s), so
  a check after the step cannot keep the joint within its limit;
* after every physics step, the measured speed of each joint in torque mode against the limit (for
  what the prediction does not see, such as a new contact): past it, torque mode ends the same way;
* the command timeout: a torque command not renewed within ``timeout`` s (the robot's
  ``joint_command_timeout``, 0.2 s by default) ends torque mode with a ``timeout`` event and the
  arm holds its position. That is what Rethink's ``baxter_interface`` 1.2.0 documents for
  ``Limb.set_joint_torques`` (``limb.py``: "If the timeout is exceeded before a new
  set_joint_torques command is received, the controller will switch modes back to position mode
  for safety purposes"). The SDK 0.7.0 change log and the ``joint_torque_springs.py`` example's
  comment say the robot disables instead; the 1.2.0 docstring, the newer, is followed.

A velocity or position command to the robot (:meth:`release`, the robot's ``command_velocity`` on
the arm, or the sim node changing the mode) ends torque mode: the servo references are set to the
measured angles, then the servos are switched back on (no jump), and the velocity command runs.

Example:
    >>> import numpy as np
    >>> from baxter_redundancy.mujoco import MujocoBaxter
    >>> from baxter_redundancy.mujoco.torque import TorqueDrive
    >>> robot = MujocoBaxter()
    >>> drive = TorqueDrive(robot)
    >>> drive.command("left", np.zeros(7))
    True
    >>> for _ in range(30):  # no renewal: the command times out after 0.2 s
    ...     drive.step(0.01)
    >>> [e.kind for e in robot.events if e.kind != "velocity_mode"]  # (the hold: a zero velocity command)
    ['torque_mode', 'timeout']
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.robots.robot import Event, Robot, positive_real

__all__ = ["TorqueDrive"]

_MAX_GROUP = 30  # MuJoCo's actuator groups usable for disableactuator: 0..30


@dataclass
class _Arm:
    names: tuple[str, ...]
    dof: NDArray[np.intp]  # (n,) the joints' dof addresses
    qpos: NDArray[np.intp]  # (n,)
    actuators: NDArray[np.intp]  # the arm's actuator ids (servos, then feed-forwards)
    act: NDArray[np.intp]  # (n,) the servos' activation addresses
    bit: int  # the arm's group bit in opt.disableactuator
    limit: NDArray[np.float64]  # (n,) peak torques (N m)
    vmax: NDArray[np.float64]  # (n,) speed limits (rad/s)
    active: bool = False
    last: float = -np.inf  # robot time (s) of the last command
    tau: NDArray[np.float64] | None = None  # the last command as received (for the clip event)


class TorqueDrive:
    """Joint torque mode for the arms of a :class:`~baxter_redundancy.mujoco.MujocoBaxter`.

    Step the robot through :meth:`step` (it applies the timeout and the speed check around the
    robot's own step); the robot's velocity commands work as before on an arm not in torque mode.

    Args:
        robot: the MuJoCo Baxter (its ``mj_model``'s actuator groups are assigned here: arm k's
            actuators in group k + 1).
        timeout: the torque command timeout (s) (default: the robot's command timeout, 0.2 s).

    Raises:
        InputError: a timeout that is not a finite number > 0.
    """

    def __init__(self, robot: Robot, timeout: float | None = None) -> None:
        self.robot = robot
        self.timeout = positive_real(
            robot.timeout if timeout is None else timeout,  # type: ignore[attr-defined]
            "timeout",
            "s",
        )
        m = robot.mj_model  # type: ignore[attr-defined]
        self._m, self._d = m, robot.mj_data  # type: ignore[attr-defined]
        self._arms: dict[str, _Arm] = {}
        for k, name in enumerate(robot.arms):
            model = robot.model(name)  # type: ignore[attr-defined]
            joints = tuple(model.joint_names)
            jid = [m.joint(j).id for j in joints]
            servos = [m.actuator(f"{j}_servo").id for j in joints]
            feeds = [m.actuator(f"{j}_feed").id for j in joints if _has_actuator(m, f"{j}_feed")]
            acts = np.array(servos + feeds, dtype=np.intp)
            group = min(k + 1, _MAX_GROUP)
            m.actuator_group[acts] = group
            self._arms[name] = _Arm(
                joints,
                m.jnt_dofadr[jid].astype(np.intp),
                m.jnt_qposadr[jid].astype(np.intp),
                acts,
                m.actuator_actadr[servos].astype(np.intp),
                1 << group,
                np.asarray(model.torque_limits, dtype=np.float64),
                np.asarray(model.velocity_limits, dtype=np.float64),
            )
        # a velocity command to the robot ends torque mode (the servos are off in it: the command
        # would be accepted and never executed)
        robot._before_command = self._leave_torque_mode  # type: ignore[attr-defined]

    def _leave_torque_mode(self, arm: str) -> None:
        s = self._arms.get(arm)
        if s is not None and s.active:
            self.release(arm)

    def _get(self, arm: str) -> _Arm:
        from baxter_redundancy.errors import InputError

        try:
            return self._arms[arm]
        except KeyError:
            raise InputError(f"unknown arm {arm!r}; expected one of {', '.join(self._arms)}") from None

    def active(self, arm: str) -> bool:
        """Whether ``arm`` is in torque mode."""
        return self._get(arm).active

    def torque(self, arm: str) -> NDArray[np.float64]:
        """The torque applied to ``arm``'s joints now (N m, (n,)), after clipping (0 out of torque mode)."""
        return np.array(self._d.qfrc_applied[self._get(arm).dof])

    def _event(self, arm: str, kind: str, joint: int, detail: str) -> None:
        self.robot.events.append(Event(self.robot.time, arm, kind, joint, detail))

    def command(self, arm: str, tau: ArrayLike) -> bool:
        """A joint torque command (N m, (n,)) on top of gravity compensation; False if rejected.

        Rejected (wrong shape, a value not finite or not a real number: a string, a boolean, a complex
        value): the arm leaves torque mode and
        holds where it is (a ``rejected`` event). Values past a joint's peak torque are clipped to it
        (a ``saturated`` event, once per new command).
        """
        from baxter_redundancy.errors import InputError
        from baxter_redundancy.kinematics.chain import as_real

        s = self._get(arm)
        try:
            v = as_real(tau, "torque command")  # strings, booleans and complex values are not torques
        except InputError as exc:
            self.release(arm)
            self._event(arm, "rejected", -1, str(exc))
            return False
        if v.shape != s.limit.shape:
            self.release(arm)
            self._event(arm, "rejected", -1, f"torque command must have shape {s.limit.shape}, got {v.shape}")
            return False
        bad = np.flatnonzero(~np.isfinite(v))
        if bad.size:
            j = int(bad[0])
            self.release(arm)
            self._event(arm, "rejected", j, f"{s.names[j]} torque is {v[j]}: commands must be finite")
            return False
        clipped = np.clip(v, -s.limit, s.limit)
        over = np.flatnonzero(clipped != v)
        if over.size and (s.tau is None or not np.array_equal(v, s.tau)):
            what = ", ".join(f"{s.names[j]} {v[j]:.4g} -> {clipped[j]:.4g} N m" for j in over)
            self._event(arm, "saturated", int(over[0]), f"torque clipped at the peak torque: {what}")
        s.tau = v.copy()
        if not s.active:
            s.active = True
            self._m.opt.disableactuator |= s.bit
            self._event(arm, "torque_mode", -1, "entered joint-torque mode (gravity compensated)")
        self._d.qfrc_applied[s.dof] = clipped
        s.last = self.robot.time
        return True

    def release(self, arm: str) -> None:
        """End torque mode on ``arm`` (nothing if not in it): the arm holds where it is."""
        s = self._get(arm)
        if not s.active:
            return
        d = self._d
        d.qfrc_applied[s.dof] = 0.0
        d.act[s.act] = d.qpos[s.qpos]  # the servo references at the measured angles: no jump
        d.ctrl[s.actuators] = 0.0
        self._m.opt.disableactuator &= ~s.bit
        s.active, s.tau = False, None
        self.robot.command_velocity(arm, np.zeros(len(s.names)))  # zero velocity: hold (robot's rules)

    def expire(self) -> None:
        """End torque mode on every arm whose command is older than the timeout (a ``timeout`` event)."""
        t = self.robot.time
        for name, s in self._arms.items():
            if s.active and t - s.last >= self.timeout - 1e-9:
                self.release(name)
                self._event(
                    name, "timeout", -1, f"no torque command for {self.timeout:g} s: holding position"
                )

    def check_speed(self) -> None:
        """End torque mode on an arm with a joint past its speed limit (a ``speed_exceeded`` event)."""
        for name, s in self._arms.items():
            if not s.active:
                continue
            qd = self._d.qvel[s.dof]
            over = np.flatnonzero(np.abs(qd) > s.vmax)
            if over.size:
                j = int(over[0])
                self.release(name)
                self._event(
                    name,
                    "speed_exceeded",
                    j,
                    f"{s.names[j]} at {qd[j]:.4g} rad/s in torque mode, past its {s.vmax[j]:g} rad/s "
                    "limit: torque mode ended, holding position",
                )

    def limit_speed(self) -> list[tuple[str, int, float]]:
        """Limit the torques of the arms in torque mode so that no joint passes its speed limit in the
        next physics step (the module docstring); returns (arm, joint, predicted speed (rad/s)) of each
        arm whose torque was limited, the joint the one most past its limit (the command unchanged)."""
        m, d = self._m, self._d
        act = [(name, s) for name, s in self._arms.items() if s.active]
        if not act:
            return []
        h = float(m.opt.timestep)
        mujoco.mj_forward(m, d)  # the accelerations at this state with the torques applied (mj_step
        # recomputes the same from the same state: the step is unchanged where nothing is limited)
        M = np.empty((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        out = []
        for name, s in act:
            # the implicit-fast integrator's velocity step: (M + h D) dv = h f, f = M qacc (the forces of
            # the explicit step, constraints included), D the joint damping (the arm's servos are off);
            # the arms' joints do not share a mass matrix entry, so the arm's block is its own
            Ma = M[np.ix_(s.dof, s.dof)]
            A = h * np.linalg.inv(Ma + h * np.diag(m.dof_damping[s.dof]))  # (n, n) rad/s per N m
            v = d.qvel[s.dof] + A @ (M @ d.qacc)[s.dof]  # (n,) the predicted speed after the step
            over = np.abs(v) > s.vmax
            if not over.any():
                continue
            j = int(np.argmax(np.abs(v) / s.vmax))
            out.append((name, j, float(v[j])))
            tau = np.array(d.qfrc_applied[s.dof])
            for _ in range(len(s.dof)):  # joints newly past their limit (the coupling) join the set
                S = np.flatnonzero(over)
                lim = s.vmax[S] * (1.0 - 1e-9)  # (inside by more than the rounding of the step)
                goal = np.clip(v[S], -lim, lim)
                new = np.clip(tau[S] + np.linalg.solve(A[np.ix_(S, S)], goal - v[S]), -s.limit[S], s.limit[S])
                v = v + A[:, S] @ (new - tau[S])
                tau[S] = new
                more = over | (np.abs(v) > s.vmax * (1.0 + 1e-9))
                if np.array_equal(more, over):
                    break
                over = more
            d.qfrc_applied[s.dof] = tau
        return out

    def step(self, dt: float) -> None:
        """Advance the robot by ``dt`` s: the timeout before, the speed limit and check around the step.

        While an arm is in torque mode the step is taken one physics step at a time: before each the
        command timeout is applied (a command not renewed ends at its timeout, not at the end of a
        longer step) and the torques are limited so that no joint passes its speed limit (:meth:`limit_speed`; a torque so
        limited ends torque mode after the step), after each the speeds are checked. Checked after
        each 10 ms step only, a 15 N m wrist command reached 5.3 times its speed limit; checked after
        each 1 ms physics step, 2.9 times.

        Raises:
            InputError: ``dt`` not a finite number of seconds > 0, not below the robot's command
                timeout, or not a whole number of physics steps.
        """
        dt = positive_real(dt, "dt", "s")  # InputError: not a finite number of seconds > 0
        self.expire()
        ts = float(self._m.opt.timestep)
        n = round(dt / ts) if ts > 0.0 else 0
        if n >= 1 and abs(n * ts - dt) <= 1e-9 * max(1.0, dt) and any(s.active for s in self._arms.values()):
            for i in range(n):
                if i:  # a command not renewed ends at its timeout, also within a long step
                    self.expire()
                limited = self.limit_speed()
                self.robot.step(ts)
                for name, j, v in limited:
                    s = self._arms[name]
                    self.release(name)
                    self._event(
                        name,
                        "speed_exceeded",
                        j,
                        f"{s.names[j]} would reach {v:.4g} rad/s in torque mode, past its {s.vmax[j]:g} rad/s "
                        f"limit: the torque limited to reach the limit in this {ts * 1e3:g} ms physics step, then "
                        "torque mode ended, holding position",
                    )
                self.check_speed()
            return
        self.robot.step(dt)
        self.check_speed()


def _has_actuator(m: object, name: str) -> bool:
    try:
        m.actuator(name)  # type: ignore[attr-defined]
    except KeyError:
        return False
    return True
