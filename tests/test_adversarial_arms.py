"""Adversarial probes of the URDF-arm paths: each CLI run ends with a documented status, never a traceback."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from tests._cli import cli_process

SRC = Path(__file__).resolve().parents[1] / "src"

ONE_JOINT = (
    '<robot name="one"><link name="a"/><link name="b"/>'
    '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
    '<origin xyz="0 0 0.3"/><limit lower="-1" upper="1" velocity="1" effort="1"/></joint></robot>'
)


def _cli(*args: str, cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    return cli_process(args, cwd, timeout=timeout)


def test_model_of_an_arm_with_fewer_than_six_joints_prints_a_flat_ellipsoid(tmp_path: Path) -> None:
    # was: J (6, 1) reached ellipsoid_volume outside the command's try -> traceback, exit 1
    (tmp_path / "one.urdf").write_text(ONE_JOINT)
    r = _cli("model", "--urdf", "one.urdf", "--base", "a", "--tip", "b", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-800:]
    assert "ellipsoid volume = 0" in r.stdout
    assert "condition number = inf" in r.stdout


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs os.mkfifo (POSIX)")
def test_urdf_that_is_a_fifo_is_refused_not_read(tmp_path: Path) -> None:
    # was: read_text() on a FIFO blocks until a writer comes (forever)
    for name in ("arm.urdf", "arm.xacro"):
        os.mkfifo(tmp_path / name)
        r = _cli("model", "--urdf", name, "--base", "a", "--tip", "b", cwd=tmp_path, timeout=90.0)
        assert r.returncode == 2, r.stderr[-800:]
        assert r.stderr.strip().splitlines()[-1] == f"error: cannot read URDF {name}: not a regular file"


def _chain(n: int) -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.1" rpy="0 {0.3 * (i % 2)} 0"/><axis xyz="{"0 1 0" if i % 2 else "0 0 1"}"/>'
        '<limit lower="-2" upper="2" velocity="1" effort="10"/></joint>'
        for i in range(n)
    )
    return f'<robot name="c{n}">{links}{joints}</robot>'


@pytest.mark.parametrize("n", [6, 8])
def test_track_refuses_an_arm_that_is_not_7_joint_by_its_joint_count(tmp_path: Path, n: int) -> None:
    # was: "[run].q0_deg must be a list of 7 numbers, got [0.0, ...]", a key the user never gave
    (tmp_path / "c.urdf").write_text(_chain(n))
    r = _cli(
        "track", "--urdf", "c.urdf", "--base", "l0", "--tip", f"l{n}", "--duration", "1", "--out", "o",
        "--no-figures", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-800:]
    assert r.stderr.strip().splitlines()[-1].endswith(f"a run needs a 7-joint arm; c.urdf has {n} joints")
    assert not (tmp_path / "o").exists()


def test_ik_all_postures_refuses_a_6_joint_arm_before_solving(tmp_path: Path) -> None:
    # was: the IK solution printed (exit status 2 after it), the refusal only in the tracer
    (tmp_path / "c.urdf").write_text(_chain(6))
    r = _cli(
        "ik", "--urdf", "c.urdf", "--base", "l0", "--tip", "l6", "--pose", "0.1", "0", "0.5", "0", "0", "0",
        "1", "--all-postures", "--out", "o", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-800:]
    assert "position error" not in r.stdout
    assert r.stderr.strip().splitlines()[-1] == (
        "error: --all-postures traces the self-motion of a 7-joint arm; this one has 6 joints"
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(("lo", "hi"), [("0.5", "0.5"), ("2", "-2")])
def test_search_refuses_a_urdf_joint_whose_range_is_empty(tmp_path: Path, lo: str, hi: str) -> None:
    # was: lower == upper loaded, then search died in an IndexError (exit 1)
    (tmp_path / "c.urdf").write_text(
        _chain(7).replace('lower="-2" upper="2"', f'lower="{lo}" upper="{hi}"', 1)
    )
    r = _cli(
        "search", "--urdf", "c.urdf", "--base", "l0", "--tip", "l7", "--step", "60", "--out", "o",
        "--no-figures", "--no-refine", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-800:]
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(
        f"error: URDF joint 'j0': limit lower={float(lo):g} is not below upper={float(hi):g}"
    )
    assert not (tmp_path / "o").exists()


def test_unknown_pose_of_a_urdf_arm_says_it_has_none(tmp_path: Path) -> None:
    # was: "known poses: " followed by nothing
    import baxter_redundancy as br

    (tmp_path / "c.urdf").write_text(_chain(7))
    arm = br.Arm.from_urdf(tmp_path / "c.urdf", base_link="l0", tip_link="l7")
    with pytest.raises(br.InputError, match=r"known poses: none \(this arm has no named poses"):
        arm.pose("ready")


def test_an_empty_urdf_path_is_named_as_empty(tmp_path: Path) -> None:
    # was: "cannot read URDF .: [Errno 21] Is a directory: '.'" (Path("") is the current folder)
    r = _cli("model", "--urdf", "", "--base", "l0", "--tip", "l7", cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-800:]
    assert r.stderr.strip().splitlines()[-1] == "error: the URDF path is empty"


@pytest.mark.parametrize("key", ["velocity", "effort"])
def test_a_negative_urdf_speed_or_torque_limit_is_refused_not_read_as_no_limit(key: str) -> None:
    # was: velocity="-3" became an infinite speed cap (as for 0 or absent)
    import baxter_redundancy as br

    text = _chain(7).replace(f'{key}="{"1" if key == "velocity" else "10"}"', f'{key}="-3"', 1)
    with pytest.raises(br.InputError, match=rf"URDF joint 'j0': limit {key}=-3 is negative"):
        br.Arm.from_urdf(Path("c.urdf"), base_link="l0", tip_link="l7", text=text)


def test_track_refuses_a_urdf_arm_without_speed_limits_before_any_work(tmp_path: Path) -> None:
    # was: a progress bar, then "speed_limits must be > 0 and finite, got array([inf, ...])"
    (tmp_path / "c.urdf").write_text(_chain(7).replace(' velocity="1"', "", 2))
    r = _cli(
        "track", "--urdf", "c.urdf", "--base", "l0", "--tip", "l7", "--duration", "1", "--out", "o",
        "--no-figures", cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr[-800:]
    assert (
        r.stderr.strip()
        .splitlines()[-1]
        .endswith(
            "a run needs a speed limit on every joint; c.urdf gives none (no <limit velocity>, or 0) for j0, j1"
        )
    )
    assert not (tmp_path / "o").exists()


def test_a_urdf_offset_beyond_a_kilometre_is_refused_naming_the_joint(tmp_path: Path) -> None:
    # was: xyz="1e308" overflowed the FK to inf, and the messages blamed the configuration
    (tmp_path / "far.urdf").write_text(ONE_JOINT.replace('xyz="0 0 0.3"', 'xyz="0 0 1e308"'))
    r = _cli("model", "--urdf", "far.urdf", "--base", "a", "--tip", "b", cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-800:]
    last = r.stderr.strip().splitlines()[-1]
    assert "joint 'j'" in last and "more than 1000 m" in last


def test_a_urdf_above_the_size_cap_is_refused_before_parsing(tmp_path: Path) -> None:
    # was: no cap (32 MB of links took 850 MB of memory to parse)
    from baxter_redundancy.robots import urdf

    big = tmp_path / "big.urdf"
    with big.open("w") as f:
        f.write(ONE_JOINT[: -len("</robot>")])
        f.write("<!-- padding -->" * (urdf.MAX_URDF_BYTES // 16 + 1))
        f.write("</robot>")
    r = _cli("model", "--urdf", "big.urdf", "--base", "a", "--tip", "b", cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-800:]
    assert "above the 16,777,216 read" in r.stderr.strip().splitlines()[-1]
