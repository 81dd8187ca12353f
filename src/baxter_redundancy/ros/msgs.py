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
from importlib import resources
from types import ModuleType
from typing import Any

from baxter_redundancy.errors import InputError
from baxter_redundancy.ros._debian import import_ros

JOINT_STATES = "/robot/joint_states"
ROBOT_STATE = "/robot/state"
SET_SUPER_ENABLE = "/robot/set_super_enable"

POSITION_MODE = 1  # JointCommand.msg
VELOCITY_MODE = 2  # JointCommand.msg

#: MD5 sum of baxter_core_msgs/JointCommand as the real robot's messages carry it (issue 12).
JOINT_COMMAND_MD5 = "19bfec8434dd568ab3c633d187c36f2e"

#: The package's own message definitions (baxter_core_msgs, verbatim).
BAXTER_MSGS = ("JointCommand", "AssemblyState")

#: Message types used on Baxter's topics.
TYPES = {
    "command": "baxter_core_msgs/JointCommand",
    "state": "baxter_core_msgs/AssemblyState",
    "joint_states": "sensor_msgs/JointState",
    "float64": "std_msgs/Float64",
    "bool": "std_msgs/Bool",
}


def joint_command_topic(side: str) -> str:
    """``/robot/limb/<side>/joint_command``."""
    return f"/robot/limb/{side}/joint_command"


def timeout_topic(side: str) -> str:
    """``/robot/limb/<side>/joint_command_timeout`` (std_msgs/Float64, latched)."""
    return f"/robot/limb/{side}/joint_command_timeout"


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


@functools.cache
def baxter_msg(name: str) -> type:
    """The genpy message class ``baxter_core_msgs/<name>`` built from the carried ``.msg`` file.

    Raises:
        InputError: an unknown name. RosUnavailableError: genpy/genmsg missing (names the Debian packages).
    """
    text = msg_text(name)
    genmsg = import_ros("genmsg")
    import_ros("genmsg.msg_loader")
    generator = import_ros("genpy.generator")
    full = f"baxter_core_msgs/{name}"
    ctx = genmsg.MsgContext.create_default()
    spec = genmsg.msg_loader.load_msg_from_string(ctx, text, full)
    ctx.register(full, spec)
    source = "\n".join(generator.msg_generator(ctx, spec, {}))
    mod = ModuleType(f"baxter_redundancy.ros._generated_{name}")
    exec(compile(source, f"<genpy {full}>", "exec"), mod.__dict__)
    cls: type = getattr(mod, name)
    cls._spec = spec  # type: ignore[attr-defined]  # as genpy.dynamic sets it
    return cls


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
