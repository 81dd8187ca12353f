"""The ``baxter-redundancy`` command line (typer).

Each command lives in its own module of this package and registers itself on
:data:`app`; heavy imports happen inside the commands, so ``--help`` is instant.
"""

from __future__ import annotations

from baxter_redundancy.cli._app import app
from baxter_redundancy.cli import model as _model  # noqa: F401  (registers `model`)
from baxter_redundancy.cli import search as _search  # noqa: F401  (registers `search`)
from baxter_redundancy.cli import ik as _ik  # noqa: F401
from baxter_redundancy.cli import demo as _demo  # noqa: F401  (registers `demo`, `track`)

__all__ = ["app", "main"]


_terminated = False


def _on_sigterm(signum: int, frame: object) -> None:
    """SIGTERM ends a command as Ctrl-C does: KeyboardInterrupt, so temporaries are removed.

    A repeated SIGTERM while that clean-up runs is ignored (it must not be cut short).
    """
    global _terminated
    if _terminated:
        return
    _terminated = True
    raise KeyboardInterrupt


def main() -> None:
    """Console-script entry point (exit status 130 on SIGINT or SIGTERM, after clean-up)."""
    import signal

    signal.signal(signal.SIGTERM, _on_sigterm)
    app()
