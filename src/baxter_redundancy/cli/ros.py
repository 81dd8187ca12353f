"""``baxter-redundancy sim-node``: the simulated Baxter served on Baxter's ROS topics; and the
ROS options shared by ``track`` and ``demo`` (``--backend ros``)."""

from __future__ import annotations

import math
from typing import Annotated, Any

import typer

from baxter_redundancy.cli._app import app, fail

ROBOT_STOPPED = 4  # exit status: the robot stopped the run (stale state, disabled, e-stop)
BACKEND_HELP = (
    "the robot: kinematic (in-process ideal simulator), mujoco (physics), "
    "ros (Baxter's ROS topics: a Baxter or sim-node)"
)
SHOWN_COMMANDS = 3  # --dry-run prints the first and last few joint commands, and every other message


class DryRunPrinter:
    """Prints what a dry run would send: every message but the joint commands, of which the first few,
    each change of mode (a hold), and the last few."""

    def __init__(self) -> None:
        self.commands = 0
        self.last: list[str] = []
        self._mode: dict[str, Any] = {}

    def __call__(self, topic: str, type_name: str, fields: dict[str, Any]) -> None:
        line = f"would publish {topic} [{type_name}] {_fmt(fields)}"
        if not topic.endswith("/joint_command"):
            typer.echo(line)
            return
        self.commands += 1
        changed = fields.get("mode") != self._mode.get(topic)  # a change of mode (a hold) is always shown
        self._mode[topic] = fields.get("mode")
        if self.commands <= SHOWN_COMMANDS or changed:
            typer.echo(line)
        else:
            self.last = [*self.last[-(SHOWN_COMMANDS - 1) :], line]

    def finish(self) -> None:
        for line in self.last:
            typer.echo(line)
        typer.echo(f"dry run: {self.commands} joint commands would have been sent; nothing was sent")


def _fmt(fields: dict[str, Any]) -> str:
    parts = []
    for k, v in fields.items():
        if isinstance(v, list) and v and isinstance(v[0], float):
            v = "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        parts.append(f"{k}={v}")
    return " ".join(parts)


NODE_NAME_MAX = 128  # characters of --name (rospy appends _<pid>_<time> to make it unique)


def check_master_uri(uri: str | None) -> None:
    """Refuse a malformed ROS master URI (``--ros-master-uri``, else ``$ROS_MASTER_URI``) before any work.

    Accepted: ``http://HOST:PORT`` with a port in 1-65535 (an out-of-range or non-numeric port
    made the URL parser raise ValueError, a traceback).

    Raises:
        typer.Exit: (status 2) after a one-line message naming the option or variable.
    """
    import os
    from urllib.parse import urlparse

    value = uri if uri is not None else os.environ.get("ROS_MASTER_URI")
    if not value:
        return
    where = "--ros-master-uri" if uri is not None else "$ROS_MASTER_URI"
    why = ""
    try:
        u = urlparse(value)
        host, port = u.hostname, u.port
    except ValueError as exc:  # "Port out of range 0-65535", "Invalid IPv6 URL", ...
        host = port = None
        why = f" ({exc})"
    else:
        if u.scheme != "http":
            why = f" (scheme {u.scheme or 'missing'!r}, not http)"
        elif not host:
            why = " (no host)"
        elif port is None:
            why = " (no port)"
        elif not 1 <= port <= 65535:
            why = f" (port {port} is not in 1-65535)"
    if why:
        raise fail(
            f"{where} {value!r} is not a ROS master URI{why}; expected http://HOST:PORT with a port in "
            "1-65535, e.g. http://baxter.local:11311"
        )


def check_node_name(name: str) -> None:
    """Refuse a ROS node name that rospy or the master would refuse (a traceback, or a node that
    cannot register): a letter, then letters, digits and underscores, at most :data:`NODE_NAME_MAX`."""
    import re

    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name) or len(name) > NODE_NAME_MAX:
        raise fail(
            f"--name {name!r} is not a ROS node name: a letter, then letters, digits or underscores "
            f"(no '/', spaces or other characters), 1 to {NODE_NAME_MAX} characters, e.g. baxter_sim"
        )


def backend_options(
    backend: str,
    master_uri: str | None,
    dry_run: bool,
    enable: bool,
    move_to_start: bool,
    viewer: bool = False,
    stale_after: float | None = None,
) -> tuple[dict[str, Any] | None, DryRunPrinter | None]:
    """The ``backend_options`` of :func:`~baxter_redundancy.experiments.backends.open_robot` from the options."""
    from baxter_redundancy.experiments.backends import BACKENDS

    if backend not in BACKENDS:
        raise fail(f"--backend {backend!r} is unknown; expected one of {', '.join(BACKENDS)}")
    if backend != "ros":
        if master_uri or dry_run or enable or move_to_start or stale_after is not None:
            raise fail(
                "--ros-master-uri, --dry-run, --enable, --move-to-start and --stale-after need --backend ros"
            )
        return ({"viewer": viewer} if backend == "mujoco" else None), None
    check_master_uri(master_uri)
    if stale_after is not None and not (math.isfinite(stale_after) and 0 < stale_after <= 10):
        raise fail(f"--stale-after must be a number of seconds in (0, 10], got {stale_after!r}")
    printer = DryRunPrinter() if dry_run else None
    opts = {
        "master_uri": master_uri,
        "dry_run": dry_run,
        "on_message": printer,
        "enable": enable,
        "move_to_start": move_to_start,
    }
    if stale_after is not None:
        opts["stale_after"] = float(stale_after)
    return opts, printer


@app.command("sim-node")
def sim_node(
    ros_master_uri: Annotated[
        str | None, typer.Option("--ros-master-uri", help="ROS master (default: $ROS_MASTER_URI)")
    ] = None,
    rate: Annotated[float, typer.Option(help="joint-state rate (Hz), at most 1000")] = 100.0,
    pose: Annotated[
        str, typer.Option(help="start pose of both arms: neutral, thesis_start, zeros")
    ] = "neutral",
    enabled: Annotated[
        bool, typer.Option("--enabled/--disabled", help="start enabled (the real robot starts disabled)")
    ] = True,
    backend: Annotated[
        str, typer.Option(help="the simulator served: kinematic (ideal), mujoco (physics: gravity, contacts)")
    ] = "kinematic",
    tool: Annotated[
        str,
        typer.Option(
            help="the tool mounted on both arms, whose pose endpoint_state reports: hand, gripper, "
            "null_gripper, electric_gripper (the electric gripper the node serves)"
        ),
    ] = "electric_gripper",
    duration: Annotated[
        float | None, typer.Option(help="serve for this many seconds (default: until Ctrl-C)")
    ] = None,
    name: Annotated[str, typer.Option(help="ROS node name")] = "baxter_sim",
    quiet: Annotated[bool, typer.Option("--quiet", help="do not print the robot's events")] = False,
    allow_second_publisher: Annotated[
        bool,
        typer.Option(
            "--allow-second-publisher",
            help="serve even when /robot/joint_states already has a publisher (a Baxter, another sim-node)",
        ),
    ] = False,
) -> None:
    """Serve a simulated Baxter on Baxter's ROS topics, for Rethink's SDK (baxter_interface) and your code.

    Joint states, endpoint states, joint commands (position, raw position, velocity), per-limb
    timeouts, speed ratio, enable / stop / reset, the robot state, the head, the electric grippers,
    the navigators and digital I/O (static). Test ROS code against it as against the robot. Exits 0 at the end of --duration, 130 on
    Ctrl-C, 2 on bad input, when no ROS master answers, or when /robot/joint_states already has a
    publisher on the master (a Baxter or another sim-node; --allow-second-publisher serves anyway).
    """
    from baxter_redundancy.errors import BaxterRedundancyError
    from baxter_redundancy.robots import baxter
    from baxter_redundancy.ros import RospyTransport, SimNode, SimNodeCore
    from baxter_redundancy.sim import SimulatedBaxter

    def show(e: Any) -> None:
        if not quiet and e.kind != "velocity_mode":
            typer.echo(f"t = {e.t:.3f} s {e.arm or 'robot'}: {e.kind}: {e.detail}")

    from baxter_redundancy.validate import Real

    try:
        if backend not in ("kinematic", "mujoco"):
            raise fail(f"--backend {backend!r} is unknown for sim-node; expected kinematic or mujoco")
        # the arguments, before connecting to the master (a bad --duration was refused only after)
        if duration is not None:
            Real(0.0, open_lo=True, what="a positive finite number of seconds").check(
                duration, "--duration", BaxterRedundancyError
            )
        from baxter_redundancy.ros.node import MAX_RATE

        Real(0.0, float(MAX_RATE), open_lo=True, what=f"a rate in Hz, > 0 and at most {MAX_RATE}").check(
            rate, "--rate", BaxterRedundancyError
        )
        check_node_name(name)
        check_master_uri(ros_master_uri)
        arms = {s: baxter.arm(s, tool) for s in baxter.SIDES}
        try:
            q0 = {s: arms[s].pose(pose) for s in baxter.SIDES}
        except BaxterRedundancyError as exc:
            raise fail(f"--pose: {exc}") from exc
        if backend == "mujoco":
            try:
                from baxter_redundancy.mujoco import MujocoBaxter
            except ImportError as exc:
                raise fail(
                    f"--backend mujoco needs MuJoCo: pip install 'baxter-redundancy[mujoco]' ({exc})"
                ) from None
            robot: Any = MujocoBaxter(q0, arms=arms)
        else:
            robot = SimulatedBaxter(q0, arms=arms)
        core = SimNodeCore(robot, rate=rate, enabled=enabled, on_event=show)
        transport = RospyTransport(ros_master_uri, node_name=name)
        try:
            node = SimNode(transport, core, allow_second_publisher=allow_second_publisher)
        except BaxterRedundancyError:
            transport.close()
            raise
    except BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    typer.echo(f"sim-node: serving a simulated Baxter on {transport.where} ({rate:g} Hz joint states)")
    try:
        node.spin(duration)
    finally:
        transport.close()
