"""The README's Python API example runs and does what its comments say."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import baxter_redundancy as br

README = Path(__file__).resolve().parents[1] / "README.md"


def api_example() -> str:
    text = README.read_text()
    section = text[text.index("## Python API") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_api_example_runs() -> None:
    code = api_example()
    last = code.rstrip().splitlines()[-1]
    assert last.startswith("arm.fk([0, 0, 0, 3.0")  # the example ends with the error it promises
    ns: dict = {}
    exec("\n".join(code.rstrip().splitlines()[:-1]), ns)
    assert ns["J"].shape == (6, 7) and ns["H"].shape == (7, 6, 7) and ns["g"].shape == (7,)
    assert ns["T"].shape == (100_000, 4, 4) and ns["w"].shape == (100_000,)
    assert np.isclose(ns["v"], br.ball_volume(6) * br.manipulability(ns["J"]))
    with pytest.raises(br.JointLimitError, match=r"left_e1 = 3 rad is above the upper limit"):
        exec(last, ns)
