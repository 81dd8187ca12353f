"""The ``baxter-redundancy`` command line (typer).

Each command lives in its own module of this package and registers itself on
:data:`app`; heavy imports happen inside the commands, so ``--help`` is instant.
:func:`main` installs its signal handlers before it imports typer or any command, and
turns every outcome into one documented exit status (see the README, "Exit statuses").
"""

from __future__ import annotations

import signal
import sys
from typing import Any

__all__ = ["app", "main"]

PROG = "baxter-redundancy"
INTERRUPTED = 130
BAD_INPUT = 2

_terminated = False


def _on_signal(signum: int, frame: object) -> None:
    """SIGTERM (and SIGINT) end a command as Ctrl-C does: KeyboardInterrupt, so temporaries are removed.

    A repeated signal while that clean-up runs is ignored (it must not be cut short).
    """
    global _terminated
    if _terminated:
        return
    _terminated = True
    raise KeyboardInterrupt


def _quiet_unraisable(hook: Any) -> Any:
    """A ``sys.unraisablehook`` that drops the KeyboardInterrupt of our handler (no traceback ever)."""

    def quiet(u: Any) -> None:
        if _terminated and isinstance(u.exc_value, KeyboardInterrupt):
            return
        hook(u)

    return quiet


def __getattr__(name: str) -> Any:
    """``app`` is imported on first use, so that :func:`main` can install its handlers first."""
    if name == "app":
        return _load_app()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _load_app() -> Any:
    from baxter_redundancy.cli import demo as _demo  # noqa: F401  (registers `demo`, `track`)
    from baxter_redundancy.cli import ik as _ik  # noqa: F401
    from baxter_redundancy.cli import model as _model  # noqa: F401  (registers `model`)
    from baxter_redundancy.cli import search as _search  # noqa: F401  (registers `search`)
    from baxter_redundancy.cli import ros as _ros  # noqa: F401  (registers `sim-node`)
    from baxter_redundancy.cli import report as _report  # noqa: F401  (registers `report`)
    from baxter_redundancy.cli._app import app

    return app


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _run(args: list[str] | None) -> int:
    """Run the application; return its exit status (click's exceptions turned into statuses)."""
    import typer

    try:  # typer >= 0.20 carries its own copy of click
        from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
    except ImportError:  # pragma: no cover (older typer: click itself)
        from click.exceptions import ClickException, NoArgsIsHelpError, UsageError

    app = _load_app()
    try:
        rv = app(args=args, prog_name=PROG, standalone_mode=False)
    except NoArgsIsHelpError as exc:  # no arguments: the help, as before (status 2)
        typer.echo(exc.ctx.get_help() if exc.ctx is not None else "")
        return exc.exit_code
    except UsageError as exc:  # BadParameter, NoSuchOption, MissingParameter, ...
        where = exc.ctx.command_path if exc.ctx is not None else PROG
        typer.secho(f"error: {_one_line(exc.format_message())} (see {where} --help)", err=True, fg="red")
        return BAD_INPUT
    except ClickException as exc:  # other click errors (e.g. a file option that cannot be opened)
        typer.secho(f"error: {_one_line(exc.format_message())}", err=True, fg="red")
        return exc.exit_code if exc.exit_code else BAD_INPUT
    except typer.Abort:
        return INTERRUPTED
    except typer.Exit as exc:
        return int(exc.exit_code)
    if isinstance(rv, bool) or not isinstance(rv, int):
        return 0
    return rv


def main(args: list[str] | None = None) -> None:
    """Console-script entry point: exits with 0, 2 (bad input), 3 (missed tolerance) or 130 (interrupted).

    SIGTERM and SIGINT raise KeyboardInterrupt (once; a repeated signal during the
    clean-up is ignored), caught here: no traceback is printed and the status is 130.
    A signal arriving after the command finished (its folder complete and renamed)
    is ignored, so the status is the command's own; one arriving while Python starts,
    before this function runs, still ends the process with the default action (143
    for SIGTERM), before anything is written.
    """
    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    sys.unraisablehook = _quiet_unraisable(sys.unraisablehook)
    try:
        code = _run(args)
        interrupted = _terminated  # a KeyboardInterrupt swallowed somewhere still means: interrupted
    except KeyboardInterrupt:
        code, interrupted = INTERRUPTED, True
    except Exception:
        # the KeyboardInterrupt of a signal may come out of compiled code as another error
        # (numba: "SystemError: CPUDispatcher(...) returned a result with an exception set");
        # clean-up ran as for any exception; after a signal this is an interruption, not a bug
        if not _terminated:
            raise
        code, interrupted = INTERRUPTED, True
    # done: from here a signal must neither print a traceback nor change the status (it would be
    # the default action during the interpreter's shutdown, which resets Python-level handlers)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if interrupted:
        code = INTERRUPTED
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    sys.exit(code)
