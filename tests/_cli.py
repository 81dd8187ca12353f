"""Helpers the tests share: the CLI in process and in a fresh interpreter, its one-line errors, an Xvfb."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from typer.testing import CliRunner

SRC = str(Path(__file__).resolve().parents[1] / "src")


def cli(*args: str) -> Any:
    """The CLI in this process (typer's runner): the result has ``exit_code``, ``output``, ``exception``."""
    from baxter_redundancy.cli import app

    return CliRunner().invoke(app, list(args))


def one_error_line(r: Any) -> str:
    """The CLI's stderr (CliRunner mixes it into output): exactly one line, starting 'error: '."""
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert r.exit_code == 2, r.output
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert r.exception is None or isinstance(r.exception, SystemExit)
    return lines[0]


def cli_process(
    args: Sequence[str], cwd: Path, env: dict[str, str] | None = None, timeout: float = 300.0
) -> subprocess.CompletedProcess[str]:
    """The CLI in a fresh interpreter (MuJoCo's platform and GLFW are per process), in ``cwd``."""
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "baxter_redundancy.cli", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@contextlib.contextmanager
def xvfb(xvfb_path: str, *extra: str, screen: str = "1024x768x24") -> Iterator[str]:
    """A fresh Xvfb on a display number it picks itself (``-displayfd``), without TCP; yields ``":N"``."""
    r, w = os.pipe()
    proc = subprocess.Popen(
        [xvfb_path, "-displayfd", str(w), "-screen", "0", screen, "-nolisten", "tcp", *extra],
        pass_fds=(w,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(w)
    try:
        with os.fdopen(r) as f:
            number = f.readline().strip()
        assert number.isdigit(), f"Xvfb gave no display number ({number!r})"
        yield f":{number}"
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:  # pragma: no cover - a hung server
            proc.kill()
            proc.wait()
