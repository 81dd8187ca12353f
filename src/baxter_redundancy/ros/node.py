"""A simulated Baxter served as a ROS node on Baxter's own topics (``baxter-redundancy sim-node``).

The node holds a backend (any :class:`~baxter_redundancy.robots.Robot`: the kinematic
:class:`~baxter_redundancy.sim.SimulatedBaxter` by default, or the MuJoCo one) and serves it as the
robot does, for the project's own clients and for Rethink's SDK (``baxter_interface`` 1.2.0):

* ``/robot/limb/<side>/joint_command`` (``baxter_core_msgs/JointCommand``): mode 2 (velocity) goes to
  the backend, which applies Baxter's rules (limit look-ahead, speed caps); modes 1 and 4 (position,
  raw position) drive a joint position servo within ``set_speed_ratio`` times Baxter's speed limits;
  mode 3 (torque) is simulated on the MuJoCo backend (:class:`~baxter_redundancy.mujoco.torque.TorqueDrive`:
  gravity compensated, clipped to the peak torques, the limb's timeout back to a position hold) and
  refused once per arm on the kinematic one (the arm holds). A command may name a subset of the joints
  (the others keep their last command in that mode). The robot's behaviour itself (modes, servo,
  e-stop, gripper, head) is :mod:`~baxter_redundancy.ros.emulation`'s, free of ROS.
* per-limb ``joint_command_timeout``, ``set_speed_ratio``; ``/robot/set_super_enable``,
  ``set_super_stop``, ``set_super_reset``; ``/robot/joint_state_publish_rate``; the head's pan and
  nod commands; each gripper's ``command``; ``/robot/digital_io/command`` (the navigator lights);
  ``/robot/analog_io/command`` (the torso fan, :data:`ANALOG_IO`).
* publishes ``/robot/joint_states`` (both arms plus ``head_nod``, ``head_pan``, ``torso_t0``, sorted
  by name: clients map by name) and ``/robot/limb/<side>/endpoint_state`` at ``rate`` Hz (100 by
  default, as the robot); ``/robot/state`` (``AssemblyState``), the head's state and the grippers'
  states at ``state_rate`` Hz (10: our choice); the grippers' properties, the navigators' and the
  digital and analog I/O states latched (static but for the lights and the fan); the rosparam
  ``rethink/software_version``.

* answers each arm's IK service ``/ExternalTools/<side>/PositionKinematicsNode/IKService``
  (``SolvePositionIK``, by :mod:`~baxter_redundancy.ros.ik_service`) and the camera services
  (``/cameras/list`` names the robot's cameras; ``/cameras/open`` refuses: no camera is simulated),
  on a transport that serves services (:meth:`~baxter_redundancy.ros.transport.RospyTransport.serve`).

The backend's clock follows the node's monotonic clock: before a command is applied and before
each publication the backend is stepped to "now" (in steps of at most :data:`SERVO_DT`, the servo
updated before each), so a command acts from the moment it arrives. Every computation a message
triggers is run once before anything is advertised (:meth:`SimNodeCore.warm`).

:class:`SimNodeCore` is that logic without a network (the dry run drives it on a virtual clock);
:class:`SimNode` spins it over a :class:`~baxter_redundancy.ros.transport.Transport`.

A robot is served once per master: :class:`SimNode` refuses to start (:class:`SecondPublisherError`)
when ``/robot/joint_states`` already has a publisher there (a Baxter, or another sim node), since
two publishers would interleave two robots' states on one topic; ``allow_second_publisher`` says
that this is wanted.
"""

from __future__ import annotations

import errno
import inspect
import math
import threading
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import BaxterRedundancyError, InputError
from baxter_redundancy.robots import baxter as _baxter
from baxter_redundancy.robots.robot import Event, Robot, positive_real
from baxter_redundancy.ros import emulation, msgs
from baxter_redundancy.ros.transport import RosConnectionError, Transport
from baxter_redundancy.sim.baxter import COMMAND_TIMEOUT  # Baxter's description (robots/baxter)

EXTRA_JOINTS = ("head_nod", "head_pan", "torso_t0")  # published at 0: a client must pick its joints by name
STATE_RATE = 10.0  # Hz of /robot/state (our choice)
DEFAULT_RATE = 100.0  # Hz of /robot/joint_states (Baxter's default)
MAX_RATE = 1000  # Hz: the highest joint_state_publish_rate served (the robot's documented maximum is 1 kHz)
SERVO_DT = 0.01  # s: the longest step between two updates of the position servo (whatever the rates)
VELOCITY_RESEND = 0.05  # s: a velocity command in force is renewed to the backend this often
NAVIGATORS = ("left", "right", "torso_left", "torso_right")
LIGHTS = tuple(f"{n}_{w}_light" for n in NAVIGATORS for w in ("inner", "outer"))
#: The digital I/O served (static; the lights follow /robot/digital_io/command).
DIGITAL_IO = LIGHTS + tuple(
    f"{s}_{b}"
    for s in ("left", "right")
    for b in ("lower_button", "upper_button", "lower_cuff", "shoulder_button")
)
#: The analog I/O served: ``{name: (is_output, value at start)}``. ``torso_fan`` is the output
#: Rethink's ``analog_io_rampup.py`` drives (0..100 %); the inputs are static: the navigators' wheels
#: at 0 and the hands' range sensors at 65535 (our choice for "nothing in range").
ANALOG_IO = {
    "torso_fan": (True, 0.0),
    "left_hand_range": (False, 65535.0),
    "right_hand_range": (False, 65535.0),
    **{f"{n}_wheel": (False, 0.0) for n in NAVIGATORS},
}
#: The cameras ``/cameras/list`` names (the robot's), so that ``CameraController(name)`` constructs as
#: on the robot; ``/cameras/open`` refuses each with ENODEV (the SDK raises ``OSError(19, "Failed to
#: open camera")``) and ``/cameras/close`` answers EINVAL (not open, which the SDK accepts). No image
#: is published: a static picture would let a vision program run on an image that does not follow
#: the arm, silently.
CAMERAS = ("head_camera", "left_hand_camera", "right_hand_camera")
_EPS = 1e-9  # s: a message due within this of now is due now (the grid sums periods in floating point)


class SimNodeCore:
    """Baxter's topics over a backend, on a clock given by the caller (no network, no threads).

    The robot's own behaviour (modes and the position servo, the e-stop, the gripper, the head) is
    :mod:`~baxter_redundancy.ros.emulation`'s; this class routes messages to it and to the backend.

    Args:
        backend: the simulated robot (default: a SimulatedBaxter at the neutral pose).
        rate: joint-state rate (Hz), > 0 (``/robot/joint_state_publish_rate`` changes it).
        state_rate: ``/robot/state`` rate (Hz), > 0.
        enabled: whether the robot starts enabled (the real one starts disabled).
        horizon: look-ahead (s) of the limit check of an incoming command (default: one state period,
            at most :data:`SERVO_DT`).
        on_event: called with each event of the backend or the node, as it happens.
        torque: the torque-mode drive of the backend (``command``, ``release``, ``active``,
            ``step``, ``expire`` as :class:`~baxter_redundancy.mujoco.torque.TorqueDrive`), None for
            none (torque commands refused, once per arm), or ``"auto"``: a TorqueDrive on a MuJoCo
            backend, none on another.

    Raises:
        InputError: a rate or horizon that is not a finite number > 0.
    """

    def __init__(
        self,
        backend: Robot | None = None,
        rate: float = DEFAULT_RATE,
        state_rate: float = STATE_RATE,
        enabled: bool = True,
        horizon: float | None = None,
        on_event: Callable[[Event], None] | None = None,
        torque: Any = "auto",
    ) -> None:
        if backend is None:
            from baxter_redundancy.sim import SimulatedBaxter

            backend = SimulatedBaxter()
        self.backend = backend
        self.period = 1.0 / positive_real(rate, "rate", "Hz")
        self.state_period = 1.0 / positive_real(state_rate, "state_rate", "Hz")
        # one state period, but no longer than the backend's step: a low --rate must not reject the
        # commands a 100 Hz node takes (at 0.5 Hz a 2 s look-ahead refused 1.5 rad/s 1.7 rad from a limit)
        self.horizon = (
            min(self.period, SERVO_DT) if horizon is None else positive_real(horizon, "horizon", "s")
        )
        self.assembly = emulation.AssemblyStateMachine(enabled=bool(enabled))
        self.on_event = on_event
        self.events: list[Event] = []
        self._t0: float | None = None
        self._next_js = self._next_rs = -math.inf
        self._n_backend_events = len(backend.events)
        model = getattr(backend, "model", None)
        self.models = {a: (model(a) if model else _baxter.arm(a)) for a in backend.arms}
        self.joints = {a: tuple(self.models[a].joint_names) for a in backend.arms}
        names = [n for a in backend.arms for n in self.joints[a]] + list(EXTRA_JOINTS)
        self.names = sorted(names)
        self._index = {a: np.array([self.names.index(n) for n in self.joints[a]]) for a in backend.arms}
        default_timeout = float(getattr(backend, "timeout", COMMAND_TIMEOUT))
        margin = float(getattr(backend, "servo_margin", 0.0))  # MuJoCo's: its servo's overshoot room
        self.arm = {
            a: emulation.ArmCommand(
                self.joints[a],
                np.asarray(m.velocity_limits, dtype=np.float64),
                np.asarray(m.lower, dtype=np.float64),
                np.asarray(m.upper, dtype=np.float64),
                margin=margin,
            )
            for a, m in self.models.items()
        }
        self.timeout = dict.fromkeys(backend.arms, default_timeout)  # s, per limb (joint_command_timeout)
        self._last_command = dict.fromkeys(backend.arms, -math.inf)  # backend time of the last command
        self._sent = dict.fromkeys(backend.arms, -math.inf)  # backend time a velocity was last forwarded
        self._refused_torque: set[str] = set()
        if isinstance(torque, str) and torque == "auto":
            torque = None
            if hasattr(backend, "mj_model"):  # the MuJoCo Baxter: torque mode is simulated
                from baxter_redundancy.mujoco.torque import TorqueDrive

                torque = TorqueDrive(backend)
        self.torque = torque
        self._step = torque.step if torque is not None else backend.step
        self.grippers = {a: emulation.ElectricGripper() for a in backend.arms}
        self.head = emulation.HeadServo()
        self.lights: dict[str, bool] = dict.fromkeys(LIGHTS, False)
        self.analog = {name: value for name, (_, value) in ANALOG_IO.items()}
        self._io_changed = True
        self._topics: dict[str, tuple[str, str]] = {}
        for a in backend.arms:
            self._topics[msgs.joint_command_topic(a)] = ("command", a)
            self._topics[msgs.timeout_topic(a)] = ("timeout", a)
            self._topics[msgs.speed_ratio_topic(a)] = ("speed_ratio", a)
            self._topics[msgs.gripper_topic(a, "command")] = ("gripper", a)
        self._topics[msgs.SET_SUPER_ENABLE] = ("enable", "")
        self._topics[msgs.SET_SUPER_STOP] = ("stop", "")
        self._topics[msgs.SET_SUPER_RESET] = ("reset", "")
        self._topics[msgs.JOINT_STATE_PUBLISH_RATE] = ("rate", "")
        self._topics[msgs.HEAD_PAN_COMMAND] = ("pan", "")
        self._topics[msgs.HEAD_NOD_COMMAND] = ("nod", "")
        self._topics[msgs.DIGITAL_OUTPUT_COMMAND] = ("output", "")
        self._topics[msgs.ANALOG_OUTPUT_COMMAND] = ("analog_output", "")
        params = inspect.signature(backend.command_velocity).parameters
        self._kw = {"horizon": self.horizon} if "horizon" in params else {}
        self._quantum = float(getattr(backend, "timestep", 0.0) or 0.0)  # s: MuJoCo's physics step
        self.received = 0

    @property
    def enabled(self) -> bool:
        """Whether the robot is enabled (and so moves)."""
        return self.assembly.enabled

    @enabled.setter
    def enabled(self, value: bool) -> None:
        self.assembly.enable(bool(value))

    _KINDS: ClassVar[dict[str, str]] = {
        "command": "command",
        "timeout": "float64",
        "speed_ratio": "float64",
        "enable": "bool",
        "stop": "empty",
        "reset": "empty",
        "rate": "uint16",
        "pan": "head_pan",
        "nod": "bool",
        "gripper": "ee_command",
        "output": "digital_output",
        "analog_output": "analog_output",
    }

    def subscriptions(self) -> dict[str, str]:
        """``{topic: message type}`` the node subscribes to."""
        return {topic: msgs.TYPES[self._KINDS[kind]] for topic, (kind, _) in self._topics.items()}

    def publications(self) -> dict[str, tuple[str, bool]]:
        """``{topic: (message type, latched)}`` the node publishes."""
        out = {
            msgs.JOINT_STATES: (msgs.TYPES["joint_states"], False),
            msgs.ROBOT_STATE: (msgs.TYPES["state"], False),
            msgs.HEAD_STATE: (msgs.TYPES["head_state"], False),
        }
        for a in self.backend.arms:
            out[msgs.endpoint_state_topic(a)] = (msgs.TYPES["endpoint_state"], False)
            out[msgs.gripper_topic(a, "state")] = (msgs.TYPES["ee_state"], False)
            out[msgs.gripper_topic(a, "properties")] = (msgs.TYPES["ee_properties"], True)
        for nav in NAVIGATORS:
            out[msgs.navigator_topic(nav)] = (msgs.TYPES["navigator"], True)
        for io in DIGITAL_IO:
            out[msgs.digital_io_topic(io)] = (msgs.TYPES["digital_io"], True)
        for io in ANALOG_IO:
            out[msgs.analog_io_topic(io)] = (msgs.TYPES["analog_io"], True)
        return out

    def services(self) -> dict[str, tuple[str, Callable[[dict[str, Any]], dict[str, Any]]]]:
        """``{service: (type, handler)}`` the node answers: each arm's IK service.

        A handler takes the request as plain data and returns the response; it reads the arm's
        current angles once (call it under the node's lock, or from the thread that drives the node).
        """
        from baxter_redundancy.ros.ik_service import solve_position_ik

        def ik(arm: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
            def answer(request: dict[str, Any]) -> dict[str, Any]:
                q = self.backend.joint_state(arm).position
                return solve_position_ik(self.models[arm], request, q)

            return answer

        out = {msgs.ik_service_name(a): (msgs.TYPES["solve_ik"], ik(a)) for a in self.backend.arms}
        out[msgs.CAMERAS_LIST] = (msgs.TYPES["list_cameras"], lambda req: {"cameras": list(CAMERAS)})
        out[msgs.CAMERAS_OPEN] = (msgs.TYPES["open_camera"], self._open_camera)
        out[msgs.CAMERAS_CLOSE] = (msgs.TYPES["close_camera"], lambda req: {"err": errno.EINVAL})
        return out

    def _open_camera(self, request: dict[str, Any]) -> dict[str, Any]:
        """``/cameras/open``: refused with ENODEV (the simulators have no camera; see :data:`CAMERAS`)."""
        name = str(request.get("name", ""))
        self._note(
            Event(
                self.backend.time,
                "",
                "ignored",
                -1,
                f"/cameras/open {name!r}: the simulated Baxter has no cameras (refused: ENODEV)",
            )
        )
        return {"err": errno.ENODEV}

    def _note(self, e: Event) -> None:
        self.events.append(e)
        if self.on_event is not None:
            self.on_event(e)

    def _flush_backend_events(self) -> None:
        ev = self.backend.events
        while self._n_backend_events < len(ev):
            self._note(ev[self._n_backend_events])
            self._n_backend_events += 1

    def advance(self, now: float) -> None:
        """Step the robot to ``now`` (s on the caller's clock), in steps of at most :data:`SERVO_DT`.

        Before each step the position servo (and a velocity command in force) is sent to the
        backend, and a velocity command older than its limb's timeout ends in a hold.
        """
        if self._t0 is None:
            self._t0 = now - self.backend.time
        limit = min(SERVO_DT, 0.5 * float(getattr(self.backend, "timeout", COMMAND_TIMEOUT)))
        quantum = self._quantum
        while True:
            dt = (now - self._t0) - self.backend.time
            if dt <= 1e-7:
                break
            h = min(dt, limit, self._until_expiry())  # a velocity command ends exactly at its timeout
            if quantum:  # a physics backend steps whole time steps; the rest waits for the next call
                k = math.floor(h / quantum + 1e-9)
                if k < 1 and dt < quantum - 1e-12:
                    break
                h = max(k, 1) * quantum
            self._drive(h)
            self._step(h)
            for g in self.grippers.values():
                g.step(h)
            self.head.step(h)
        self._flush_backend_events()

    def _until_expiry(self) -> float:
        """Seconds until the first velocity or torque command in force times out (inf when none)."""
        t = self.backend.time
        ends = [
            self._last_command[a] + self.timeout[a] - t
            for a, c in self.arm.items()
            if c.mode in (emulation.VELOCITY_MODE, emulation.TORQUE_MODE)
        ]
        left = [e for e in ends if e > 1e-9]
        return min(left) if left else math.inf

    def _drive(self, h: float) -> None:
        """Send each arm's command of this instant to the backend (for the next ``h`` s)."""
        t = self.backend.time
        for a, cmd in self.arm.items():
            q = self.backend.joint_state(a).position
            if not self.assembly.ready:
                self._hold(a)
                continue
            if cmd.mode == emulation.TORQUE_MODE and self.torque is not None:
                if t - self._last_command[a] >= self.timeout[a] - 1e-9:
                    cmd.hold(q)
                    self._hold(a)
                    self._note(
                        Event(t, a, "timeout", -1, f"no command for {self.timeout[a]:g} s: holding position")
                    )
                    continue
                # renewed before every step: the limb's timeout, not the drive's, ends torque mode
                if not self.torque.command(a, cmd.torque):
                    cmd.hold(q)
                continue
            if self.torque is not None and self.torque.active(a):
                self.torque.release(a)
            if cmd.mode == emulation.VELOCITY_MODE:
                if t - self._last_command[a] >= self.timeout[a] - 1e-9:
                    cmd.hold(q)
                    self._note(
                        Event(t, a, "timeout", -1, f"no command for {self.timeout[a]:g} s: holding position")
                    )
                elif t - self._sent[a] >= VELOCITY_RESEND:
                    self._sent[a] = t
                    self.backend.command_velocity(a, cmd.velocity, **self._kw)
                    continue
                else:
                    continue
            self.backend.command_velocity(a, cmd.servo_velocity(q, h), **self._kw)

    def receive(self, topic: str, fields: dict[str, Any], now: float) -> None:
        """Apply a message that arrived at ``now`` on ``topic``."""
        what = self._topics.get(topic)
        if what is None:
            return
        kind, arm = what
        self.received += 1
        self.advance(now)
        t = self.backend.time
        handler = getattr(self, f"_on_{kind}")
        handler(arm, fields, t)
        self._flush_backend_events()

    def _hold_all(self) -> None:
        for a in self.backend.arms:
            self.arm[a].hold(self.backend.joint_state(a).position)
            self._hold(a)

    def _on_enable(self, arm: str, fields: dict[str, Any], t: float) -> None:
        on = bool(fields.get("data", False))
        if on == self.assembly.enabled:
            return  # the SDK repeats the request until the state says so
        if not self.assembly.enable(on):
            self._note(Event(t, "", "ignored", -1, "set_super_enable: the robot is stopped; reset it first"))
            return
        self._hold_all()
        self._note(Event(t, "", "enabled" if on else "disabled", -1, "set_super_enable"))

    def _on_stop(self, arm: str, fields: dict[str, Any], t: float) -> None:
        if not self.assembly.stopped:
            self.assembly.stop()
            self._hold_all()
            self._note(Event(t, "", "robot_stopped", -1, "set_super_stop: stopped (software e-stop)"))

    def _on_reset(self, arm: str, fields: dict[str, Any], t: float) -> None:
        before = self.assembly.message()
        if not self.assembly.reset():
            self._note(Event(t, "", "ignored", -1, "set_super_reset: the e-stop button is pressed"))
        elif self.assembly.message() != before:
            self._hold_all()
            self._note(Event(t, "", "reset", -1, "set_super_reset: reset, disabled"))

    def _on_rate(self, arm: str, fields: dict[str, Any], t: float) -> None:
        hz = fields.get("data", 0)
        if isinstance(hz, int) and 0 < hz:
            hz = min(hz, MAX_RATE)
            if abs(1.0 / hz - self.period) > 1e-12:
                self.period = 1.0 / hz
                self._next_js = -math.inf  # the next message now, then on the new grid
        else:
            self._note(Event(t, "", "ignored", -1, f"joint_state_publish_rate: {hz!r} is not a rate in Hz"))

    def _on_timeout(self, arm: str, fields: dict[str, Any], t: float) -> None:
        try:
            self.timeout[arm] = positive_real(
                float(fields.get("data", math.nan)), "joint_command_timeout", "s"
            )
        except (InputError, TypeError, ValueError) as exc:
            self._note(Event(t, arm, "ignored", -1, f"joint_command_timeout: {exc}"))

    def _on_speed_ratio(self, arm: str, fields: dict[str, Any], t: float) -> None:
        try:
            self.arm[arm].set_speed_ratio(float(fields.get("data", math.nan)))
        except (emulation.CommandError, TypeError, ValueError) as exc:
            self._note(Event(t, arm, "ignored", -1, f"set_speed_ratio: {exc}"))

    def _on_command(self, arm: str, fields: dict[str, Any], t: float) -> None:
        if not self.assembly.ready:
            self._note(Event(t, arm, "ignored", -1, "the robot is disabled: joint command ignored"))
            return
        mode = int(fields.get("mode", 0))
        q = self.backend.joint_state(arm).position
        if mode == emulation.TORQUE_MODE and self.torque is not None:
            try:
                self.arm[arm].command(mode, list(fields.get("names", ())), list(fields.get("command", ())), q)
            except emulation.CommandError as exc:
                self._note(Event(t, arm, "rejected", -1, f"joint command ignored: {exc}"))
                return
            self._last_command[arm] = t
            if not self.torque.command(arm, self.arm[arm].torque):
                self.arm[arm].hold(q)
            return
        if mode == emulation.TORQUE_MODE:
            if arm not in self._refused_torque:
                self._refused_torque.add(arm)
                self._note(
                    Event(
                        t,
                        arm,
                        "ignored",
                        -1,
                        f"torque mode is not simulated by the {self.backend_name} "
                        "backend: holding (said once)",
                    )
                )
            self.arm[arm].hold(q)
            self._hold(arm)
            return
        try:
            self.arm[arm].command(mode, list(fields.get("names", ())), list(fields.get("command", ())), q)
        except emulation.CommandError as exc:
            self._note(Event(t, arm, "rejected", -1, f"joint command ignored: {exc}"))
            return
        self._last_command[arm] = t
        if self.torque is not None and self.torque.active(arm):
            self.torque.release(arm)  # another mode ends torque mode: the servos take over here
        if mode == emulation.VELOCITY_MODE:
            self._sent[arm] = t
            self.backend.command_velocity(arm, self.arm[arm].velocity, **self._kw)

    @property
    def backend_name(self) -> str:
        """The backend's class name (for messages)."""
        return type(self.backend).__name__

    def _on_gripper(self, arm: str, fields: dict[str, Any], t: float) -> None:
        self.grippers[arm].command(
            str(fields.get("command", "")),
            str(fields.get("args", "")),
            str(fields.get("sender", "")),
            int(fields.get("sequence", 0)),
        )

    def _on_pan(self, arm: str, fields: dict[str, Any], t: float) -> None:
        self.head.command_pan(float(fields.get("target", 0.0)), float(fields.get("speed_ratio", 1.0)))

    def _on_nod(self, arm: str, fields: dict[str, Any], t: float) -> None:
        if fields.get("data"):
            self.head.nod()

    def _on_output(self, arm: str, fields: dict[str, Any], t: float) -> None:
        name = str(fields.get("name", ""))
        if name in self.lights:
            self.lights[name] = bool(fields.get("value", False))
            self._io_changed = True

    def _on_analog_output(self, arm: str, fields: dict[str, Any], t: float) -> None:
        name = str(fields.get("name", ""))
        value = fields.get("value", 0)
        if not ANALOG_IO.get(name, (False, 0.0))[0]:
            self._note(Event(t, "", "ignored", -1, f"analog_io/command: {name!r} is not an analog output"))
        elif isinstance(value, int | float) and math.isfinite(value):
            self.analog[name] = float(min(100, max(0, value)))  # the fan: 0..100 %
            self._io_changed = True

    def _hold(self, arm: str) -> None:
        if self.torque is not None and self.torque.active(arm):
            self.torque.release(arm)
        n = len(self.joints[arm])
        self.backend.command_velocity(arm, np.zeros(n), **self._kw)  # zero velocity: the arm holds

    def joint_state_message(self, stamp: dict[str, int]) -> dict[str, Any]:
        """The ``/robot/joint_states`` message now."""
        n = len(self.names)
        pos, vel = np.zeros(n), np.zeros(n)
        for a in self.backend.arms:
            s = self.backend.joint_state(a)
            pos[self._index[a]] = s.position
            vel[self._index[a]] = s.velocity
        if "head_pan" in self.names:
            pos[self.names.index("head_pan")] = self.head.pan
        return {
            "header": {"seq": 0, "stamp": stamp, "frame_id": ""},
            "name": self.names,
            "position": pos.tolist(),
            "velocity": vel.tolist(),
            "effort": [0.0] * n,
        }

    def endpoint_state_message(self, arm: str, stamp: dict[str, int]) -> dict[str, Any]:
        """``/robot/limb/<arm>/endpoint_state``: the tool's pose and twist in Baxter's ``base`` frame.

        The pose is the FK of the backend's arm model (its mounted tool) in the body frame {B}, which
        is baxter.urdf's ``base`` link (``torso_t0`` is fixed at 0), the frame the robot reports; the
        twist is ``J(q) qdot`` in that frame (m/s, rad/s); the wrench is zero (no force sensing).
        """
        s = self.backend.joint_state(arm)
        model = self.models[arm]
        T = model.fk(s.position, frame="body", check_limits=False)
        tw = model.jacobian(s.position, frame="body", check_limits=False) @ s.velocity
        x, y, z, w = quaternion_xyzw(T[:3, :3])
        zero = {"x": 0.0, "y": 0.0, "z": 0.0}
        return {
            "header": {"seq": 0, "stamp": stamp, "frame_id": "base"},
            "pose": {
                "position": {"x": float(T[0, 3]), "y": float(T[1, 3]), "z": float(T[2, 3])},
                "orientation": {"x": x, "y": y, "z": z, "w": w},
            },
            "twist": {
                "linear": {"x": float(tw[0]), "y": float(tw[1]), "z": float(tw[2])},
                "angular": {"x": float(tw[3]), "y": float(tw[4]), "z": float(tw[5])},
            },
            "wrench": {"force": dict(zero), "torque": dict(zero)},
        }

    def robot_state_message(self) -> dict[str, Any]:
        """The ``/robot/state`` message now."""
        return self.assembly.message()

    def _io_messages(self, stamp: dict[str, int]) -> list[tuple[str, dict[str, Any]]]:
        out: list[tuple[str, dict[str, Any]]] = []
        for nav in NAVIGATORS:
            lights = [
                self.lights.get(f"{nav}_inner_light", False),
                self.lights.get(f"{nav}_outer_light", False),
            ]
            out.append(
                (
                    msgs.navigator_topic(nav),
                    {
                        "button_names": ["0", "1", "2"],
                        "buttons": [False] * 3,
                        "wheel": 0,
                        "light_names": ["inner", "outer"],
                        "lights": lights,
                    },
                )
            )
        for io in DIGITAL_IO:
            on = self.lights.get(io, False)
            out.append(
                (msgs.digital_io_topic(io), {"state": 1 if on else 0, "isInputOnly": io not in LIGHTS})
            )
        for io, (is_output, _) in ANALOG_IO.items():
            out.append(
                (
                    msgs.analog_io_topic(io),
                    {"timestamp": dict(stamp), "value": self.analog[io], "isInputOnly": not is_output},
                )
            )
        return out

    def poll(
        self, now: float, force: bool = False, stamp: dict[str, int] | None = None
    ) -> list[tuple[str, dict[str, Any]]]:
        """Step to ``now``; the messages due then, ``[(topic, fields)]`` (``force``: every topic)."""
        self.advance(now)
        out: list[tuple[str, dict[str, Any]]] = []
        due_rs, due_js = now >= self._next_rs - _EPS, now >= self._next_js - _EPS
        if stamp is None:
            ns = round(now * 1e9)
            stamp = {"secs": ns // 1_000_000_000, "nsecs": ns % 1_000_000_000}
        if force or due_rs:
            out.append((msgs.ROBOT_STATE, self.robot_state_message()))
            out.append((msgs.HEAD_STATE, self.head.message()))
            for a in self.backend.arms:
                g = self.grippers[a].state()
                g["timestamp"] = stamp
                out.append((msgs.gripper_topic(a, "state"), g))
            if force or self._io_changed:
                self._io_changed = False
                for a in self.backend.arms:
                    out.append((msgs.gripper_topic(a, "properties"), emulation.ElectricGripper.properties()))
                out.extend(self._io_messages(stamp))
            if due_rs:  # a forced message (a new subscriber) leaves the schedule alone
                self._next_rs = _next(self._next_rs, self.state_period, now)
        if force or due_js:
            out.append((msgs.JOINT_STATES, self.joint_state_message(stamp)))
            for a in self.backend.arms:
                out.append((msgs.endpoint_state_topic(a), self.endpoint_state_message(a, stamp)))
            if due_js:
                self._next_js = _next(self._next_js, self.period, now)
        return out

    def next_publish(self, now: float) -> float:
        """When the next message is due (s on the caller's clock)."""
        return max(now, min(self._next_js, self._next_rs))

    def warm(self) -> None:
        """Run once, before serving, every computation a message triggers (the arms do not move).

        Compiles the backend's kernels (a velocity command, a step) and the FK / Jacobian of the
        endpoint state, so that the first real command does not stall the joint states.
        """
        for a in self.backend.arms:
            q = self.backend.joint_state(a).position
            self.backend.command_velocity(a, np.zeros(len(self.joints[a])), **self._kw)
            self.endpoint_state_message(a, {"secs": 0, "nsecs": 0})
            self.arm[a].servo_velocity(q)
            from baxter_redundancy.ros.ik_service import solve_position_ik

            T = self.models[a].fk(q, frame="body")
            x, y, z, w = quaternion_xyzw(T[:3, :3])
            pose = {"position": dict(zip("xyz", T[:3, 3].tolist(), strict=True)), "orientation": {}}
            pose["orientation"] = {"x": x, "y": y, "z": z, "w": w}
            solve_position_ik(self.models[a], {"pose_stamp": [{"pose": pose}], "seed_mode": 2}, q)
        self.backend.step(self._quantum or 1e-6)
        self._t0 = None  # the clock starts at the first poll
        self._flush_backend_events()


def quaternion_xyzw(R: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix (3, 3), ``w >= 0`` (ROS's order)."""
    m = np.asarray(R, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    n = math.sqrt(w * w + x * x + y * y + z * z)
    sign = 1.0 if w >= 0.0 else -1.0
    return (sign * x / n, sign * y / n, sign * z / n, sign * w / n)


def _next(prev: float, period: float, now: float) -> float:
    """The next due time on a fixed grid of ``period`` s; after a stall, one period from now."""
    nxt = prev + period if math.isfinite(prev) else now + period
    return nxt if nxt > now + _EPS else now + period


class SecondPublisherError(BaxterRedundancyError):
    """``/robot/joint_states`` already has a publisher on the master (a Baxter, or another sim node)."""


_CALLER = "/baxter_redundancy_probe"


def _xmlrpc(uri: str, timeout: float) -> Any:
    import xmlrpc.client

    class _T(xmlrpc.client.Transport):
        def make_connection(self, host: Any) -> Any:
            c = super().make_connection(host)
            c.timeout = timeout
            return c

    return xmlrpc.client.ServerProxy(uri, transport=_T())


def _gone(master: Any, node: str, timeout: float) -> bool:
    """Whether ``node`` is a registration left by a dead process (its XML-RPC port refuses).

    A node that is slow to answer counts as alive (a loaded machine must not start a second robot).
    """
    import xmlrpc.client

    try:
        code, _, uri = master.lookupNode(_CALLER, node)
        if code != 1:
            return True
        _xmlrpc(uri, timeout).getPid(_CALLER)
    except ConnectionRefusedError:
        return True
    except (TimeoutError, OSError, xmlrpc.client.Error):
        return False
    return False


def topic_publishers(master_uri: str, topic: str, timeout: float = 10.0) -> list[str]:
    """The live nodes that publish ``topic`` on the ROS master at ``master_uri``.

    The master's ``getSystemState`` lists every registration, also those of a process that died
    without unregistering (killed): a node whose XML-RPC port refuses the connection is left out
    (as ``rosnode cleanup`` judges it).

    Args:
        master_uri: ``http://HOST:PORT`` of the master.
        topic: the topic's full name, e.g. ``/robot/joint_states``.
        timeout: seconds to wait for the master's (and each node's) answer.

    Returns:
        The publishing nodes' names, sorted (empty when nobody publishes it).

    Raises:
        RosConnectionError: the master does not answer, or answers with an error.
    """
    import xmlrpc.client

    master = _xmlrpc(master_uri, timeout)
    try:
        code, msg, state = master.getSystemState(_CALLER)
        if code != 1:
            raise RosConnectionError(f"the ROS master {master_uri} did not list its topics: {msg}")
        nodes = sorted({n for name, nodes in state[0] if name == topic for n in nodes})
        return [n for n in nodes if not _gone(master, n, timeout)]
    except (TimeoutError, OSError, xmlrpc.client.Error) as exc:
        raise RosConnectionError(f"the ROS master {master_uri} did not list its topics: {exc}") from None


class SimNode:
    """A :class:`SimNodeCore` served over a transport (rospy by default), until :meth:`stop`.

    Example (a node on the master of $ROS_MASTER_URI)::

        node = SimNode(RospyTransport(node_name="baxter_sim"))
        node.spin()  # until node.stop() from another thread, or Ctrl-C

    Args:
        transport: where the topics are served. On a transport with a ROS master (its ``uri``, as
            :class:`~baxter_redundancy.ros.transport.RospyTransport` has) the master is asked first
            whether ``/robot/joint_states`` already has a publisher.
        core: the node's logic (default: a :class:`SimNodeCore` over a SimulatedBaxter).
        allow_second_publisher: serve even when ``/robot/joint_states`` already has a publisher
            (its subscribers then get both robots' states, interleaved).

    Raises:
        SecondPublisherError: ``/robot/joint_states`` already has a publisher on the master (checked
            before anything is advertised), and ``allow_second_publisher`` is false.
        RosConnectionError: the master did not answer that question.
    """

    def __init__(
        self, transport: Transport, core: SimNodeCore | None = None, allow_second_publisher: bool = False
    ) -> None:
        self.transport = transport
        uri = getattr(transport, "uri", None)
        if not allow_second_publisher and isinstance(uri, str):
            others = topic_publishers(uri, msgs.JOINT_STATES)
            if others:
                raise SecondPublisherError(
                    f"{msgs.JOINT_STATES} already has a publisher on the ROS master {uri} "
                    f"({', '.join(others)}): a Baxter or another sim-node serves there; stop it, use "
                    "another master, or pass --allow-second-publisher to publish beside it"
                )
        self.core = core if core is not None else SimNodeCore()
        self.core.warm()  # every kernel compiled before the first message (not inside a callback)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        transport.set_param(msgs.SOFTWARE_VERSION_PARAM, emulation.SDK_VERSION)
        self._pub = {
            topic: transport.advertise(topic, typ, latch=latch)
            for topic, (typ, latch) in self.core.publications().items()
        }
        for topic, typ in self.core.subscriptions().items():
            transport.subscribe(topic, typ, self._callback(topic))
        serve = getattr(transport, "serve", None)  # a transport that answers services (rospy)
        if serve is not None:
            for name, (typ, handler) in self.core.services().items():
                serve(name, typ, self._locked(handler))

    def _locked(self, handler: Callable[[dict[str, Any]], dict[str, Any]]) -> Callable[..., dict[str, Any]]:
        def answer(request: dict[str, Any]) -> dict[str, Any]:
            with self._lock:
                return handler(request)

        return answer

    def _callback(self, topic: str) -> Callable[[dict[str, Any]], None]:
        def cb(fields: dict[str, Any]) -> None:
            with self._lock:
                self.core.receive(topic, fields, self.transport.clock())

        return cb

    def stop(self) -> None:
        """End :meth:`spin` (from another thread or a signal handler)."""
        self._stop.set()

    def spin(self, duration: float | None = None) -> None:
        """Publish and simulate until :meth:`stop` (or for ``duration`` s)."""
        clock = self.transport.clock
        end = math.inf if duration is None else clock() + positive_real(duration, "duration", "s")
        while not self._stop.is_set():
            now = clock()
            if now >= end:
                break
            with self._lock:
                out = self.core.poll(now, stamp=self.transport.stamp())
            for topic, fields in out:
                self._pub[topic](fields)
            self.transport.sleep_until(min(self.core.next_publish(clock()), end))
