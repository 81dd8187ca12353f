"""The scripts of ``examples/`` run, in a fresh interpreter, write nothing, and use only the public API.

Each example asserts the claim it demonstrates, so its exit status is the check; the printed
lines are checked for the numbers it reports.
"""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))

# A line each example must print (its headline numbers).
PRINTS = {
    "singularity_avoidance.py": r"min w grows by \d+\.\d %",
    "obstacle_avoidance.py": r"k1 = 1: min distance = \+0\.\d+ m",
    "ik_self_motion.py": r"best  w = 0\.\d+ at q",
    "custom_objective.py": r"k1 = 2: elbow height 0\.\d+ m -> 0\.\d+ m",
    "reactive_avoidance.py": r"QP      min clearance  \+\d+\.\d mm",
}


def test_every_example_is_listed() -> None:
    assert {p.name for p in SCRIPTS} == set(PRINTS)
    readme = (EXAMPLES / "README.md").read_text()
    for p in SCRIPTS:
        assert f"`{p.name}`" in readme, f"{p.name} is not described in examples/README.md"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_example_uses_only_the_public_api(script: Path) -> None:
    for node in ast.walk(ast.parse(script.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module, *(a.name for a in node.names)]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        for name in names:
            assert not any(part.startswith("_") for part in name.split(".")), (
                f"{script.name} imports the private name {name!r}"
            )


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.stem)
def test_example_runs_and_writes_nothing(script: Path, tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{script.name} failed:\n{proc.stdout}\n{proc.stderr}"
    assert re.search(PRINTS[script.name], proc.stdout), proc.stdout
    assert sorted(tmp_path.iterdir()) == []  # nothing written to the working directory
