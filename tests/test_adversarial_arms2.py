"""Adversarial probes of the capsule models, MuJoCo for any arm and the planner, as a user of a new arm meets them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from tests._cli import cli

import baxter_redundancy as br
from baxter_redundancy.errors import ConfigError, InputError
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


PANDA_SELF_COLLIDING_DEG = [45.5, -46.5, -152.4, -173.2, 104.0, 196.2, 35.4]  # hand 17 cm inside link0


def test_an_avoidance_run_from_a_self_colliding_start_is_refused(tmp_path: Path) -> None:
    # was: the QP ran it to "ok", exit 0, with the hand 166.7 mm inside link0 the whole run
    (tmp_path / "sc.toml").write_text(
        '[robot]\nname = "panda"\n[run]\nq0_deg = ' + repr(PANDA_SELF_COLLIDING_DEG) + "\n"
        "[trajectory]\nduration = 0.3\nspeed = 0.05\n"
        '[controller]\nresolver = "qp"\nobjective = "none"\nd_s = 0.005\n'
    )
    r = cli("track", "-c", str(tmp_path / "sc.toml"), "--out", str(tmp_path / "out"))
    assert r.exit_code == 2, r.output  # one error line (after the progress bar's first frame)
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert [ln for ln in r.output.splitlines() if ln.startswith("error: ")] == [
        r.output.strip().splitlines()[-1]
    ]
    assert "start posture is in collision" in r.output and "own link0" in r.output
    assert not (tmp_path / "out").exists()


def test_the_start_check_passes_clear_and_touching_starts() -> None:
    from baxter_redundancy.experiments.runner import (
        check_start_clear,
        config_arm,
        initial_configuration,
        proximity_of,
        validate,
    )

    base = {"trajectory": {"duration": 0.3}, "controller": {"resolver": "qp", "objective": "none"}}
    # Baxter's thesis start (body and own links watched) and the Panda's default start are clear
    for robot in ("baxter", "panda", "iiwa14", "xarm7", "sawyer"):
        cfg = validate({**base, "robot": {"name": robot}})
        arm = config_arm(cfg)
        check_start_clear(cfg, arm, initial_configuration(arm, cfg["run"]))
    # a sphere moved onto the hand (d = 0 up to rounding) is touching, not a collision
    sphere = {"shape": "sphere", "center": [0.5, 0.2, 0.5], "radius": 0.05}
    cfg = validate({**base, "robot": {"name": "panda"}, "obstacle": [sphere]})
    arm = config_arm(cfg)
    q0 = initial_configuration(arm, cfg["run"])
    p = proximity_of(cfg, arm).compute(q0)
    i = int(np.flatnonzero(p.kind == 0)[np.argmin(p.d[p.kind == 0])])
    touching = {**sphere, "center": (np.array(sphere["center"]) + p.d[i] * p.normal[i]).tolist()}
    cfg = validate({**base, "robot": {"name": "panda"}, "obstacle": [touching]})
    d = proximity_of(cfg, arm).compute(q0).d
    assert abs(d.min()) < 1e-9
    check_start_clear(cfg, arm, q0)
    # 1 mm inside a scene obstacle runs (its obstacle distance, reported, is negative); the own links are clear
    inside = {**sphere, "center": (np.array(sphere["center"]) + (p.d[i] + 0.001) * p.normal[i]).tolist()}
    cfg = validate({**base, "robot": {"name": "panda"}, "obstacle": [inside]})
    check_start_clear(cfg, arm, q0)
    # the self-colliding start is refused with or without a scene
    cfg = validate({**base, "robot": {"name": "panda"}, "run": {"q0_deg": PANDA_SELF_COLLIDING_DEG}})
    with pytest.raises(ConfigError, match="own link0"):
        check_start_clear(cfg, arm, initial_configuration(arm, cfg["run"]))


def test_plan_of_an_hour_long_path_is_refused_before_any_work(tmp_path: Path) -> None:
    # was: 360,001 instants x 64 samples = 23 million postures (1.3 GB of joint values, then the
    # clearance of each) allocated and computed on a shared machine: an effective hang
    from baxter_redundancy.planning import planner

    (tmp_path / "long.toml").write_text(
        '[robot]\nname = "panda"\n[trajectory]\nduration = 3600.0\nspeed = 0.0001\n'
        '[controller]\nresolver = "qp"\nobjective = "none"\nk1 = 5.0\nd_s = 0.005\nplan = true\n'
    )
    r = cli("track", "-c", str(tmp_path / "long.toml"), "--out", str(tmp_path / "out"))
    assert r.exit_code == 2, r.output
    last = r.output.strip().splitlines()[-1]
    assert last.startswith("error: [controller].plan: the plan would hold 360001 instants x 64 samples"), last
    assert not (tmp_path / "out").exists()
    assert 360_001 * 64 > planner.MAX_POSTURES >= 501 * 4096  # the benchmark's 5 s path at 4096 samples fits


def _seven_joint_urdf(inertia: str) -> str:
    links = "".join(
        f'<link name="l{i}">'
        + (f'<inertial><mass value="1"/><inertia {inertia}/></inertial>' if i else "")
        + "</link>"
        for i in range(8)
    )
    joints = "".join(
        f'<joint name="j{i + 1}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<axis xyz="{"0 1 0" if i % 2 else "0 0 1"}"/><origin xyz="0 0 {0.2 if i % 2 else 0.1}"/>'
        '<limit lower="-2.8" upper="2.8" velocity="2" effort="50"/></joint>'
        for i in range(7)
    )
    return f'<robot name="r7">{links}{joints}</robot>'


@pytest.mark.parametrize(
    "inertia",
    [
        'ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"',  # a point mass
        'ixx="-0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"',
        'ixx="0.01" iyy="0.01" izz="0.05" ixy="0" ixz="0" iyz="0"',  # A + B < C
    ],
)
def test_a_urdf_inertia_mujoco_cannot_compile_is_one_line_naming_the_link(
    tmp_path: Path, inertia: str
) -> None:
    # was: "MuJoCo could not compile the model: Error: ... in fullinertia\nElement name 'arm_1', id 2":
    # two lines, naming MuJoCo's body instead of the URDF link
    pytest.importorskip("mujoco")
    (tmp_path / "r7.urdf").write_text(_seven_joint_urdf(inertia))
    (tmp_path / "r7.toml").write_text(
        f'[robot]\nurdf = "{(tmp_path / "r7.urdf").as_posix()}"\nbase = "l0"\ntip = "l7"\n[run]\nq0_deg = [0, 30, 0, 40, 0, 30, 0]\n'
        '[trajectory]\nduration = 0.1\nspeed = 0.05\n[controller]\ntask = "position"\n'
    )
    r = cli("track", "-c", str(tmp_path / "r7.toml"), "--backend", "mujoco", "--out", str(tmp_path / "out"))
    assert r.exit_code == 2, r.output
    errors = [ln for ln in r.output.splitlines() if ln.strip() and not ln.startswith("run ")]
    assert len(errors) == 1 and errors[0].startswith("error: "), r.output
    assert "link(s) l1 " in errors[0] and "A + B >= C" in errors[0]


@pytest.mark.parametrize(
    ("points", "words"),
    [
        ([[1e300, 0.0, 0.0], [-1e300, 0.0, 0.0]], "within"),  # was: a capsule of nan ends and radius
        ([["a", "b", "c"]], "array of numbers"),  # was: numpy's bare ValueError
    ],
)
def test_fit_capsule_refuses_points_it_cannot_fit(points: Any, words: str) -> None:
    from baxter_redundancy.robots.capsules import fit_capsule

    with pytest.raises(InputError, match=words):
        fit_capsule(points)


def test_the_waypoints_rule_in_the_docs_gives_each_entry_its_own_range() -> None:
    # was: "each entry real in [0.0, 1000000.0]" (the time's rule): a waypoint at x = -0.5 m, which the
    # parser accepts, read as not allowed
    from baxter_redundancy.geometry.scene import scene_keys_markdown

    row = next(ln for ln in scene_keys_markdown().splitlines() if ln.startswith("| [[obstacle]].waypoints"))
    assert "t real in [0.0, 1000000.0], x real in [-10.0, 10.0]" in row


def test_report_reads_the_search_of_a_panda(tmp_path: Path) -> None:
    # was: "search.json: 'arm' must be 'left' or 'right', got 'panda'": `report --search` refused every
    # non-Baxter search, though the page draws it from its arm_description
    import json

    from baxter_redundancy.report.folders import read_search_folder

    r = cli("search", "--robot", "panda", "--step", "90", "--out", str(tmp_path / "s"))
    assert r.exit_code == 0, r.output
    s = read_search_folder(tmp_path / "s")
    assert s["arm"] == "panda" and s["arm_description"]["robot"] == "panda"
    bad = {**s, "arm_description": {**s["arm_description"], "robot": "nope", "source": {}}}
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "search.json").write_text(json.dumps(bad))
    with pytest.raises(InputError, match="arm_description"):
        read_search_folder(tmp_path / "bad")


def test_report_reads_the_ik_self_motion_of_a_panda(tmp_path: Path) -> None:
    # was: "manifold.csv: names 0 joints of Baxter's arms": `report --ik` refused every non-Baxter folder
    from baxter_redundancy.report.folders import read_ik_folder

    r = cli("ik", "--robot", "panda", "--all-postures", "--pose", *"0.4 0.1 0.5 1 0 0 0".split(),
            "--out", str(tmp_path / "ik"))  # fmt: skip
    assert r.exit_code == 0, r.output
    comps, arm = read_ik_folder(tmp_path / "ik")
    assert arm.robot == "panda" and comps
    q = comps[0]["q"]
    assert q.shape[1] == 7
    T = arm.fk(q[0])  # the self-motion is of the asked pose
    assert np.allclose(T[:3, 3], [0.4, 0.1, 0.5], atol=1e-6)
