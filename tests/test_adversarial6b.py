"""Adversarial pass 6b (safety and robustness: the command check, the disk, bad input): each test failed
before its fix."""

from __future__ import annotations

import numpy as np
import pytest

from baxter_redundancy.errors import InputError


def test_a_torque_command_ends_at_its_timeout_within_a_long_step() -> None:
    """``TorqueDrive.step(0.15)`` twice after one 2 N m command on s0 (timeout 0.2 s): the timeout was
    applied only at the start of each step, so the torque ran on until t = 0.3 s (the second step ran
    whole at 2 N m) and the ``timeout`` event said 0.3 s. It ends at 0.2 s."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    tau = np.zeros(7)
    tau[0] = 2.0
    assert drive.command("left", tau)
    drive.step(0.15)
    assert drive.active("left")
    drive.step(0.15)
    assert not drive.active("left")
    assert float(drive.torque("left")[0]) == 0.0
    (t_out,) = [e.t for e in robot.events if e.kind == "timeout" and e.t < 0.3]
    assert t_out == pytest.approx(0.2, abs=1.5e-3)


@pytest.mark.parametrize("dt", [float("nan"), float("inf"), "0.01", None])
def test_torque_drive_step_refuses_a_dt_that_is_not_seconds(dt: object) -> None:
    """``TorqueDrive.step(nan)`` raised ValueError ('cannot convert float NaN to integer'), inf an
    OverflowError, a string a TypeError: each is the package's InputError naming dt."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    drive = TorqueDrive(MujocoBaxter())
    drive.command("left", np.zeros(7))
    with pytest.raises(InputError, match="dt"):
        drive.step(dt)  # type: ignore[arg-type]


BIG = 10**400  # a Python (and TOML) integer beyond a float's range


def test_a_command_or_time_too_large_for_a_float_is_an_input_error() -> None:
    """``command_velocity('left', [10**400, 0, ...])``, ``step(10**400)``, ``arm.fk([10**400, ...])``
    raised OverflowError ('int too large to convert to float') from the real-number check, which
    documents InputError for what is not real numbers."""
    import baxter_redundancy as br
    from baxter_redundancy.sim import SimulatedBaxter

    robot = SimulatedBaxter()
    with pytest.raises(InputError, match="qdot holds a number too large for a float"):
        robot.command_velocity("left", [BIG, 0, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="dt"):
        robot.step(BIG)
    with pytest.raises(InputError, match="too large for a float"):
        br.baxter.left_arm().fk([BIG, 0, 0, 0, 0, 0, 0])
    assert robot.events == []  # nothing was taken as a command


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (("dt = 0.01", f"dt = {BIG}"), r"\[run\].dt must be in \[1e-06, 0.2\), got an integer of 401 digits"),
        (("k1 = 1.0", f"k1 = {BIG}"), r"\[controller\].k1 must be in"),
        (("k1 = 1.0", f"k1 = 1.0\ngain_bound = [0.5, {BIG}]"), r"gain_bound entry 1 \(qdot_h\) must be in"),
        (
            ("[controller]", f"[obstacle]\ncenter = [{BIG}, 0, 0]\n[controller]"),
            r"\[obstacle\].center entry 0",
        ),
    ],
)
def test_an_integer_too_large_for_a_float_in_a_toml_file_is_a_config_error(tmp_path, edit, key) -> None:
    """``dt = 1000...0`` (401 digits: TOML integers have no bound) in an experiment file: the range
    check called float() on it, OverflowError, a traceback and exit status 1. Now the one line naming the
    key, status 2, nothing written."""
    import re

    from tests._cli import cli, one_error_line

    text = "[run]\ndt = 0.01\n[trajectory]\nduration = 0.1\n[controller]\nk1 = 1.0\n".replace(*edit)
    cfg = tmp_path / "big.toml"
    cfg.write_text(text, encoding="utf-8")
    line = one_error_line(cli("track", "-c", str(cfg), "--out", str(tmp_path / "out"), "--no-figures"))
    assert re.search(key, line), line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("[run]\ndt = " + "1" * 5000 + "\n", "Exceeds the limit (4300 digits)"),
        ("[run]\nx = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deep"),
    ],
)
def test_a_toml_file_python_cannot_parse_is_a_config_error(tmp_path, text, what) -> None:
    """An experiment (or scene) file with a 5000-digit integer made tomllib raise ValueError, one with
    arrays nested 5000 deep RecursionError: neither is TOMLDecodeError, so both were tracebacks (exit 1).
    Now one line naming the file, status 2 (``Scene.from_toml``: ConfigError)."""
    from tests._cli import cli, one_error_line

    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.geometry.scene import Scene

    cfg = tmp_path / "bad.toml"
    cfg.write_text(text, encoding="utf-8")
    line = one_error_line(cli("track", "-c", str(cfg), "--out", str(tmp_path / "out")))
    assert "bad.toml: not a usable TOML file" in line and what in line
    with pytest.raises(ConfigError, match="not a usable TOML file"):
        Scene.from_toml(cfg)


def test_a_controller_of_another_arm_is_refused_before_it_commands_the_robot() -> None:
    """``run(SimulatedBaxter(), Controller(left_arm), line, arm="right")``: the right arm was driven with
    the left arm's kinematics; from the mirrored start the left model saw a 1.2 m error and the right
    hand lunged 1.1 m in one second at the speed caps. A controller whose model's joints are not the
    robot's arm's is refused before any command (the tool frame may differ)."""
    import baxter_redundancy as br
    from baxter_redundancy.control import Controller
    from baxter_redundancy.loop import ArmPlan, Line, run, run_arms
    from baxter_redundancy.sim import SimulatedBaxter

    left = br.baxter.left_arm()
    q0 = left.pose("thesis_start")
    robot = SimulatedBaxter()
    q_right = np.array(robot.positions("right"))
    line = Line.along(left, q0, axis="y", frame="body", speed=0.1, duration=1.0)
    ctl = Controller(left, k1=0.0, dt=0.01)
    with pytest.raises(InputError, match="not the robot's arm 'right'"):
        run(robot, ctl, line, arm="right")
    with pytest.raises(InputError, match="not the robot's arm 'right'"):
        run_arms(robot, [ArmPlan("right", ctl, line)])
    assert robot.events == [] and np.array_equal(robot.positions("right"), q_right)
    # the same arm with another tool frame is the robot's arm
    gripper = br.baxter.left_arm(tool="gripper")
    robot = SimulatedBaxter({"left": q0})
    line = Line.along(gripper, q0, axis="y", frame="body", speed=0.1, duration=0.2)
    assert run(robot, Controller(gripper, k1=0.0, dt=0.01), line).stats["ok"]


@pytest.mark.parametrize("model", ["right", "panda"])
def test_the_ros_adapter_refuses_a_model_that_is_not_the_limbs_arm(model: str) -> None:
    """``BaxterROS(transport, arms={"left": <the right arm's model>})`` started: it read the right arm's
    joint states as the left arm's, published commands naming right_s0.. on the left limb's topic (the
    limb ignores them) and answered True, 'accepted'; a Panda's model ended in 'no /robot/joint_states
    within 5 s', as if the robot were not running. Both are refused at once, naming the joints."""
    import baxter_redundancy as br
    from baxter_redundancy.ros import BaxterROS
    from baxter_redundancy.ros.node import SimNodeCore
    from baxter_redundancy.ros.transport import DryRunTransport
    from baxter_redundancy.sim import SimulatedBaxter

    arm = br.baxter.arm("right") if model == "right" else br.panda.arm()
    tr = DryRunTransport(SimNodeCore(SimulatedBaxter()))
    with pytest.raises(InputError, match=r"not Baxter's left arm's \(left_s0, "):
        BaxterROS(tr, arms={"left": arm})
    assert tr.sent == []  # nothing was published
    with BaxterROS(tr, arms={"left": br.baxter.left_arm(tool="gripper")}, wait=0.5) as robot:
        assert robot.command_velocity("left", np.zeros(7))  # the left arm with another tool is the left arm


def test_every_kernel_module_that_compiles_in_another_modules_kernels_drops_its_stale_cache() -> None:
    """numba keys a cached kernel on its own file only: mujoco/_kernels.py compiles in the shared command
    check (robots/_command_kernels.py) and did not call ``_numba_cache.drop_stale``, so after a change
    of the check a source checkout's MuJoCo fast path kept running the old one (measured: the NaN-angle
    rule below was taken by SimulatedBaxter and not by MujocoBaxter until its cache was dropped);
    control/resolvers/_linalg.py compiles in kinematics' gram_lower the same way. Every module with
    compiled kernels that imports another module's kernels drops its stale cache at import."""
    import ast
    from pathlib import Path

    import baxter_redundancy

    root = Path(baxter_redundancy.__file__).parent
    missing = []
    for p in sorted(root.rglob("*.py")):
        src = p.read_text(encoding="utf-8")
        if "@njit" not in src:
            continue
        deps = []
        for node in ast.walk(ast.parse(src)):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("baxter_redundancy")
            ):
                for m in [f"{node.module}.{a.name}" for a in node.names] + [node.module]:
                    f = root.parent / (m.replace(".", "/") + ".py")
                    if f.exists() and f != p and "@njit" in f.read_text(encoding="utf-8"):
                        deps.append(m)
                        break
        if deps and "drop_stale(" not in src:
            missing.append(f"{p.relative_to(root)} ({', '.join(deps)})")
    assert missing == []


def test_no_command_is_taken_at_a_joint_angle_that_is_not_finite() -> None:
    """The limit look-ahead compared ``q + v h`` with the limits; at a NaN angle both comparisons are
    False, so ``check_command`` (the ROS adapter's check), SimulatedBaxter and MuJoCo's fast path took
    any command there (0.1 rad/s on s0: accepted). A NaN angle (or limit) now rejects every command."""
    pytest.importorskip("mujoco")
    import baxter_redundancy as br
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.robots.velocity_mode import check_command
    from baxter_redundancy.sim import SimulatedBaxter

    arm = br.baxter.left_arm()
    q = np.array(arm.pose("neutral"))
    v = np.zeros(7)
    v[0] = 0.1
    q_nan = q.copy()
    q_nan[0] = np.nan
    c = check_command(q_nan, v, 0.01, arm.lower, arm.upper, arm.velocity_limits, arm.joint_names)
    assert (c.accepted, c.joint, float(np.abs(c.command).max())) == (False, 0, 0.0)
    assert "left_s0" in c.reason and "not finite" in c.reason
    lower = np.array(arm.lower)
    lower[3] = np.nan
    assert not check_command(q, v, 0.01, lower, arm.upper, arm.velocity_limits).accepted
    assert check_command(q, v, 0.01, arm.lower, arm.upper, arm.velocity_limits).accepted
    for make in (SimulatedBaxter, MujocoBaxter):
        robot = make()
        assert robot.command_velocity("left", v)
        robot.step(0.01)  # in velocity mode: MuJoCo's compiled fast path takes the next command
        if make is MujocoBaxter:
            robot.mj_data.qpos[robot.mj_model.joint("left_s0").qposadr[0]] = np.nan
        else:
            robot._arms["left"].q[0] = np.nan
        assert not robot.command_velocity("left", v)
        assert float(np.abs(robot.commanded_velocity("left")).max()) == 0.0
        assert robot.events[-1].kind == "rejected" and robot.events[-1].joint == 0


@pytest.mark.parametrize(
    "case",
    ["one speed for all", "limits of one joint", "angles as a column"],
)
def test_check_command_refuses_limits_or_angles_that_are_not_one_per_joint(case: str) -> None:
    """``check_command(q, v, h, lower, upper, 0.5)`` (one speed for every joint) read the speed caps
    past the end of a 1-element array: w2's 4 rad/s became 1.8e-321 rad/s ('saturated' at w2, accepted);
    limits of one joint passed w2 at 4 rad/s unchecked (accepted); angles as a (7, 1) column raised
    numba's TypingError. Each is an InputError naming the argument."""
    import baxter_redundancy as br
    from baxter_redundancy.robots.velocity_mode import check_command

    arm = br.baxter.left_arm()
    q = np.array(arm.pose("neutral"))
    v = np.zeros(7)
    v[6] = 4.0
    lo, hi, vmax = np.array(arm.lower), np.array(arm.upper), np.array(arm.velocity_limits)
    args = {
        "one speed for all": ((q, v, 0.01, lo, hi, 0.5), "velocity_limits must have q's shape"),
        "limits of one joint": ((q, v, 0.01, lo[:1], hi[:1], vmax[:1]), "lower must have q's shape"),
        "angles as a column": ((q[:, None], v[:, None], 0.01, lo, hi, vmax), r"q must be the joint angles"),
    }[case]
    with pytest.raises(InputError, match=args[1]):
        check_command(*args[0])


def test_a_video_path_that_cannot_be_written_is_refused_before_the_run(tmp_path) -> None:
    """``MujocoBaxter(video=<a folder>)`` ran the whole run and then raised IsADirectoryError when the
    finished video was renamed onto the folder, leaving its 5 kB temporary ``.<name>.tmp-PID-RANDOM``
    beside it; a video in a folder that does not exist ended at the first frame in a raw 'Broken pipe'
    OSError with ffmpeg's log. Both are InputErrors when the robot is made; a place that changes during
    the run still leaves no temporary."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter

    (tmp_path / "folder").mkdir()
    with pytest.raises(InputError, match="is a folder"):
        MujocoBaxter(video=tmp_path / "folder")
    with pytest.raises(InputError, match="does not exist"):
        MujocoBaxter(video=tmp_path / "missing" / "run.mp4")
    robot = MujocoBaxter(video=tmp_path / "run.mp4", video_fps=20)
    for _ in range(10):
        robot.step(0.01)
    (tmp_path / "run.mp4").mkdir()  # the place changed while the run computed
    with pytest.raises(OSError):
        robot.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "run.mp4"]
    assert list((tmp_path / "run.mp4").iterdir()) == []


@pytest.mark.parametrize(
    ("spheres", "what"),
    [
        (["x"], r"spheres\[0\] must be a Sphere or \(center, radius"),
        ([5], r"spheres\[0\] must be a Sphere"),
        ([(("a", "b", "c"), 0.1)], r"spheres\[0\].center must be 3 finite numbers"),
        ([((BIG, 0.5, 0.5), 0.1)], r"spheres\[0\].center must be 3 finite numbers"),
        ([((0.5, 0.5, 0.5), BIG)], r"spheres\[0\].radius holds a number too large"),
        ([((0.5, 0.5, 0.5), 0.1, (1, "a", 0))], r"spheres\[0\].velocity must be 3 finite numbers"),
    ],
)
def test_mujoco_obstacles_that_are_not_numbers_are_input_errors(spheres, what) -> None:
    """``MujocoBaxter(spheres=...)``: a sphere that is not a (center, radius) pair raised TypeError from
    Sphere(*s) ('missing 1 required positional argument'), a centre of strings numpy's ValueError, an
    integer beyond a float's range OverflowError (from np.asarray or math.isfinite); each is the
    InputError the constructor documents for bad obstacles (and ``Servo(omega=10**400)`` too)."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.model import Servo

    with pytest.raises(InputError, match=what):
        MujocoBaxter(spheres=spheres)
    with pytest.raises(InputError, match=r"Servo\.omega must be a finite number > 0"):
        Servo(omega=BIG)


def test_a_velocity_command_on_an_arm_in_torque_mode_is_executed() -> None:
    """With a TorqueDrive, ``robot.command_velocity("left", 0.5 rad/s on s0)`` on the arm in torque mode
    answered True ('accepted') for 0.1 s while the arm's servos stayed off: s0 moved 1e-17 rad (0.05
    expected) and torque mode went on. A velocity command now ends torque mode (as on the robot and the
    sim node) and runs."""
    pytest.importorskip("mujoco")
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.mujoco.torque import TorqueDrive

    robot = MujocoBaxter()
    drive = TorqueDrive(robot)
    q0 = np.array(robot.positions("left"))
    assert drive.command("left", np.zeros(7))
    v = np.zeros(7)
    v[0] = 0.5
    for _ in range(10):
        assert robot.command_velocity("left", v)
        drive.step(0.01)
    assert not drive.active("left")
    assert float(robot.positions("left")[0] - q0[0]) == pytest.approx(0.05, abs=0.01)


def test_a_run_folders_json_nested_too_deep_is_a_one_line_error(tmp_path) -> None:
    """A run folder's meta.json of arrays nested 100000 deep: json.loads raised RecursionError, which the
    reader (report --demo, read_demo_folder) did not catch, so ``report`` was a traceback (exit 1). It is
    now the reader's InputError naming the file, status 2."""
    from tests._cli import cli, one_error_line

    from baxter_redundancy.report.folders import read_demo_folder

    d = tmp_path / "runs"
    r = cli("track", "--out", str(d), "--duration", "0.2", "--no-figures")
    assert r.exit_code == 0, r.output
    (d / "run" / "meta.json").write_text("[" * 100_000 + "]" * 100_000, encoding="utf-8")
    with pytest.raises(InputError, match=r"meta\.json: is not JSON this program writes \(values nested"):
        read_demo_folder(d)
    line = one_error_line(cli("report", "--out", str(tmp_path / "rep"), "--demo", str(d), "--search", str(d)))
    assert "meta.json: is not JSON this program writes" in line
    assert not (tmp_path / "rep").exists()


def test_the_sim_nodes_gripper_ignores_json_arguments_it_cannot_use() -> None:
    """The simulated electric gripper's EndEffectorCommand ``args`` (any string from the network):
    arrays nested 100000 deep raised RecursionError from json.loads, and ``{"position": <400 digits>}``
    OverflowError from math.isfinite, in the sim node's callback; both are arguments it ignores, as it
    ignores any other JSON it cannot use."""
    from baxter_redundancy.ros.emulation import ElectricGripper

    g = ElectricGripper()
    g.command("calibrate", "")
    g.step(1.0)
    g.command("go", '{"position": 20}', "sdk", 1)
    assert g.target == 20.0
    g.command("go", "[" * 100_000 + "]" * 100_000, "sdk", 2)
    g.command("go", '{"position": 1' + "0" * 400 + "}", "sdk", 3)
    g.command("configure", '{"velocity": 1' + "0" * 400 + "}", "sdk", 4)
    assert (g.target, g.parameters["velocity"]) == (20.0, 50.0)


def test_the_ros_adapters_move_to_and_model_refuse_an_unknown_arm_or_a_stopped_adapter() -> None:
    """``BaxterROS.move_to("middle", q)`` and ``model("middle")`` raised KeyError, and ``move_to`` before
    ``start()`` KeyError 'left' (from its speed-ratio publisher); they are InputErrors, as
    ``command_velocity`` and ``joint_state`` already said."""
    from baxter_redundancy.ros import BaxterROS
    from baxter_redundancy.ros.node import SimNodeCore
    from baxter_redundancy.ros.transport import DryRunTransport
    from baxter_redundancy.sim import SimulatedBaxter

    tr = DryRunTransport(SimNodeCore(SimulatedBaxter()))
    robot = BaxterROS(tr)
    with pytest.raises(InputError, match="not started"):
        robot.move_to("left", np.zeros(7))
    assert tr.sent == []
    with robot:
        with pytest.raises(InputError, match="unknown arm 'middle'"):
            robot.model("middle")
        with pytest.raises(InputError, match="unknown arm 'middle'"):
            robot.move_to("middle", np.zeros(7))


def test_the_simulated_backends_refuse_arms_or_arm_names_of_the_wrong_type() -> None:
    """``SimulatedRobot([arm])`` (a list of Arms) and ``SimulatedRobot(None)`` raised TypeError from
    dict(); ``command_velocity(["left"], ...)`` 'unhashable type: list' (SimulatedBaxter, MujocoBaxter):
    each is the InputError the constructors and commands document for an unknown arm."""
    pytest.importorskip("mujoco")
    import baxter_redundancy as br
    from baxter_redundancy.mujoco import MujocoBaxter
    from baxter_redundancy.sim import SimulatedBaxter, SimulatedRobot

    for arms in ([br.baxter.left_arm()], None):
        with pytest.raises(InputError, match="arms must be an Arm or a non-empty mapping"):
            SimulatedRobot(arms)  # type: ignore[arg-type]
    for robot in (SimulatedBaxter(), MujocoBaxter()):
        with pytest.raises(InputError, match=r"unknown arm \['left'\]"):
            robot.command_velocity(["left"], np.zeros(7))  # type: ignore[arg-type]
        assert robot.events == []
