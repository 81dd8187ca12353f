"""Baxter's own behaviour behind its topics, as plain Python (no ROS, no clock of its own).

What ``baxter_interface`` (Rethink's SDK 1.2.0) relies on, emulated for the sim node:

* :class:`AssemblyStateMachine`: enable / disable, the software e-stop (``/robot/set_super_stop``)
  and reset (``/robot/set_super_reset``), and the e-stop button, as ``/robot/state`` reports them.
* :class:`ArmCommand`: the arm's control mode and the last command of each joint (a command may
  name a subset of the joints), the position servo (``POSITION_MODE`` / ``RAW_POSITION_MODE``)
  within Baxter's speed limits scaled by ``set_speed_ratio``.
* :class:`ElectricGripper`: Rethink's electric gripper (calibrate, go to a position, force, open,
  close, stop), as ``/robot/end_effector/<side>_gripper/state`` reports it.
* :class:`HeadServo`: the head's pan (``HeadPanCommand``) and nod.

Each is advanced by the caller (:class:`~baxter_redundancy.ros.node.SimNodeCore`) on its clock.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

SDK_VERSION = "1.2.0"  # the rethink/software_version served (baxter_interface 1.2.0 accepts only 1.2.0)

POSITION_MODE, VELOCITY_MODE, TORQUE_MODE, RAW_POSITION_MODE = 1, 2, 3, 4  # JointCommand.msg
DEFAULT_SPEED_RATIO = 0.3  # baxter_interface: "The default ratio is 0.3"
SERVO_TAU = 0.05  # s: time constant of the position servo's approach to its target (our choice)
# s: the position servo reaches its speed cap in this time (its acceleration: cap / SERVO_RAMP); a
# velocity step would have a physics backend's servo overshoot the cap (measured on MuJoCo, s0 at
# 0.2 rad/s: 11 % with a step, 29 % at 0.6 rad/s). 0.25 s is the closed loop's default (full speed in
# 0.25 s). It brakes four times as hard (SERVO_BRAKE): a stop as slow as the start failed Rethink's
# trajectory action server's check (every joint below 0.25 rad/s 0.1 s after the trajectory's end).
SERVO_RAMP = 0.25
SERVO_BRAKE = SERVO_RAMP / 4

# AssemblyState.msg
ESTOP_BUTTON_UNPRESSED, ESTOP_BUTTON_PRESSED, ESTOP_BUTTON_RELEASED = 0, 1, 3
ESTOP_SOURCE_NONE, ESTOP_SOURCE_USER, ESTOP_SOURCE_BRAIN = 0, 1, 4


@dataclass
class AssemblyStateMachine:
    """The robot's enable / e-stop state (``baxter_core_msgs/AssemblyState``).

    * ``enable(True)`` enables unless stopped; ``enable(False)`` disables.
    * ``stop()`` (``set_super_stop``, software): stopped, disabled, source "brain" (software).
    * ``press_button()``: the red button: stopped, disabled, button pressed, source "user";
      ``release_button()``: button released, still stopped until a reset.
    * ``reset()`` (``set_super_reset``): with the button not pressed, clears stopped / error / source
      and leaves the robot disabled (``RobotEnable.reset`` waits for exactly that).
    """

    enabled: bool = False
    stopped: bool = False
    error: bool = False
    estop_button: int = ESTOP_BUTTON_UNPRESSED
    estop_source: int = ESTOP_SOURCE_NONE

    @property
    def ready(self) -> bool:
        """Ready to move: enabled, not stopped, no error."""
        return self.enabled and not self.stopped and not self.error

    def enable(self, on: bool) -> bool:
        """Enable (``on``) or disable; returns whether the state is now as asked (stopped: not enabled)."""
        if on and (self.stopped or self.error):
            return False
        self.enabled = bool(on)
        return True

    def stop(self) -> None:
        """The software e-stop (``/robot/set_super_stop``)."""
        self.stopped, self.enabled = True, False
        if self.estop_source == ESTOP_SOURCE_NONE:
            self.estop_source = ESTOP_SOURCE_BRAIN

    def press_button(self) -> None:
        """The e-stop button pressed."""
        self.stopped, self.enabled = True, False
        self.estop_button, self.estop_source = ESTOP_BUTTON_PRESSED, ESTOP_SOURCE_USER

    def release_button(self) -> None:
        """The e-stop button released (the robot stays stopped until reset)."""
        if self.estop_button == ESTOP_BUTTON_PRESSED:
            self.estop_button = ESTOP_BUTTON_RELEASED

    def reset(self) -> bool:
        """``/robot/set_super_reset``: False (nothing changes) while the button is pressed."""
        if self.estop_button == ESTOP_BUTTON_PRESSED:
            return False
        self.enabled = self.stopped = self.error = False
        self.estop_button, self.estop_source = ESTOP_BUTTON_UNPRESSED, ESTOP_SOURCE_NONE
        return True

    def message(self) -> dict[str, Any]:
        """The ``/robot/state`` fields."""
        return {
            "ready": self.ready,
            "enabled": self.enabled,
            "stopped": self.stopped,
            "error": self.error,
            "estop_button": self.estop_button,
            "estop_source": self.estop_source,
        }


class CommandError(ValueError):
    """A joint command the robot ignores (unknown joint names, mismatched lengths, not finite)."""


@dataclass
class ArmCommand:
    """One arm's control mode and the last command of each joint, with the position servo.

    The robot keeps each joint's command in memory per mode: a command naming a subset of the
    joints updates those joints; the others keep their last command in that mode, or hold (zero
    velocity, their current angle) when the arm comes from another mode.

    Args:
        joints: the arm's joint names, (7,).
        vmax: Baxter's joint speed limits (rad/s), (7,).
        lower: lower joint limits (rad), (7,); position targets are clipped into the limits.
        upper: upper joint limits (rad), (7,).
        margin: the fraction of the position-mode speed cap the servo keeps free, in [0, 0.5)
            (a physics backend's servo tracks a velocity with some overshoot: the sim node gives
            the MuJoCo backend's ``servo_margin``; 0 on the kinematic one).
    """

    joints: tuple[str, ...]
    vmax: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    mode: int = POSITION_MODE
    speed_ratio: float = DEFAULT_SPEED_RATIO
    target: NDArray[np.float64] | None = None  # position mode: the target angles (rad); None: hold here
    velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(7))
    margin: float = 0.0
    servo: NDArray[np.float64] | None = None  # the position servo's last output (rad/s), None: at rest
    torque: NDArray[np.float64] = field(default_factory=lambda: np.zeros(7))  # torque mode (N m)

    def set_speed_ratio(self, ratio: float) -> float:
        """``set_speed_ratio`` (clipped into [0, 1], as the SDK documents); returns the ratio in force.

        Raises:
            CommandError: not a finite number.
        """
        if not math.isfinite(ratio):
            raise CommandError(f"set_speed_ratio must be a finite number, got {ratio}")
        self.speed_ratio = min(1.0, max(0.0, float(ratio)))
        return self.speed_ratio

    def _merge(self, names: Sequence[str], values: Sequence[float], base: NDArray[np.float64]) -> NDArray:
        if len(names) != len(values):
            raise CommandError(f"{len(names)} names but {len(values)} values")
        unknown = [n for n in names if n not in self.joints]
        if unknown or len(set(names)) != len(names):
            raise CommandError(
                f"a command names each of {', '.join(self.joints)} at most once, got {list(names)}"
            )
        out = np.array(base, dtype=np.float64)
        for n, v in zip(names, values, strict=True):
            if not math.isfinite(float(v)):
                raise CommandError(f"{n}: {v} is not finite")
            out[self.joints.index(n)] = float(v)
        return out

    def command(
        self, mode: int, names: Sequence[str], values: Sequence[float], q: NDArray[np.float64]
    ) -> None:
        """Apply a ``JointCommand`` (mode 1, 2, 3 or 4) at the current angles ``q`` (rad, (7,)).

        Torque mode (3): the joints not named get zero torque (gravity compensation alone) when the
        arm comes from another mode; the torque limits are the backend's check.

        Raises:
            CommandError: the robot ignores it (the mode and commands stay as they were).
        """
        if mode in (POSITION_MODE, RAW_POSITION_MODE):
            base = (
                self.target
                if self.mode in (POSITION_MODE, RAW_POSITION_MODE) and self.target is not None
                else q
            )
            target = np.clip(self._merge(names, values, base), self.lower, self.upper)
            if self.mode not in (POSITION_MODE, RAW_POSITION_MODE):  # the servo starts from the
                self.servo = self.velocity.copy() if self.mode == VELOCITY_MODE else None  # command
            self.mode, self.target = mode, target
        elif mode == VELOCITY_MODE:
            base = self.velocity if self.mode == VELOCITY_MODE else np.zeros(len(self.joints))
            self.velocity = self._merge(names, values, base)
            self.mode = VELOCITY_MODE
        elif mode == TORQUE_MODE:
            base = self.torque if self.mode == TORQUE_MODE else np.zeros(len(self.joints))
            self.torque = self._merge(names, values, base)
            self.mode = TORQUE_MODE
        else:
            raise CommandError(f"mode {mode} is not a mode this arm takes")

    def hold(self, q: NDArray[np.float64]) -> None:
        """Position mode at ``q`` (what the robot does after a command timeout, disable or e-stop)."""
        self.mode, self.target = POSITION_MODE, np.array(q, dtype=np.float64)
        self.velocity = np.zeros(len(self.joints))
        self.torque = np.zeros(len(self.joints))
        self.servo = None

    def servo_velocity(self, q: NDArray[np.float64], dt: float = 0.0) -> NDArray[np.float64]:
        """Position mode: the joint velocity (rad/s, (7,)) toward the target from ``q``.

        Each joint at most ``cap = (1 - margin) speed_ratio vmax``, accelerating at
        ``a = cap / SERVO_RAMP`` and braking at ``b = cap / SERVO_BRAKE``: the speed is
        ``min(cap, sqrt(2 b |e|), |e| / SERVO_TAU)`` toward the target (``e`` rad away; the braking
        curve, then a first-order approach of time constant :data:`SERVO_TAU`); from the last output
        it grows by at most ``a dt`` and falls by at most ``b dt``. ``dt`` is the time (s) this output
        will be applied for; 0 asks without advancing the servo (no rate limit). Zero without a target.
        """
        n = len(self.joints)
        if self.target is None:
            return np.zeros(n)
        cap = (1.0 - self.margin) * self.speed_ratio * self.vmax
        accel, brake = cap / SERVO_RAMP, cap / SERVO_BRAKE
        e = self.target - q
        mag = np.minimum(np.minimum(cap, np.sqrt(2.0 * brake * np.abs(e))), np.abs(e) / SERVO_TAU)
        v = np.copysign(mag, e)
        if dt > 0.0:
            prev = self.servo if self.servo is not None else np.zeros(n)
            # never from faster than the joint can move (a velocity-mode command past the caps), and
            # braking at least as hard as from the last output's own speed: an output above the cap
            # (a lowered speed ratio, ratio 0) stops within SERVO_BRAKE s instead of running on
            prev = np.clip(prev, -self.vmax, self.vmax)
            brake = np.maximum(brake, np.abs(prev) / SERVO_BRAKE)
            # away from zero at most a dt, toward it at most b dt (and past it at most a dt)
            pos = prev >= 0.0
            hi = np.where(pos, prev + accel * dt, np.minimum(prev + brake * dt, accel * dt))
            lo = np.where(pos, np.maximum(prev - brake * dt, -accel * dt), prev - accel * dt)
            v = np.clip(v, lo, hi)
            self.servo = v
        return v


# --- the electric gripper ----------------------------------------------------------------------------
GRIPPER_PARAMETERS = {"velocity": 50.0, "moving_force": 40.0, "holding_force": 30.0, "dead_zone": 5.0}
GRIPPER_FULL_SPEED = 100.0  # %/s of travel at velocity 100 (our choice: the full stroke in about 1 s)
CALIBRATION_TIME = 0.5  # s (our choice)
GRIPPER_ID = 65664  # EndEffectorId the SDK echoes back in its commands (any fixed value)


def _finite(v: Any) -> bool:
    """``v`` a finite real number of a JSON argument (an integer of 400 digits is none: no float holds it)."""
    return isinstance(v, int | float) and not isinstance(v, bool) and -1e300 < v < 1e300


@dataclass
class ElectricGripper:
    """Rethink's electric parallel gripper, without an object between its fingers (it never grips).

    Position in % of the stroke (0 closed, 100 open), force in % of the maximum. It starts
    uncalibrated and open, as after power-up; ``go`` before ``calibrate`` is ignored (the SDK
    refuses it itself).
    """

    position: float = 100.0
    target: float = 100.0
    calibrated: bool = False
    calibrating: float = 0.0  # s of calibration left
    error: bool = False
    parameters: dict[str, float] = field(default_factory=lambda: dict(GRIPPER_PARAMETERS))
    command_name: str = ""
    command_sender: str = ""
    command_sequence: int = 0

    @property
    def moving(self) -> bool:
        return self.calibrating > 0.0 or abs(self.target - self.position) > 1e-9

    def command(self, command: str, args: str, sender: str = "", sequence: int = 0) -> None:
        """An ``EndEffectorCommand`` (``command`` name, JSON ``args``).

        A command repeating the last one's ``sender`` and ``sequence`` (> 0) is the same command
        again (``baxter_interface`` re-sends a blocking command until the state acknowledges it):
        it is acknowledged, not restarted.
        """
        if sequence and (sender, sequence) == (self.command_sender, self.command_sequence):
            return
        self.command_name, self.command_sender, self.command_sequence = command, sender, sequence
        try:
            a = json.loads(args) if args else {}
        except (ValueError, RecursionError):  # not JSON, or nested thousands deep: no arguments
            a = {}
        if not isinstance(a, dict):
            a = {}
        if command == "calibrate":
            self.calibrating, self.calibrated = CALIBRATION_TIME, False
            self.target = self.position
        elif command == "clear_calibration":
            self.calibrated, self.calibrating = False, 0.0
            self.target = self.position
        elif command == "configure":
            for k, v in a.items():
                if k in self.parameters and _finite(v):
                    self.parameters[k] = min(100.0, max(0.0, float(v)))
        elif command in ("reset", "reboot"):
            self.error = False
            self.target = self.position
        elif command == "stop":
            self.target = self.position
        elif command == "go" and self.calibrated and not self.calibrating:
            p = a.get("position")
            if _finite(p):
                self.target = min(100.0, max(0.0, float(p)))
        elif command == "release" and self.calibrated:
            self.target = 100.0
        elif command == "grip" and self.calibrated:
            self.target = 0.0

    def step(self, dt: float) -> None:
        """Advance ``dt`` s: calibration, and travel at ``velocity`` % of the full speed."""
        if self.calibrating > 0.0:
            self.calibrating -= dt
            if self.calibrating <= 0.0:
                self.calibrating, self.calibrated = 0.0, True
                self.position = self.target = 100.0  # calibration ends open
            return
        speed = GRIPPER_FULL_SPEED * self.parameters["velocity"] / 100.0
        err = self.target - self.position
        self.position = (
            self.target if abs(err) <= speed * dt else self.position + math.copysign(speed * dt, err)
        )

    def state(self) -> dict[str, Any]:
        """The ``EndEffectorState`` fields but the header-like ``timestamp``."""
        true, false = 1, 0
        moving = self.moving
        return {
            "id": GRIPPER_ID,
            "enabled": true,
            "calibrated": true if self.calibrated else false,
            "ready": false if self.calibrating > 0.0 or self.error else true,
            "moving": true if moving else false,
            "gripping": false,
            "missed": false,
            "error": true if self.error else false,
            "reverse": false,
            "position": float(self.position),
            "force": float(self.parameters["moving_force"] if moving else 0.0),
            "state": json.dumps({"position": self.position}),
            "command": self.command_name,
            "command_sender": self.command_sender,
            "command_sequence": self.command_sequence,
        }

    @staticmethod
    def properties() -> dict[str, Any]:
        """The ``EndEffectorProperties`` fields (an electric gripper)."""
        return {
            "id": GRIPPER_ID,
            "ui_type": 2,  # ELECTRIC_GRIPPER
            "manufacturer": "Rethink Research Robot",
            "product": "Electric Parallel Gripper (simulated)",
            "serial_number": "",
            "hardware_rev": "",
            "firmware_rev": "1.2.0",
            "firmware_date": "2015/01/01 00:00:00",  # after the SDK's "warn" date: no version warning
            "has_calibration": True,
            "controls_grip": True,
            "senses_grip": True,
            "reverses_grip": False,
            "controls_force": True,
            "senses_force": True,
            "controls_position": True,
            "senses_position": True,
            "properties": "",
        }


# --- the head -----------------------------------------------------------------------------------------
HEAD_PAN_LIMITS = (-1.5707963, 1.5707963)  # rad (baxter.urdf head_pan limits: -pi/2 .. pi/2)
HEAD_PAN_SPEED = 1.4  # rad/s at speed ratio 1 (our choice)
NOD_TIME = 0.5  # s a nod lasts (our choice)


@dataclass
class HeadServo:
    """The head's pan joint (to a target at a speed ratio) and its nod (a short motion, then level)."""

    pan: float = 0.0
    target: float = 0.0
    speed_ratio: float = 1.0
    nodding: float = 0.0  # s of nod left

    def command_pan(self, target: float, speed_ratio: float) -> None:
        """A ``HeadPanCommand`` (rad, ratio in [0, 1]); not-finite values are ignored."""
        if math.isfinite(target) and math.isfinite(speed_ratio):
            self.target = min(HEAD_PAN_LIMITS[1], max(HEAD_PAN_LIMITS[0], float(target)))
            self.speed_ratio = min(1.0, max(0.0, float(speed_ratio)))

    def nod(self) -> None:
        """``/robot/head/command_head_nod`` true."""
        self.nodding = NOD_TIME

    def step(self, dt: float) -> None:
        """Advance ``dt`` s."""
        self.nodding = max(0.0, self.nodding - dt)
        speed = HEAD_PAN_SPEED * self.speed_ratio
        err = self.target - self.pan
        self.pan = self.target if abs(err) <= speed * dt else self.pan + math.copysign(speed * dt, err)

    def message(self) -> dict[str, Any]:
        """The ``HeadState`` fields."""
        return {
            "pan": float(self.pan),
            "isTurning": abs(self.target - self.pan) > 1e-9,
            "isNodding": self.nodding > 0.0,
            "isPanEnabled": True,
        }
