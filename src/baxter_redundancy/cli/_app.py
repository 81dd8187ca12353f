"""The typer application object shared by the command modules."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="baxter-redundancy",
    help="Kinematic redundancy resolution of 7-DOF arms, with the Rethink Baxter built in.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def fail(message: str) -> typer.Exit:
    """Print a clear error on stderr and return the Exit to raise (code 2)."""
    typer.secho(f"error: {message}", err=True, fg=typer.colors.RED)
    return typer.Exit(code=2)


@app.callback()
def _root() -> None:
    """Kinematic redundancy resolution of 7-DOF arms, with the Rethink Baxter built in."""
