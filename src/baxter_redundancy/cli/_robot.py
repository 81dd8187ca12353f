"""The arm a command works on: ``--robot NAME`` (``--arm`` for Baxter), or ``--urdf FILE --base --tip``."""

from __future__ import annotations

from typing import Any

import typer

ROBOT_HELP = "the robot: baxter, panda, iiwa14, xarm7, sawyer (or --urdf FILE --base LINK --tip LINK)"
TOOL_HELP = (
    "tool frame (default: the robot's first): baxter hand, gripper, null_gripper, electric_gripper; "
    "panda tcp, hand, flange; iiwa14 tool0, flange; xarm7 flange; sawyer hand, flange"
)
URDF_HELP = "any other arm: its URDF file (with --base and --tip)"


def robot_option() -> Any:
    return typer.Option("baxter", "--robot", help=ROBOT_HELP)


def tool_option() -> Any:
    return typer.Option(None, "--tool", help=TOOL_HELP, show_default=False)


def urdf_options() -> tuple[Any, Any, Any]:
    return (
        typer.Option(None, "--urdf", help=URDF_HELP, show_default=False),
        typer.Option(None, "--base", help="--urdf: the chain's base link (frame {0})", show_default=False),
        typer.Option(None, "--tip", help="--urdf: the chain's tip link (the tool frame)", show_default=False),
    )


def resolve_arm(
    robot: str, arm: str, tool: str | None, urdf: str | None, base: str | None, tip: str | None
) -> Any:
    """The :class:`~baxter_redundancy.Arm` of the options.

    Raises:
        BaxterRedundancyError (InputError): an unknown robot, arm or tool, a bad URDF, or options
            that do not go together (the command turns it into one line and exit status 2).
    """
    import baxter_redundancy as br
    from baxter_redundancy.errors import InputError

    if urdf is not None:
        if robot != "baxter":
            raise InputError("--urdf and --robot exclude each other")
        if not base or not tip:
            raise InputError("--urdf needs --base LINK and --tip LINK")
        if tool is not None:
            raise InputError("--tool names a built-in tool frame; with --urdf the tool is --tip")
        if arm != "left":  # the option's default: a URDF is one arm, from --base to --tip
            raise InputError(
                "--arm applies to baxter (left or right); with --urdf the arm is --base to --tip"
            )
        return br.Arm.from_urdf(urdf, base_link=base, tip_link=tip, name="arm")
    if base is not None or tip is not None:
        raise InputError("--base and --tip go with --urdf FILE")
    if robot == "baxter":
        return br.baxter.arm(arm, tool=tool or "hand")
    if arm not in ("left", robot):
        raise InputError(f"{robot} has one arm; --arm applies to baxter (left or right)")
    return br.robots.load(robot, tool=tool)


def title(a: Any) -> str:
    """How the arm is named in a command's output: ``Baxter left arm`` or ``panda arm``."""
    return f"Baxter {a.name} arm" if a.robot == "baxter" else f"{a.robot} arm"
