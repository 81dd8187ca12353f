"""Adversarial pass 5: defects found using the merged loop/, robots/, planning/ and the CLI as a user
would, each pinned by the numbers or exit statuses that were wrong."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tests._cli import cli, one_error_line

URDF = Path(__file__).resolve().parent / "data" / "baxter_description" / "baxter.urdf"


def test_track_pose_option_overrides_the_files_q0_deg(tmp_path: Path) -> None:
    """``track -c FILE --pose NAME``: the option overrides the file's start (``options below override
    it``), also a start the file gives as ``q0_deg``; it was refused as 'q0 and q0_deg both given'."""
    cfg = tmp_path / "b.toml"
    cfg.write_text("[run]\nq0_deg = [0, -30, 0, 60, 0, 30, 0]\n[trajectory]\nduration = 0.1\n")
    out = tmp_path / "run"
    r = cli("track", "-c", str(cfg), "--pose", "neutral", "--out", str(out), "--no-figures")
    assert r.exit_code == 0, r.output
    run = json.loads((out / "experiment.json").read_text())["config"]["run"]
    assert run["q0"] == "neutral" and "q0_deg" not in run
    meta = json.loads((out / "run" / "meta.json").read_text())
    import baxter_redundancy as br

    assert np.allclose(meta["q0"], br.baxter.left_arm().pose("neutral"))


def test_track_pose_option_on_a_urdf_config_names_the_unknown_pose(tmp_path: Path) -> None:
    """A ``[robot].urdf`` arm has no named poses; ``--pose zeros`` is refused as an unknown pose, not as
    a conflict with a ``q0_deg`` the user never wrote (the start the config fills in for such an arm)."""
    cfg = tmp_path / "u.toml"
    cfg.write_text(f'[robot]\nurdf = "{URDF.as_posix()}"\nbase = "torso"\ntip = "left_hand"\n')
    line = one_error_line(cli("track", "-c", str(cfg), "--pose", "zeros", "--out", str(tmp_path / "o")))
    assert "unknown pose 'zeros'" in line and "q0_deg" not in line
    assert not (tmp_path / "o").exists()


def test_the_deprecated_baxter_data_star_import_gives_baxters_numbers() -> None:
    """``from baxter_redundancy.robots.baxter_data import *`` (the old module had no ``__all__``, so it
    gave every number): the shim answered names only through ``__getattr__``, so it imported nothing."""
    import warnings

    from baxter_redundancy.robots.baxter import data

    ns: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        exec("from baxter_redundancy.robots.baxter_data import *", ns)
    assert ns["LOWER"] is data.LOWER and ns["COMMAND_TIMEOUT"] == 0.2
    assert ns["LINK_INERTIALS"] is data.LINK_INERTIALS and ns["inertia_box"] is data.inertia_box
    assert "np" not in ns and "annotations" not in ns


def _arm_without_speed_limits() -> object:
    """Baxter's left arm from its URDF with ``velocity="0"`` (no limit) on w0 and w2."""
    import baxter_redundancy as br

    text = URDF.read_text()
    for j in ("left_w0", "left_w2"):
        head = f'<joint name="{j}" type="revolute">'
        i = text.index(head)
        k = text.index('velocity="4.0"', i)
        text = text[:k] + 'velocity="0"' + text[k + len('velocity="4.0"') :]
    return br.Arm.from_urdf(URDF, base_link="torso", tip_link="left_hand", name="arm", text=text)


def test_velocity_mode_backends_refuse_an_arm_without_speed_limits() -> None:
    """An arm whose URDF gives no speed limit (inf) was driven at any commanded speed: SimulatedRobot and
    MujocoRobot accepted 200 rad/s on w0 (the command 'capped' at inf) and MuJoCo's joint reached
    9.9 rad/s in one 10 ms step. The backends now refuse such an arm, as ``track`` already did."""
    import pytest

    from baxter_redundancy.errors import InputError
    from baxter_redundancy.mujoco import MujocoRobot
    from baxter_redundancy.sim import SimulatedRobot

    arm = _arm_without_speed_limits()
    assert np.isinf(arm.velocity_limits).tolist() == [False] * 4 + [True, False, True]
    for backend in (SimulatedRobot, MujocoRobot):
        with pytest.raises(InputError, match=r"no speed limit for left_w0, left_w2"):
            backend(arm)
    # with the limits given, the arm runs and its commands are capped at them
    import baxter_redundancy as br

    capped = br.Arm.from_urdf(
        URDF, "torso", "left_hand", name="arm", text=None, velocity_limits=np.full(7, 1.5)
    )
    robot = SimulatedRobot(capped)
    v = np.zeros(7)
    v[4] = 200.0
    assert robot.command_velocity("arm", v, horizon=1e-6)
    assert robot.commanded_velocity("arm")[4] == 1.5


def _search(volume: float, robot: str | None) -> dict:
    best = {"volume": volume, "w": volume / 5.2}
    s = {
        "cases": 1000,
        "step_deg": 20.0,
        "offsets_deg": [0.0],
        "max": best,
        "min": {"volume": 1e-6, "w": 2e-7},
        "refined_max": best,
        "refined_min": {"volume": 0.0, "w": 0.0},
    }
    if robot is not None:
        s["arm_description"] = {"robot": robot, "name": robot}
    return s


def test_the_thesis_table_compares_only_baxters_search_and_runs() -> None:
    """The report's 'Beside the thesis' table put any arm's search beside Baxter's thesis, with a fixed
    '12% below the thesis' whatever the numbers (a Panda search of W = 0.3: 63% below), and a Panda
    demo's singularity runs under Figure 3.1 with Baxter's line (0.44 m along Y of {B})."""
    import baxter_redundancy as br
    from baxter_redundancy.control import Controller, Manipulability
    from baxter_redundancy.loop import Line, run
    from baxter_redundancy.report import comparison
    from baxter_redundancy.sim import SimulatedRobot

    rows = comparison(_search(0.3, "panda"))
    assert len(rows) == 1 and "panda arm: not compared" in rows[0].ours
    assert not any("12%" in r.reason for r in rows)
    baxter = comparison(_search(0.3, None))
    assert "63% below the thesis" in baxter[1].reason  # 0.3 / 0.8199 - 1 = -63.4%
    assert "12% below the thesis" in comparison(_search(0.7244, None))[1].reason  # the hand's maximum
    panda = br.panda.arm()
    q0 = panda.pose("ready")
    runs = []
    for k1 in (0.0, 2.0):
        ctl = Controller(panda, Manipulability(), k1=k1, dt=0.01)
        res = run(SimulatedRobot(panda), ctl, Line.along(panda, q0, "y", speed=0.05, duration=0.05))
        res.name = f"singularity_k1_{k1:g}"
        runs.append(res)
    assert not any("Figure 3.1" in r.quantity for r in comparison(None, runs))


def test_run_refuses_arguments_of_neither_form_with_an_input_error() -> None:
    """``loop.run`` documents InputError for 'arguments of neither form'; a swapped or missing
    controller or trajectory (``run(robot, trajectory, controller)``, the old form with None) raised
    AttributeError from deep inside instead."""
    import warnings

    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.control import Controller
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.loop import Line, run
    from baxter_redundancy.sim import SimulatedBaxter

    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    ctl = Controller(arm, dt=0.01)
    line = Line.along(arm, q0, "y", speed=0.05, duration=0.05)
    cases = [
        ((line, ctl), "controller must be a Controller, got Line"),
        ((ctl, None), "trajectory must be a Trajectory, got NoneType"),
        (("left", None, line), "controller must be a Controller, got NoneType"),
        (("left", ctl, "line"), "trajectory must be a Trajectory, got str"),
    ]
    for args, msg in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            with pytest.raises(InputError, match=msg):
                run(SimulatedBaxter({"left": q0}), *args)
    res = run(SimulatedBaxter({"left": q0}), ctl, line)  # the right form still runs
    assert res.stats["ok"] and res.stats["steps"] == 5


def test_torque_mode_rejects_what_is_not_real_numbers() -> None:
    """TorqueDrive.command documents 'rejected ... not a number'; strings ('10'), booleans (True -> 1 N m)
    and complex values (10+5j -> 10 N m, a ComplexWarning) reached the physics as torques."""
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    for bad, word in ((["10"] * 7, "numeric"), ([True] * 7, "numeric"), (np.full(7, 10 + 5j), "real")):
        assert drive.command("left", bad) is False
        assert not drive.active("left") and drive.torque("left").tolist() == [0.0] * 7
        e = robot.events[-1]
        assert e.kind == "rejected" and e.arm == "left" and f"torque command must be {word}" in e.detail
    assert drive.command("left", np.full(7, 10.0)) and drive.torque("left").tolist() == [10.0] * 7
    assert drive.command("left", ["1"] * 7) is False and not drive.active("left")  # leaves torque mode


def test_avoidance_clearance_all_of_a_one_arm_robot_has_no_baxter_arm_in_it() -> None:
    """experiments.avoidance.clearance_all (the benchmark's hit_anything / success_all) put Baxter's left
    arm, at its thesis start, beside a Panda as 'the other arm': on 85 of 200 random Panda postures of
    scene 0 (seed 1) it differed from the Panda's own model (spheres, body, own links)."""
    import baxter_redundancy as br
    from baxter_redundancy.experiments import avoidance as A
    from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere

    panda = br.panda.arm()
    scene = A.generate_scene(0, 1, arm=panda)
    obstacles = [
        Obstacle(f"s{j}", Sphere(c, float(r)))
        for j, (c, r) in enumerate(zip(scene.centers, scene.radii, strict=True))
    ]
    own = ProximityModel(panda, Scene(obstacles), influence=10.0)
    Q = np.random.default_rng(0).uniform(panda.lower, panda.upper, (200, 7))
    expected = np.array([own.compute(q, 0.0).d.min(initial=np.inf) for q in Q])
    np.testing.assert_array_equal(A.clearance_all(panda, Q, scene), expected)


def test_check_command_refuses_a_look_ahead_that_is_not_positive() -> None:
    """velocity_mode.check_command (the ROS adapter's check, public) took any horizon: with NaN, 0 or
    -0.01 s a command carrying left_s0 from 1e-4 rad below its limit past it (1 rad/s) was accepted."""
    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.robots.velocity_mode import check_command

    a = br.baxter.left_arm()
    q = a.upper - 1e-4
    args = (a.lower, a.upper, a.velocity_limits, a.joint_names)
    c = check_command(q, np.full(7, 1.0), 0.01, *args)
    assert not c.accepted and c.joint == 0 and c.command.tolist() == [0.0] * 7
    for h in (float("nan"), 0.0, -0.01, float("inf"), "0.01"):
        with pytest.raises(InputError, match="horizon"):
            check_command(q, np.full(7, 1.0), h, *args)


def test_demo_no_figures_does_not_list_a_figures_folder(tmp_path: Path) -> None:
    """``demo --no-figures`` printed 'run folder: ... (summary.json, <run>/timeseries.csv, figures/)' though
    it writes no figures/ folder."""
    out = tmp_path / "d"
    r = cli("demo", "--robot", "xarm7", "--quick", "--no-figures", "--out", str(out))
    assert r.exit_code == 0, r.output
    text = "".join(r.output.split())  # the console wraps long lines
    line = text[text.index("runfolder:") :].partition(")")[0]
    assert "timeseries.csv" in line and "figures/" not in line and not (out / "figures").exists()
    assert (out / "summary.json").is_file()


def test_a_second_posture_of_the_wrong_length_is_refused_when_the_controller_is_made() -> None:
    """``Posture(7 angles) + Posture(6 angles)``: the compiled posture's length was checked, the second
    one (evaluated in Python) not, and every resolver's first step raised numpy's ValueError
    ('operands could not be broadcast together with shapes (7,) (6,)')."""
    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.control import Controller, Posture
    from baxter_redundancy.errors import ConfigError

    arm = br.baxter.left_arm()
    for resolver in ("closed_form", "qp", "mk"):
        with pytest.raises(ConfigError, match=r"theta_r must have 7 joint angles, got shape \(6,\)"):
            Controller(arm, Posture(np.zeros(7)) + Posture(np.ones(6)), k1=1.0, dt=0.01, resolver=resolver)
    ok = Controller(arm, Posture(np.zeros(7)) + 0.5 * Posture(np.ones(7)), k1=1.0, dt=0.01)
    assert len(ok.objective.parts) == 2


def test_time_map_and_paused_refuse_malformed_input_with_an_input_error() -> None:
    """planning.retiming: TimeMap([(1, 2)]) raised numpy's reshape ValueError, TimeMap('x') a float
    ValueError, TimeMap([('1', '2', '3')]) took the strings as numbers, and Paused(path, 'x') raised
    AttributeError; each is now the package's InputError."""
    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.loop import Line
    from baxter_redundancy.planning.retiming import Paused, TimeMap

    for bad in ([(1.0, 2.0)], "x", [("1", "2", "3")], 5, [(0.5, 0.1, 0.2j)]):
        with pytest.raises(InputError, match="triples of numbers"):
            TimeMap(bad)  # type: ignore[arg-type]
    arm = br.baxter.left_arm()
    line = Line.along(arm, arm.pose("thesis_start"), "y", speed=0.05, duration=1.0)
    with pytest.raises(InputError, match="time_map must be a TimeMap, got str"):
        Paused(line, "x")  # type: ignore[arg-type]
    paused = Paused(line, TimeMap([(0.5, 0.1, 0.2)]))
    assert paused.duration == pytest.approx(1.3) and len(TimeMap([])) == 0


def test_run_keeps_the_earlier_signatures_keyword_form() -> None:
    """The earlier ``run(robot, arm_name, controller, trajectory)`` could be called with keywords
    (``run(robot, arm_name='left', controller=..., trajectory=...)``); the new signature raised
    TypeError ('unexpected keyword argument arm_name'). It works again and warns."""
    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.control import Controller
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.loop import Line, run
    from baxter_redundancy.sim import SimulatedBaxter

    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    ctl = Controller(arm, dt=0.01)
    line = Line.along(arm, q0, "y", speed=0.05, duration=0.05)
    with pytest.warns(DeprecationWarning, match="arm_name"):
        res = run(SimulatedBaxter({"left": q0}), arm_name="left", controller=ctl, trajectory=line)
    new = run(SimulatedBaxter({"left": q0}), ctl, line)
    assert res.stats["steps"] == new.stats["steps"] == 5
    np.testing.assert_array_equal(res.q, new.q)
    with pytest.warns(DeprecationWarning), pytest.raises(InputError, match="not both"):
        run(SimulatedBaxter({"left": q0}), ctl, line, arm="left", arm_name="left")


def test_the_ros_adapter_refuses_a_model_without_speed_limits() -> None:
    """BaxterROS caps each command at its models' speed limits before publishing it; a model without
    them (a URDF with no <limit velocity>: inf) let any speed be published. It is refused, as the
    simulated backends refuse it."""
    import pytest

    import baxter_redundancy as br
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.ros import BaxterROS, DryRunTransport, SimNodeCore
    from baxter_redundancy.sim import SimulatedBaxter

    def transport() -> DryRunTransport:
        return DryRunTransport(SimNodeCore(SimulatedBaxter()))

    with pytest.raises(InputError, match=r"arm 'left' has no speed limit for left_w0, left_w2"):
        BaxterROS(transport(), {"left": _arm_without_speed_limits()})
    with pytest.raises(InputError, match=r"arms\['left'\] must be an Arm, got str"):
        BaxterROS(transport(), {"left": "left"})  # type: ignore[dict-item]
    robot = BaxterROS(transport(), {"left": br.baxter.left_arm()})
    assert robot.model("left").velocity_limits.tolist() == [2.0] * 4 + [4.0] * 3


def test_body_shape_refuses_what_is_not_numbers_with_an_input_error() -> None:
    """robots.description.BodyShape (a robot's body as data) raised ValueError / TypeError from float()
    for a centre or size that is not numbers ('abc', None, a bare 5), and took strings of digits."""
    import pytest

    from baxter_redundancy.errors import InputError
    from baxter_redundancy.robots.description import BodyShape

    for center, size in (("abc", (1, 1, 1)), ((0, 0, 0), 5), ((0, 0, 0), ("a", 1, 1)), (None, (1, 1, 1))):
        with pytest.raises(InputError, match="body shape 'b': a centre of 3 and 3 size number"):
            BodyShape("b", "box", center, size)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="a centre of 3 and 1 size"):
        BodyShape("s", "sphere", ("0", "0", "0"), (0.1,))  # type: ignore[arg-type]
    b = BodyShape("s", "sphere", (0, 0, 1), (0.1,))
    assert b.center == (0.0, 0.0, 1.0) and b.size == (0.1,)


def test_a_non_baxter_search_json_quotes_no_thesis_estimate(tmp_path: Path) -> None:
    """``search --robot panda`` wrote ``thesis_cases_estimate: 410572800`` (the thesis's figure for
    Baxter's 20-degree grid) into the Panda's search.json, though the command prints it for Baxter only."""
    out = tmp_path / "s"
    r = cli("search", "--robot", "panda", "--step", "60", "--no-refine", "--no-figures", "--out", str(out))
    assert r.exit_code == 0, r.output
    d = json.loads((out / "search.json").read_text())
    assert "thesis_cases_estimate" not in d and d["arm"] == "panda" and d["cases"] == 324_936
    assert d["arm_description"]["robot"] == "panda"


def test_a_urdf_arms_description_rebuilds_from_another_folder_and_from_xacro(
    tmp_path: Path, monkeypatch: object
) -> None:
    """An arm read from a relative URDF path recorded that relative path (``track --urdf cfgs/a.urdf``:
    the report run from another folder failed 'cannot read URDF cfgs/a.urdf'), and an arm read from a
    .xacro file recorded no path at all ('names no URDF file to rebuild it from')."""
    import shutil

    import baxter_redundancy as br
    from baxter_redundancy.robots import from_description

    (tmp_path / "cfgs").mkdir()
    (tmp_path / "elsewhere").mkdir()
    shutil.copy(URDF, tmp_path / "cfgs" / "a.urdf")
    shutil.copy(URDF, tmp_path / "cfgs" / "a.xacro")  # a URDF is a xacro file without macros
    monkeypatch.chdir(tmp_path)  # type: ignore[attr-defined]
    arms = [br.Arm.from_urdf(f"cfgs/a.{ext}", "torso", "left_hand", name="arm") for ext in ("urdf", "xacro")]
    monkeypatch.chdir(tmp_path / "elsewhere")  # type: ignore[attr-defined]
    for arm, ext in zip(arms, ("urdf", "xacro"), strict=True):
        assert arm.source["path"] == str((tmp_path / "cfgs" / f"a.{ext}").resolve())
        again = from_description(arm.describe())
        np.testing.assert_array_equal(again.chain.table, arm.chain.table)
        assert again.joint_names == arm.joint_names and again.n == 7


def test_search_no_figures_leaves_no_earlier_runs_figures_beside_its_json(tmp_path: Path) -> None:
    """A search folder is updated in place: ``search --step 60`` then ``search --step 50 --no-figures``
    into it left the 60-degree run's histogram.png, joint_maps.png and postures.png beside the
    50-degree search.json."""
    out = tmp_path / "s"
    args = ("search", "--robot", "panda", "--no-refine", "--out", str(out))
    assert cli(*args, "--step", "60").exit_code == 0
    assert {p.name for p in out.glob("*.png")} == {"histogram.png", "joint_maps.png", "postures.png"}
    r = cli(*args, "--step", "50", "--no-figures")
    assert r.exit_code == 0, r.output
    assert json.loads((out / "search.json").read_text())["step_deg"] == 50.0
    assert list(out.glob("*.png")) == []


def test_same_trajectory_of_an_arm_without_speed_limits_runs_without_a_robot() -> None:
    """``ik --all-postures`` draws trajectory.png with run_same_trajectory, which drove a SimulatedBaxter;
    once the backends refuse an arm without speed limits, 'auto' takes the lstsq loop for such an arm
    (the command stays exit 0 and writes its four files)."""
    from baxter_redundancy.experiments.selfmotion import run_same_trajectory
    from baxter_redundancy.robots.velocity_mode import start_pose

    arm = _arm_without_speed_limits()
    runs = run_same_trajectory(arm, [start_pose(arm)], duration=0.5)  # type: ignore[arg-type]
    assert len(runs) == 1 and runs[0].controller.startswith("resolved-rate lstsq loop")
    assert runs[0].position_error.max() < 1e-3
