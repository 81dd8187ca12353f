"""The reactive sweep's variants are what they say (benchmarks/sweep_families.py, issue 20).

A variant's ``lead`` makes the clearance objective that ``build_controller`` builds see the moving
obstacles ``lead`` s later than the present, its ``beta`` sets the objective's sharpness, and the
shipped ``Clearance`` is back after the variant; other keys are ``[controller]`` keys.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import baxter_redundancy.control as control
import bench_families as F
import sweep_families as S
from baxter_redundancy.control import Clearance
from baxter_redundancy.experiments.runner import build_controller
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


def test_parse_splits_controller_and_objective_keys() -> None:
    label, ctl, obj = S.parse("xi 2, lead 1 s=xi:2,lead:1")
    assert label == "xi 2, lead 1 s"
    assert ctl == {**F.METHODS["qp-clearance"][1], "xi": 2.0}
    assert obj == {"lead": 1.0}
    assert S.parse("base=")[1:] == (dict(F.METHODS["qp-clearance"][1]), {})


@pytest.mark.parametrize(("beta", "lead"), [(None, 0.7), (20.0, 0.0)])
def test_variant_objective(beta: float | None, lead: float) -> None:
    s = F.generate(ARM, "crossing", 0, F.TUNING_SEED)
    cfg = F.validate({"controller": dict(F.METHODS["qp-clearance"][1])}) | {"obstacle": s.obstacles}
    with S.clearance_with(beta, lead):
        ctl = build_controller(ARM, cfg)
    assert control.Clearance is Clearance  # restored
    t = 1.3
    ctl.observe(t)
    reference = Clearance(ProximityModel(ARM, s.scene, influence=cfg["controller"]["d_i"]),
                          beta=50.0 if beta is None else beta)  # fmt: skip
    reference.observe(t + lead)
    q = np.ascontiguousarray(s.q0)
    got, want = np.zeros(8), np.zeros(8)
    ctl.objective.add_to(ARM, q, 1.0, got)
    reference.add_to(ARM, q, 1.0, want)
    assert ctl.objective.beta == reference.beta
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    shipped = Clearance(ProximityModel(ARM, s.scene, influence=cfg["controller"]["d_i"]))
    shipped.observe(t)
    plain = np.zeros(8)
    shipped.add_to(ARM, q, 1.0, plain)
    assert abs(plain[7] - got[7]) > 1e-6  # the variant is not the shipped objective here
