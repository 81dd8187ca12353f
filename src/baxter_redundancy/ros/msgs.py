"""Baxter's ROS topics and message types, and the message classes built from the ``.msg`` files.

Topics and message types (Rethink Robotics' Baxter SDK, ``baxter_interface`` and ``baxter_core_msgs``):

* ``/robot/joint_states``: ``sensor_msgs/JointState``, every joint of the robot in one message
  (map by name), 100 Hz by default.
* ``/robot/limb/<side>/joint_command``: ``baxter_core_msgs/JointCommand`` (``mode`` 2 = VELOCITY_MODE,
  1 = POSITION_MODE), renewed faster than the timeout.
* ``/robot/limb/<side>/joint_command_timeout``: ``std_msgs/Float64`` (latched), 0.2 s by default; after
  it the arm leaves velocity mode and holds.
* ``/robot/set_super_enable``: ``std_msgs/Bool``; ``/robot/state``: ``baxter_core_msgs/AssemblyState``.

The ``baxter_core_msgs`` classes are generated from the definitions carried verbatim in
``ros/msg/baxter_core_msgs/`` (BSD, Rethink Robotics) with genpy's own generator, the code
``genmsg``/``catkin`` run for the real robot's packages, so their MD5 sums are the robot's
(``JointCommand``: :data:`JOINT_COMMAND_MD5`). ``std_msgs`` and ``sensor_msgs`` come from ROS itself.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import tempfile
from importlib import resources
from pathlib import Path
from types import ModuleType
from typing import Any

from baxter_redundancy.errors import InputError
from baxter_redundancy.ros._debian import import_ros

JOINT_STATES = "/robot/joint_states"
ROBOT_STATE = "/robot/state"
SET_SUPER_ENABLE = "/robot/set_super_enable"
SET_SUPER_STOP = "/robot/set_super_stop"
SET_SUPER_RESET = "/robot/set_super_reset"
JOINT_STATE_PUBLISH_RATE = "/robot/joint_state_publish_rate"
HEAD_STATE = "/robot/head/head_state"
HEAD_PAN_COMMAND = "/robot/head/command_head_pan"
HEAD_NOD_COMMAND = "/robot/head/command_head_nod"
DIGITAL_OUTPUT_COMMAND = "/robot/digital_io/command"
ANALOG_OUTPUT_COMMAND = "/robot/analog_io/command"
CAMERAS_LIST, CAMERAS_OPEN, CAMERAS_CLOSE = "/cameras/list", "/cameras/open", "/cameras/close"
SOFTWARE_VERSION_PARAM = (
    "rethink/software_version"  # the robot's software version (RobotEnable.version_check)
)

POSITION_MODE = 1  # JointCommand.msg
VELOCITY_MODE = 2  # JointCommand.msg

#: MD5 sum of baxter_core_msgs/JointCommand as the real robot's messages carry it (issue 12).
JOINT_COMMAND_MD5 = "19bfec8434dd568ab3c633d187c36f2e"

#: The package's own message definitions (baxter_core_msgs, verbatim): those the node serves and
#: those Rethink's ``baxter_interface`` 1.2.0 imports.
BAXTER_MSGS = (
    "AnalogIOState",
    "AnalogOutputCommand",
    "AssemblyState",
    "CameraControl",
    "CameraSettings",
    "DigitalIOState",
    "DigitalOutputCommand",
    "EndEffectorCommand",
    "EndEffectorProperties",
    "EndEffectorState",
    "EndpointState",
    "HeadPanCommand",
    "HeadState",
    "JointCommand",
    "NavigatorState",
    "RobustControllerStatus",
)
#: The services ``baxter_interface`` imports (its camera module) and the IK service the sim node
#: serves (``ExternalTools/<side>/PositionKinematicsNode/IKService``), verbatim.
BAXTER_SRVS = ("CloseCamera", "ListCameras", "OpenCamera", "SolvePositionIK")

#: Message types used on Baxter's topics.
TYPES = {
    "command": "baxter_core_msgs/JointCommand",
    "state": "baxter_core_msgs/AssemblyState",
    "joint_states": "sensor_msgs/JointState",
    "float64": "std_msgs/Float64",
    "bool": "std_msgs/Bool",
    "empty": "std_msgs/Empty",
    "uint16": "std_msgs/UInt16",
    "endpoint_state": "baxter_core_msgs/EndpointState",
    "head_state": "baxter_core_msgs/HeadState",
    "head_pan": "baxter_core_msgs/HeadPanCommand",
    "ee_state": "baxter_core_msgs/EndEffectorState",
    "ee_properties": "baxter_core_msgs/EndEffectorProperties",
    "ee_command": "baxter_core_msgs/EndEffectorCommand",
    "navigator": "baxter_core_msgs/NavigatorState",
    "digital_io": "baxter_core_msgs/DigitalIOState",
    "digital_output": "baxter_core_msgs/DigitalOutputCommand",
    "analog_io": "baxter_core_msgs/AnalogIOState",
    "analog_output": "baxter_core_msgs/AnalogOutputCommand",
    "solve_ik": "baxter_core_msgs/SolvePositionIK",
    "list_cameras": "baxter_core_msgs/ListCameras",
    "open_camera": "baxter_core_msgs/OpenCamera",
    "close_camera": "baxter_core_msgs/CloseCamera",
}


def joint_command_topic(side: str) -> str:
    """``/robot/limb/<side>/joint_command``."""
    return f"/robot/limb/{side}/joint_command"


def timeout_topic(side: str) -> str:
    """``/robot/limb/<side>/joint_command_timeout`` (std_msgs/Float64, latched)."""
    return f"/robot/limb/{side}/joint_command_timeout"


def speed_ratio_topic(side: str) -> str:
    """``/robot/limb/<side>/set_speed_ratio`` (std_msgs/Float64, latched): position-mode speed, [0, 1]."""
    return f"/robot/limb/{side}/set_speed_ratio"


def endpoint_state_topic(side: str) -> str:
    """``/robot/limb/<side>/endpoint_state`` (baxter_core_msgs/EndpointState)."""
    return f"/robot/limb/{side}/endpoint_state"


def gripper_topic(side: str, leaf: str) -> str:
    """``/robot/end_effector/<side>_gripper/<leaf>`` (``state``, ``properties``, ``command``)."""
    return f"/robot/end_effector/{side}_gripper/{leaf}"


def navigator_topic(name: str) -> str:
    """``/robot/navigators/<name>_navigator/state`` (``left``, ``right``, ``torso_left``, ``torso_right``)."""
    return f"/robot/navigators/{name}_navigator/state"


def digital_io_topic(name: str) -> str:
    """``/robot/digital_io/<name>/state`` (baxter_core_msgs/DigitalIOState)."""
    return f"/robot/digital_io/{name}/state"


def ik_service_name(side: str) -> str:
    """``/ExternalTools/<side>/PositionKinematicsNode/IKService`` (baxter_core_msgs/SolvePositionIK)."""
    return f"/ExternalTools/{side}/PositionKinematicsNode/IKService"


def analog_io_topic(name: str) -> str:
    """``/robot/analog_io/<name>/state`` (baxter_core_msgs/AnalogIOState)."""
    return f"/robot/analog_io/{name}/state"


def msg_text(name: str) -> str:
    """The verbatim ``.msg`` definition of ``baxter_core_msgs/<name>``.

    Raises:
        InputError: ``name`` is not one of :data:`BAXTER_MSGS`.
    """
    if name not in BAXTER_MSGS:
        raise InputError(f"message {name!r} is not carried; expected one of {', '.join(BAXTER_MSGS)}")
    return (resources.files("baxter_redundancy.ros") / "msg" / "baxter_core_msgs" / f"{name}.msg").read_text(
        encoding="utf-8"
    )


def srv_text(name: str) -> str:
    """The verbatim ``.srv`` definition of ``baxter_core_msgs/<name>``.

    Raises:
        InputError: ``name`` is not one of :data:`BAXTER_SRVS`.
    """
    if name not in BAXTER_SRVS:
        raise InputError(f"service {name!r} is not carried; expected one of {', '.join(BAXTER_SRVS)}")
    folder = resources.files("baxter_redundancy.ros") / "msg" / "baxter_core_msgs" / "srv"
    return (folder / f"{name}.srv").read_text(encoding="utf-8")


_SEPARATOR = "=" * 80


def _register(ctx: Any, full: str) -> Any:
    """Register ``full`` (``pkg/Name``) and everything it depends on in the genmsg context ``ctx``.

    ``baxter_core_msgs`` types come from the carried files; the others (``std_msgs/Header``,
    ``geometry_msgs/*``) from the definitions ROS's own message classes carry (``_full_text``):
    Debian installs those classes without their ``.msg`` files.
    """
    genmsg = import_ros("genmsg")
    loader = import_ros("genmsg.msg_loader")
    if ctx.is_registered(full):
        return ctx.get_registered(full)
    pkg, _, name = full.partition("/")
    if pkg == "baxter_core_msgs":
        spec = loader.load_msg_from_string(ctx, msg_text(name), full)
        ctx.register(full, spec)
    else:
        cls = ros_msg(full)
        sections = cls._full_text.split(_SEPARATOR)  # type: ignore[attr-defined]
        for section in sections[1:]:  # "MSG: pkg/Name\n<definition>", nested types
            head, _, body = section.strip("\n").partition("\n")
            dep = head.removeprefix("MSG: ").strip()
            if not ctx.is_registered(dep):
                ctx.register(dep, loader.load_msg_from_string(ctx, body, dep))
        spec = loader.load_msg_from_string(ctx, sections[0], full)
        ctx.register(full, spec)
    for t in spec.types:
        bare = genmsg.msgs.resolve_type(genmsg.msgs.bare_msg_type(t), pkg)
        if not genmsg.msgs.is_builtin(bare):
            _register(ctx, bare)
    return spec


@functools.cache
def _context() -> Any:
    """One genmsg context holding every carried ``baxter_core_msgs`` type and its dependencies."""
    genmsg = import_ros("genmsg")
    ctx = genmsg.MsgContext.create_default()
    for name in BAXTER_MSGS:
        _register(ctx, f"baxter_core_msgs/{name}")
    return ctx


def msg_source(name: str) -> str:
    """The Python module genpy's generator writes for ``baxter_core_msgs/<name>`` (as catkin would).

    Raises:
        InputError: an unknown name. RosUnavailableError: genpy/genmsg missing.
    """
    generator = import_ros("genpy.generator")
    ctx = _context()
    spec = _register(ctx, f"baxter_core_msgs/{name}")
    return "\n".join(generator.msg_generator(ctx, spec, {}))


def srv_source(name: str) -> str:
    """The Python module genpy's generator writes for the service ``baxter_core_msgs/<name>``.

    Raises:
        InputError: an unknown name. RosUnavailableError: genpy/genmsg missing.
    """
    generator = import_ros("genpy.generator")
    loader = import_ros("genmsg.msg_loader")
    ctx = _context()
    full = f"baxter_core_msgs/{name}"
    spec = loader.load_srv_from_string(ctx, srv_text(name), full)
    for part in (spec.request, spec.response):
        for t in part.types:
            genmsg = import_ros("genmsg")
            bare = genmsg.msgs.resolve_type(genmsg.msgs.bare_msg_type(t), "baxter_core_msgs")
            if not genmsg.msgs.is_builtin(bare):
                _register(ctx, bare)
    return "\n".join(generator.srv_generator(ctx, spec, {}))


def write_python_package(dest: str | os.PathLike[str]) -> Path:
    """Write the Python package ``baxter_core_msgs`` (``msg`` and ``srv``) that catkin would build.

    Every carried message and service, generated by genpy, so that programs written for the robot
    (Rethink's ``baxter_interface``) import it unchanged: put ``dest`` on their ``PYTHONPATH``.
    The package is written in a temporary folder beside it and renamed into place.

    Args:
        dest: an existing folder; ``dest/baxter_core_msgs`` must not exist.

    Returns:
        The package's folder, ``dest/baxter_core_msgs``.

    Raises:
        InputError: ``dest`` is not a folder, or already holds ``baxter_core_msgs``.
        RosUnavailableError: genpy/genmsg missing.
    """
    root = Path(dest)
    if not root.is_dir():
        raise InputError(f"{root} is not a folder")
    final = root / "baxter_core_msgs"
    if final.exists():
        raise InputError(f"{final} exists; remove it or choose another folder")
    tmp = Path(tempfile.mkdtemp(prefix=".baxter_core_msgs.", dir=root))
    try:
        for sub, names, source in (("msg", BAXTER_MSGS, msg_source), ("srv", BAXTER_SRVS, srv_source)):
            (tmp / sub).mkdir()
            lines = []
            for n in names:
                (tmp / sub / f"_{n}.py").write_text(source(n) + "\n", encoding="utf-8")
                lines.append(f"from ._{n} import *\n")
            (tmp / sub / "__init__.py").write_text("".join(lines), encoding="utf-8")
        (tmp / "__init__.py").write_text("", encoding="utf-8")
        tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


#: control_msgs' joint trajectory action (ros/msg/control_msgs, verbatim): Rethink's joint trajectory
#: action server and its clients import it; Debian's ROS 1 does not package control_msgs.
CONTROL_ACTIONS = ("FollowJointTrajectory",)
CONTROL_MSGS = ("JointTolerance",)


def action_messages(action_text: str, name: str) -> dict[str, str]:
    """The seven message definitions of the action ``name`` (``<name>Action``, ``...ActionGoal``,
    ``...Goal``, ...), as actionlib's ``genaction`` expands an ``.action`` file."""
    goal, result, feedback = (part.strip("\n") + "\n" for part in action_text.split("\n---\n"))
    return {
        f"{name}Action": (
            f"{name}ActionGoal action_goal\n{name}ActionResult action_result\n"
            f"{name}ActionFeedback action_feedback\n"
        ),
        f"{name}ActionGoal": f"Header header\nactionlib_msgs/GoalID goal_id\n{name}Goal goal\n",
        f"{name}ActionResult": f"Header header\nactionlib_msgs/GoalStatus status\n{name}Result result\n",
        f"{name}ActionFeedback": (
            f"Header header\nactionlib_msgs/GoalStatus status\n{name}Feedback feedback\n"
        ),
        f"{name}Goal": goal,
        f"{name}Result": result,
        f"{name}Feedback": feedback,
    }


def write_control_msgs_package(dest: str | os.PathLike[str]) -> Path:
    """Write the Python package ``control_msgs`` (the joint trajectory action) that catkin would build.

    The carried ``FollowJointTrajectory.action`` (expanded as ``genaction`` does) and
    ``JointTolerance.msg``, generated by genpy; it imports Debian's ``trajectory_msgs`` and
    ``actionlib_msgs`` (``python3-trajectory-msgs``, ``python3-actionlib-msgs``). Written in a
    temporary folder beside it and renamed into place.

    Args:
        dest: an existing folder; ``dest/control_msgs`` must not exist.

    Returns:
        The package's folder, ``dest/control_msgs``.

    Raises:
        InputError: ``dest`` is not a folder, or already holds ``control_msgs``.
        RosUnavailableError: genpy/genmsg, trajectory_msgs or actionlib_msgs missing.
    """
    root = Path(dest)
    if not root.is_dir():
        raise InputError(f"{root} is not a folder")
    final = root / "control_msgs"
    if final.exists():
        raise InputError(f"{final} exists; remove it or choose another folder")
    genmsg = import_ros("genmsg")
    loader = import_ros("genmsg.msg_loader")
    generator = import_ros("genpy.generator")
    folder = resources.files("baxter_redundancy.ros") / "msg" / "control_msgs"
    defs = {n: (folder / f"{n}.msg").read_text(encoding="utf-8") for n in CONTROL_MSGS}
    for a in CONTROL_ACTIONS:
        defs.update(action_messages((folder / f"{a}.action").read_text(encoding="utf-8"), a))
    ctx = genmsg.MsgContext.create_default()

    def register(full: str) -> Any:
        if ctx.is_registered(full):
            return ctx.get_registered(full)
        pkg, _, name = full.partition("/")
        if pkg == "control_msgs":
            spec = loader.load_msg_from_string(ctx, defs[name], full)
            ctx.register(full, spec)
        else:
            spec = _register(ctx, full)  # ROS's own classes (std_msgs, trajectory_msgs, actionlib_msgs)
        for t in spec.types:
            bare = genmsg.msgs.resolve_type(genmsg.msgs.bare_msg_type(t), pkg)
            if not genmsg.msgs.is_builtin(bare):
                register(bare)
        return spec

    sources = {n: "\n".join(generator.msg_generator(ctx, register(f"control_msgs/{n}"), {})) for n in defs}
    tmp = Path(tempfile.mkdtemp(prefix=".control_msgs.", dir=root))
    try:
        (tmp / "msg").mkdir()
        for n, source in sources.items():
            (tmp / "msg" / f"_{n}.py").write_text(source + "\n", encoding="utf-8")
        (tmp / "msg" / "__init__.py").write_text(
            "".join(f"from ._{n} import *\n" for n in defs), encoding="utf-8"
        )
        (tmp / "__init__.py").write_text("", encoding="utf-8")
        tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


class _Own:
    """Stands for the package ``baxter_core_msgs`` inside the classes built here (``.msg.<Name>``)."""

    @property
    def msg(self) -> Any:
        return self

    def __getattr__(self, name: str) -> type:
        if name.startswith("_"):
            raise AttributeError(name)
        return baxter_msg(name)


_OWN = _Own()


@functools.cache
def baxter_msg(name: str) -> type:
    """The genpy message class ``baxter_core_msgs/<name>`` built from the carried ``.msg`` file.

    Raises:
        InputError: an unknown name. RosUnavailableError: genpy/genmsg missing (names the Debian packages).
    """
    spec = _register(_context(), f"baxter_core_msgs/{name}")
    # nested baxter_core_msgs types resolve to these classes, not to an installed baxter_core_msgs
    source = msg_source(name).replace("import baxter_core_msgs.msg\n", "")
    mod = ModuleType(f"baxter_redundancy.ros._generated_{name}")
    mod.__dict__["baxter_core_msgs"] = _OWN
    exec(compile(source, f"<genpy baxter_core_msgs/{name}>", "exec"), mod.__dict__)
    cls: type = getattr(mod, name)
    cls._spec = spec  # type: ignore[attr-defined]  # as genpy.dynamic sets it
    return cls


@functools.cache
def baxter_srv(name: str) -> ModuleType:
    """The genpy module of the service ``baxter_core_msgs/<name>`` (``<name>``, ``<name>Request``,
    ``<name>Response``), built from the carried ``.srv`` file.

    Raises:
        InputError: an unknown name. RosUnavailableError: genpy/genmsg missing.
    """
    source = srv_source(name).replace("import baxter_core_msgs.msg\n", "")
    mod = ModuleType(f"baxter_redundancy.ros._generated_srv_{name}")
    mod.__dict__["baxter_core_msgs"] = _OWN
    exec(compile(source, f"<genpy baxter_core_msgs/{name}.srv>", "exec"), mod.__dict__)
    return mod


def ros_msg(type_name: str) -> type:
    """The message class of ``pkg/Name`` (``baxter_core_msgs`` from the carried files, others from ROS)."""
    pkg, _, name = type_name.partition("/")
    if pkg == "baxter_core_msgs":
        return baxter_msg(name)
    mod: ModuleType = import_ros(f"{pkg}.msg")
    return getattr(mod, name)  # type: ignore[no-any-return]


def md5_of_definition(text: str) -> str:
    """The ROS MD5 sum of a message definition without nested types (genmsg's rule, for the tests).

    Constants first (``type NAME=value``), then fields (``type name``), comments and blank lines dropped.
    """
    consts, fields = [], []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        typ, rest = line.split(None, 1)
        if "=" in rest:
            n, v = rest.split("=", 1)
            consts.append(f"{typ} {n.strip()}={v.strip()}")
        else:
            fields.append(f"{typ} {rest.strip()}")
    return hashlib.md5("\n".join(consts + fields).encode()).hexdigest()


def to_dict(msg: Any) -> dict[str, Any]:
    """A genpy message as plain data (times as ``{"secs", "nsecs"}``, arrays as lists), roslibpy's form."""
    out: dict[str, Any] = {}
    for slot in msg.__slots__:
        v = getattr(msg, slot)
        if hasattr(v, "__slots__") and hasattr(v, "_type"):
            out[slot] = to_dict(v)
        elif isinstance(v, tuple | list) and v and hasattr(v[0], "__slots__") and hasattr(v[0], "_type"):
            out[slot] = [to_dict(x) for x in v]
        elif hasattr(v, "secs") and hasattr(v, "nsecs"):
            out[slot] = {"secs": v.secs, "nsecs": v.nsecs}
        elif isinstance(v, tuple | list):
            out[slot] = list(v)
        else:
            out[slot] = v
    return out


def genpy_module() -> ModuleType:
    """genpy itself (for Time/Duration)."""
    return import_ros("genpy")
