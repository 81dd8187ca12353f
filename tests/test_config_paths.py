"""A relative ``[robot].urdf`` in an experiment file is taken from that file's folder, not the current one."""

from __future__ import annotations

from pathlib import Path

import pytest

from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments.config import config_arm, load_toml, validate
from baxter_redundancy.robots.builtin import urdf_text

TOML = """
[robot]
urdf = "{urdf}"
base = "panda_link0"
tip = "panda_hand_tcp"
"""


def _write(folder: Path, urdf: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "my_arm.urdf").write_text(urdf_text("panda"), encoding="utf-8")
    toml = folder / "arm.toml"
    toml.write_text(TOML.format(urdf=urdf), encoding="utf-8")
    return toml


def test_a_relative_urdf_is_read_from_the_toml_files_folder(tmp_path: Path, monkeypatch) -> None:
    _write(tmp_path / "configs", "my_arm.urdf")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    assert not Path("my_arm.urdf").exists()  # read from the current folder, it would not be found
    cfg = load_toml(Path("..") / "configs" / "arm.toml")
    assert cfg["robot"]["urdf"] == str(Path("..") / "configs" / "my_arm.urdf")
    arm = config_arm(cfg)
    assert arm.n == 7 and arm.joint_names[0] == "panda_joint1"
    # a sub-folder of the TOML file's folder too
    _write(tmp_path / "configs2" / "urdf", "urdf/my_arm.urdf")
    (tmp_path / "configs2" / "arm.toml").write_text(TOML.format(urdf="urdf/my_arm.urdf"), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    assert load_toml("configs2/arm.toml")["robot"]["urdf"] == str(Path("configs2") / "urdf" / "my_arm.urdf")


def test_an_absolute_urdf_is_kept_and_data_is_from_the_current_folder(tmp_path: Path, monkeypatch) -> None:
    absolute = tmp_path / "abs" / "my_arm.urdf"
    toml = _write(tmp_path / "abs", str(absolute))
    monkeypatch.chdir(tmp_path)
    assert load_toml(toml)["robot"]["urdf"] == str(absolute)
    # validate() takes data, not a file: a relative path stays as given (the current folder's)
    cfg = validate({"robot": {"urdf": "abs/my_arm.urdf", "base": "panda_link0", "tip": "panda_hand_tcp"}})
    assert cfg["robot"]["urdf"] == "abs/my_arm.urdf" and config_arm(cfg).n == 7


def test_a_missing_urdf_names_the_resolved_path(tmp_path: Path) -> None:
    toml = tmp_path / "cfg" / "arm.toml"
    toml.parent.mkdir()
    toml.write_text(TOML.format(urdf="nowhere.urdf"), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[robot\]: cannot read URDF .*cfg.nowhere\.urdf"):
        load_toml(toml)  # the path read is the TOML file's folder's
    bad = tmp_path / "bad.toml"
    bad.write_text('[robot]\nurdf = 3\nbase = "a"\ntip = "b"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[robot\]\.urdf"):
        load_toml(bad)  # a wrong type is still the validator's message
