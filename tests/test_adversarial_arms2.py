"""Adversarial probes of the capsule models, MuJoCo for any arm and the planner, as a user of a new arm meets them."""

from __future__ import annotations

from typing import Any

import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.robots import from_description
from baxter_redundancy.robots.capsules import CapsuleModel


def _panda_capsules() -> dict[str, Any]:
    caps = br.panda.arm().capsules
    assert caps is not None
    return caps.describe()


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        # was: np.array(..., int64) truncated 1.5 to frame 1: a capsule silently on another link
        (lambda d: {**d, "a_frame": [f + 0.5 for f in d["a_frame"]]}, "whole frame indices"),
        # was: OverflowError (a traceback from `report` reading an edited meta.json)
        (lambda d: {**d, "b_frame": [2**70] * len(d["b_frame"])}, "whole frame indices"),
        # was: int(7.5) = 7 accepted
        (lambda d: {**d, "n": 7.5}, "integer >= 1"),
        # was: 1 and "1" both became the name "1" after the distinctness check
        (lambda d: {**d, "names": [1, "1", *d["names"][2:]]}, "non-empty strings"),
        (lambda d: {**d, "names": ["", *d["names"][1:]]}, "non-empty strings"),
        # was: int(0.5) = 0: the pair (0, 1) excluded
        (lambda d: {**d, "exclude": [[0.5, 1]]}, "two capsule indices"),
    ],
)
def test_a_badly_edited_capsule_model_is_an_input_error(edit: Any, words: str) -> None:
    bad = edit(_panda_capsules())
    with pytest.raises(InputError, match=words):
        CapsuleModel.from_dict(bad)
    desc = {**br.panda.arm().describe(), "capsules": bad}
    with pytest.raises(InputError, match=words):
        from_description(desc)


def test_whole_numbers_read_from_json_as_floats_still_load() -> None:
    d = _panda_capsules()
    m = CapsuleModel.from_dict({**d, "a_frame": [float(f) for f in d["a_frame"]], "n": 7})
    assert m.a_frame.tolist() == d["a_frame"]


def test_direct_constructor_refuses_string_exclusions_with_an_input_error() -> None:
    # was: int("a") -> a bare ValueError naming nothing of the model
    with pytest.raises(InputError, match="two capsule indices"):
        CapsuleModel(
            names=("a", "b"),
            a_frame=[0, 1],
            a=[[0.0, 0.0, 0.0]] * 2,
            b_frame=[1, 2],
            b=[[0.0, 0.0, 0.1]] * 2,
            radius=[0.05, 0.05],
            exclude=(("a", "b"),),  # type: ignore[arg-type]
        )
