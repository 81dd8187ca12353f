"""The reactive self-motion scan (planning.SelfMotionScan, ``[controller] scan = true``; issue 20).

Its waypoint lies on the present self-motion (the same tool pose), is clearer than the arm by the
margin, and is at most ``hop`` samples along; with nothing clearer it pulls nowhere; it takes the
other arm's observed state; the config refuses it where it has no meaning; and on a family scene
where the clearance gradient alone loses the path it keeps it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_families as F
from baxter_redundancy.control import Clearance, WeightedSum
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.experiments.config import validate
from baxter_redundancy.experiments.runner import build_controller
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.kinematics.ik import pose_errors
from baxter_redundancy.planning import SelfMotionScan
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()
Q0 = ARM.pose("thesis_start")


def test_nothing_clearer_pulls_nowhere() -> None:
    model = ProximityModel(ARM, influence=0.3, body=False, self_collision=False)  # d = 0.3 everywhere
    scan = SelfMotionScan(ARM, model)
    scan.observe(0.0)
    scan.update(Q0)
    assert np.array_equal(scan.gradient(ARM, Q0), np.zeros(7))
    assert scan.waypoint is None and scan.scans == 1
    assert float(scan.value(ARM, Q0)) == 0.0


def test_waypoint_is_on_the_self_motion_and_clearer() -> None:
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    model = ProximityModel(ARM, s.scene, influence=0.3)
    scan = SelfMotionScan(ARM, model, lead=0.0, hop=3)
    q = np.ascontiguousarray(s.q0)
    scan.observe(0.0)
    scan.update(q)
    g = scan.gradient(ARM, q)
    w = scan.waypoint
    assert w is not None
    e = w - q  # the pull: towards the waypoint, its length at most reach
    np.testing.assert_allclose(g, e * min(1.0, scan.reach / np.linalg.norm(e)), rtol=1e-14, atol=1e-17)
    assert np.linalg.norm(g) <= scan.reach * (1 + 1e-14)
    dp, ang = pose_errors(ARM, w, ARM.fk(q))
    assert dp < 1e-8 and ang < 1e-8  # the same tool pose
    target = scan.target
    assert target is not None
    d = [float(model.compute(x, 0.0).d.min()) for x in (q, target)]
    assert d[1] > d[0] + scan.margin + 0.005  # the target is clearer than the arm by the margin
    Q = scan._Q
    j, jw, jt = (int(np.argmin(np.linalg.norm(Q - x, axis=1))) for x in (q, w, target))
    assert min(j, jt) <= jw <= max(j, jt) and 0 < abs(jw - j) <= 3  # on the way, at most hop along
    assert np.all(w >= ARM.lower) and np.all(w <= ARM.upper)


def test_scans_once_per_period_and_on_new_postures() -> None:
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    scan = SelfMotionScan(ARM, ProximityModel(ARM, s.scene, influence=0.3), period=0.05)
    q = np.ascontiguousarray(s.q0)
    for k in range(10):  # 10 steps of 10 ms, the same posture: scans at 0 and 0.05 s
        scan.observe(0.01 * k)
        scan.update(q)
    assert scan.scans == 2
    never = SelfMotionScan(ARM, ProximityModel(ARM, s.scene, influence=0.3), period=5.0)
    for k in range(12):  # never observed: new postures still re-scan (every EVALS + 1)
        never.update(q + 1e-6 * k)
    assert never.scans == 2


def test_other_arm_state_is_taken_when_observed() -> None:
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    right = baxter.right_arm()
    model = ProximityModel(ARM, s.scene, other_arm=right, influence=0.3)
    scan = SelfMotionScan(ARM, model)
    q = np.ascontiguousarray(s.q0)
    scan.observe(0.0)  # no state of the other arm: no scan result, no exception
    scan.update(q)
    assert np.array_equal(scan.gradient(ARM, q), np.zeros(7))
    scan2 = SelfMotionScan(ARM, model)
    scan2.observe(0.0, (right.pose("thesis_start"), np.zeros(7)))
    scan2.update(q)
    assert scan2.scans == 1


@pytest.mark.parametrize(
    ("kw", "word"),
    [({"samples": 4}, "samples"), ({"period": 0.0}, "period"), ({"lead": -1.0}, "lead"),
     ({"hop": 0}, "hop"), ({"gain": 0.0}, "gain")],
)  # fmt: skip
def test_bad_settings_are_named(kw: dict, word: str) -> None:
    with pytest.raises(ConfigError, match=word):
        SelfMotionScan(ARM, ProximityModel(ARM), **kw)
    with pytest.raises(ConfigError, match="ProximityModel"):
        SelfMotionScan(ARM, object())  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("ctl", "word"),
    [({"resolver": "qp", "objective": "none", "scan": True}, "objective = 'clearance'"),
     ({"resolver": "qp", "objective": "clearance", "scan": True, "plan": True}, "plan = true"),
     ({"resolver": "qp", "objective": "clearance", "scan": True, "k1": 0.0}, "k1")],
)  # fmt: skip
def test_config_refuses_scan_without_meaning(ctl: dict, word: str) -> None:
    with pytest.raises(ConfigError, match=word):
        validate({"controller": ctl})


def test_build_controller_adds_the_scan() -> None:
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    cfg = F.config("qp-scan") | {"obstacle": s.obstacles}
    ctl = build_controller(ARM, cfg)
    assert isinstance(ctl.objective, WeightedSum)
    kinds = [type(o) for _, o in ctl.objective.parts]
    assert kinds == [Clearance, SelfMotionScan]
    plain = build_controller(ARM, F.config("qp-clearance") | {"obstacle": s.obstacles})
    assert type(plain.objective) is Clearance


def test_scan_keeps_the_path_the_gradient_loses() -> None:
    """Seed 1 ``shapes`` 4: QP + clearance gives up the path (tens of mm off); with the scan the tool
    stays within 5 mm and nothing is entered (margins of tens of mm either way)."""
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    got = {}
    for method in ("qp-clearance", "qp-scan"):
        outcomes: list[int] = []
        run = A.run_scene(ARM, s, F._factory(F.config(method), s.scene, None, outcomes))
        got[method] = F.score(ARM, s, run, outcomes)
    assert got["qp-clearance"]["max_path_error_m"] > 0.03
    assert got["qp-scan"]["max_path_error_m"] < 0.004
    assert got["qp-scan"]["success_all"]
    assert min(v for v in got["qp-scan"]["min_clearance_m"].values() if v is not None) > 0.015


def test_add_to_is_the_gradient_and_value() -> None:
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    model = ProximityModel(ARM, s.scene, influence=0.3)
    a, b = SelfMotionScan(ARM, model), SelfMotionScan(ARM, model)
    q = np.ascontiguousarray(s.q0)
    a.observe(0.0)
    b.observe(0.0)
    out = np.zeros(8)
    a.add_to(ARM, q, 2.0, out)
    b.update(q)
    g = b.gradient(ARM, q)
    assert np.any(g != 0.0)
    np.testing.assert_allclose(out[:7], 2.0 * g, rtol=1e-15, atol=0)
    np.testing.assert_allclose(out[7], 2.0 * float(b.value(ARM, q)), rtol=1e-15, atol=0)


def test_scan_defaults_the_damper_gain_it_was_measured_with() -> None:
    base = {"resolver": "qp", "objective": "clearance", "k1": 30.0}
    assert validate({"controller": base | {"scan": True}})["controller"]["xi"] == 2.0
    assert validate({"controller": base | {"scan": True, "xi": 1.0}})["controller"]["xi"] == 1.0
    assert validate({"controller": base})["controller"]["xi"] == 1.0


def test_gradient_is_the_value_s_derivative_beyond_reach_too() -> None:
    """The Huber potential: central differences of the value equal the pull, inside reach and beyond."""
    s = F.generate(ARM, "shapes", 4, F.TUNING_SEED)
    scan = SelfMotionScan(ARM, ProximityModel(ARM, s.scene, influence=0.3), reach=0.1)
    q = np.ascontiguousarray(s.q0)
    scan.observe(0.0)
    scan.update(q)
    w = scan.waypoint
    assert w is not None
    rng = np.random.default_rng(7)
    for scale in (0.01, 0.2):  # |q_w - q| within reach, and beyond it
        x = w + scale * rng.standard_normal(7)
        fd = np.array([(scan.value(ARM, x + h) - scan.value(ARM, x - h)) / 2e-6 for h in 1e-6 * np.eye(7)])
        np.testing.assert_allclose(scan.gradient(ARM, x), fd, rtol=1e-6, atol=1e-9)
    assert np.linalg.norm(scan.gradient(ARM, w + 0.2 * np.ones(7))) == pytest.approx(0.1, rel=1e-12)
