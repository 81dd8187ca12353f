"""Follow-ups of what earlier adversarial passes noticed and left (session of 2026-12-22, evening)."""

from __future__ import annotations

import json
from pathlib import Path

import baxter_redundancy as br
from baxter_redundancy.experiments.config import config_arm, is_baxter, validate


def test_a_urdf_config_does_not_record_the_builtin_name_it_defaults_to(tmp_path: Path) -> None:
    """A URDF arm's validated config (and so its run's ``experiment.json``) said ``[robot].name =
    "baxter"`` beside the ``urdf`` key: the name's default, not the arm that ran."""
    urdf = br.robots.builtin.urdf_path("iiwa14")
    cfg = validate({"robot": {"urdf": str(urdf), "base": "base_link", "tip": "tool0"}})
    assert "name" not in cfg["robot"] and cfg["robot"]["urdf"] == str(urdf)
    assert not is_baxter(cfg) and config_arm(cfg).n == 7
    again = validate(json.loads(json.dumps(cfg)))  # a recorded config validates to itself
    assert again["robot"] == cfg["robot"]
    assert is_baxter(validate({}))  # Baxter's default is untouched
    assert validate({"robot": {"name": "panda"}})["robot"]["name"] == "panda"


def test_a_wrong_length_max_acceleration_names_the_file_and_key(tmp_path: Path) -> None:
    """``[controller].max_acceleration = [1, 2]`` was refused by the Controller, late and without the
    file's name or the key's table; now by the config check, as every other key is."""
    import pytest

    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.config import load_toml

    f = tmp_path / "ma.toml"
    f.write_text("[controller]\nmax_acceleration = [1.0, 2.0]\n", encoding="utf-8")
    with pytest.raises(
        ConfigError, match=r"ma\.toml: \[controller\]\.max_acceleration must be one number or 7"
    ):
        load_toml(f)
    for ok in (2.0, [2.0], [2.0] * 7):
        assert validate({"controller": {"max_acceleration": ok}})["controller"]["max_acceleration"] == ok


def test_the_planner_refuses_a_damper_stop_at_or_beyond_the_influence() -> None:
    """With damper_gain given, damper_stop >= the model's influence (d_s >= d_i) silently turned the
    approach preference off and gave approach_gain 0 (found by the seventh adversarial pass; the
    Controller refuses such dampers)."""
    import pytest

    from baxter_redundancy.errors import InputError
    from baxter_redundancy.geometry import ProximityModel
    from baxter_redundancy.loop import Line
    from baxter_redundancy.planning import plan_path

    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    path = Line.along(arm, q0, axis="y", speed=0.05, duration=0.2)
    model = ProximityModel(arm, influence=0.1)
    for d_s in (0.1, 0.2):
        with pytest.raises(
            InputError, match=r"damper_stop = .* must be below the proximity model's influence 0\.1 m"
        ):
            plan_path(arm, path, q0, model, rate=50.0, samples=16, damper_gain=1.0, damper_stop=d_s)
    plan = plan_path(arm, path, q0, model, rate=50.0, samples=16, damper_gain=1.0, damper_stop=0.05)
    assert plan.feasible
