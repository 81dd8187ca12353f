"""The reactive-avoidance scenes of the demo and the config keys behind them (issue 10)."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments import reactive
from baxter_redundancy.experiments.config import validate
from baxter_redundancy.experiments.runner import run_config, run_experiment, scene_of
from baxter_redundancy.geometry import ProximityModel

LIMIT_EVENTS = {"rejected", "saturated", "limit_clip", "timeout"}


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str], list]:
    return {(s, m): run_experiment(cfg) for s, m, cfg in reactive.reactive_configs()}


def test_configs_are_valid_and_named_once() -> None:
    cfgs = reactive.reactive_configs()
    names = [c["run"]["name"] for _, _, c in cfgs]
    assert len(names) == len(set(names))
    assert {s for s, _, _ in cfgs} == set(reactive.scene_names())


@pytest.mark.parametrize("scene", ["thesis_body_y", "thesis_body_z", "cluttered", "moving", "crossing"])
def test_uncontrolled_collides_and_the_qp_with_clearance_does_not(runs: dict, scene: str) -> None:
    plain = runs[(scene, "k1_0")]
    assert min(float(np.min(r.obstacle_distance)) for r in plain) < -0.01  # the collision to avoid
    ctl = runs[(scene, "qp_clearance")]
    ds = ctl[0].meta["config"]["controller"]["d_s"]
    for r in ctl:
        assert float(np.min(r.obstacle_distance)) > ds - 1e-3, r.name
        assert r.stats["max_position_error_m"] < 5e-3, r.name
        assert r.stats["ok"], r.name
        assert not LIMIT_EVENTS & set(r.event_counts()), r.event_counts()


@pytest.mark.parametrize("scene", ["thesis_body_y", "cluttered", "moving"])
def test_neo_qp_holds_the_stopping_distance(runs: dict, scene: str) -> None:
    """NEO's dampers alone never let the clearance fall below d_s in these scenes."""
    (r,) = runs[(scene, "qp")]
    ds = r.meta["config"]["controller"]["d_s"]
    assert float(np.min(r.obstacle_distance)) > ds - 1e-3
    assert r.stats["max_position_error_m"] < 5e-3


def test_carrying_keeps_the_grasp(runs: dict) -> None:
    for m in reactive.methods_of("carry"):
        left, right = runs[("carry", m)]
        assert right.stats["max_relative_position_error_m"] < 1e-3
        assert right.stats["max_relative_orientation_error_rad"] < 5e-3
        p = left.T[:, :3, 3]
        assert np.linalg.norm(p[-1] - p[0]) > 0.15  # the box moved 18 cm


def test_moving_clearance_is_measured_at_the_samples_time(runs: dict) -> None:
    (r,) = runs[("moving", "qp")]
    arm = br.baxter.left_arm()
    model = ProximityModel(
        arm, scene_of(r.meta["config"], arm), body=False, self_collision=False, influence=10
    )
    for i in (0, len(r.t) // 2, len(r.t) - 1):
        px = model.compute(r.q[i], float(r.t[i]))
        assert r.obstacle_distance[i] == pytest.approx(float(px.d.min()), abs=1e-12)
    # the ball falls: the clearance of the held start posture is not the same at t = 0 and t = 2.5 s
    q0 = r.q[0]
    assert model.compute(q0, 0.0).d.min() != pytest.approx(model.compute(q0, 2.5).d.min(), abs=1e-3)


def _base() -> dict:
    return {
        "run": {"name": "r", "arm": "left", "q0": "thesis_start", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "speed": 0.05, "duration": 0.5},
        "controller": {"objective": "none"},
    }


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"controller": {"d_s": 0.3, "d_i": 0.2}}, r"\[controller\]\.d_s = 0.3 m must be below"),
        ({"controller": {"resolver": "mk", "objective": "posture", "theta_r_deg": [0] * 7}}, "objective"),
        ({"second_arm": {"task": "trajectory"}}, r"needs a \[second_arm.trajectory\] table"),
        (
            {"second_arm": {"task": "hold", "trajectory": {"kind": "line"}}},
            r"\[second_arm.trajectory\] is given but",
        ),
        (
            {"second_arm": {"task": "relative", "trajectory": {"speed": -1}}},
            r"\[second_arm.trajectory\]\.speed",
        ),
        ({"second_arm": {"task": "jump"}}, r"\[second_arm\]\.task"),
        (
            {"obstacle": [{"name": "ball", "shape": "sphere", "center": [0, 0, 1], "radius": -1}]},
            r'"ball".*radius',
        ),
        ({"obstacle": [{"shape": "cone"}]}, r"shape"),
    ],
)
def test_bad_config_names_the_key(change: dict, match: str) -> None:
    cfg = _base()
    for table, keys in change.items():
        if isinstance(keys, dict):
            cfg.setdefault(table, {}).update(keys)
        else:
            cfg[table] = keys
    with pytest.raises(ConfigError, match=match):
        validate(cfg, "cfg")


def test_run_config_refuses_two_arms_and_run_experiment_runs_them() -> None:
    cfg = {**_base(), "second_arm": {"task": "hold", "q0_deg": list(reactive.MIRRORED_START_DEG)}}
    with pytest.raises(ConfigError, match="run_experiment"):
        run_config(cfg)
    left, right = run_experiment(cfg)
    assert (left.name, right.name) == ("r_left", "r_right")
    assert right.stats["max_position_error_m"] < 1e-6  # held
    assert left.stats["min_arm_distance_m"] == right.stats["min_arm_distance_m"] > 0.3


def test_teach_needs_the_single_sphere() -> None:
    cfg = {**_base(), "controller": {"objective": "posture", "teach": True}}
    cfg["obstacle"] = [{"name": "ball", "shape": "sphere", "center": [0.5, 0.45, 0.52], "radius": 0.05}]
    with pytest.raises(ConfigError, match=r"teach needs an \[obstacle\] table \(one sphere\)"):
        validate(cfg, "cfg")
