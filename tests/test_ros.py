"""The ROS backend against a real ROS 1 master (Debian's roscore) started on a free port of 127.0.0.1.

Skipped only when Debian's ROS packages are absent (.ci/run installs them). The roscore and the sim
nodes are started and ended here; no other master is touched (ROS_MASTER_URI points at ours).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.experiments import thesis
from baxter_redundancy.experiments.runner import run_config
from baxter_redundancy.ros import msgs
from baxter_redundancy.ros._debian import DEBIAN_PACKAGES, missing

REASON = missing() or (None if shutil.which("roscore") else "roscore not found (Debian package ros-core)")
pytestmark = [
    pytest.mark.skipif(
        REASON is not None, reason=f"ROS 1 absent: {REASON}; install {' '.join(DEBIAN_PACKAGES)}"
    ),
    pytest.mark.integration,
]
SRC = str(Path(br.__file__).resolve().parents[1])


def test_joint_command_md5_is_the_robots() -> None:
    cls = msgs.baxter_msg("JointCommand")
    assert cls._md5sum == "19bfec8434dd568ab3c633d187c36f2e"
    assert cls._type == "baxter_core_msgs/JointCommand"
    assert msgs.md5_of_definition(msgs.msg_text("JointCommand")) == cls._md5sum  # independent of genpy
    assert msgs.baxter_msg("AssemblyState")._md5sum == msgs.md5_of_definition(msgs.msg_text("AssemblyState"))
    # (that the files are Rethink's verbatim is test_ros_offline.py's optional cross-check)


def test_debian_folder_cannot_shadow_the_environment() -> None:
    import numpy  # noqa: F401
    import rospy
    import yaml

    assert "dist-packages" in rospy.__file__
    assert "dist-packages" not in np.__file__  # Debian has no numpy here, but would never win
    if "site-packages" in (getattr(yaml, "__file__", "") or ""):
        assert "dist-packages" not in yaml.__file__


def _node(env: dict, *args: str) -> subprocess.Popen:
    e = {**env, "PYTHONPATH": SRC + os.pathsep + env.get("PYTHONPATH", "")}
    return subprocess.Popen(
        [sys.executable, "-m", "baxter_redundancy.cli", "sim-node", *args],
        env=e,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def _end(p: subprocess.Popen) -> str:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
    return p.stdout.read() if p.stdout else ""


def _communicate(p: subprocess.Popen, timeout: float = 300.0) -> str:
    """Its output once it ends (``timeout`` s is a hang guard), the process ended in any case."""
    try:
        return p.communicate(timeout=timeout)[0]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.fixture()
def node(master):
    uri, env = master
    procs: list[subprocess.Popen] = []

    def start(*args: str) -> subprocess.Popen:
        p = _node(env, "--ros-master-uri", uri, *args)
        procs.append(p)
        _wait_for_joint_states()  # the node's start-up (imports, registration) on a loaded machine
        assert p.poll() is None, _end(p)  # these joint states are its own (it refuses a second robot)
        return p

    yield start
    for p in procs:
        _end(p)


def _wait_for_joint_states(timeout: float = 60.0) -> None:
    from baxter_redundancy.ros import RospyTransport

    got = threading.Event()
    tr = RospyTransport()
    tr.subscribe(msgs.JOINT_STATES, msgs.TYPES["joint_states"], lambda m: got.set())
    try:
        assert got.wait(timeout), f"the sim node published no joint states within {timeout:g} s"
    finally:
        tr.close()


class Wire:
    """A subscriber on the joint-command topic: what actually went on the wire."""

    def __init__(self, side: str = "left") -> None:
        from baxter_redundancy.ros import RospyTransport

        self.msgs: list[tuple[float, dict]] = []
        self.tr = RospyTransport()
        self.tr.subscribe(msgs.joint_command_topic(side), msgs.TYPES["command"], self._cb)

    def _cb(self, m: dict) -> None:
        self.msgs.append((time.monotonic(), m))


def _robot(**kw):
    from baxter_redundancy.ros import BaxterROS, RospyTransport

    return BaxterROS(RospyTransport(), arms=("left",), wait=30.0, **kw)


def _stamp(m: dict) -> float:
    """A message's header stamp (s of the wall clock: the node's time of publication)."""
    st = m["header"]["stamp"]
    return st["secs"] + 1e-9 * st["nsecs"]


def _wait(cond, timeout: float, what: str) -> None:
    """Wait until ``cond()`` (``timeout`` s is a hang guard, not a bound of the test)."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"not within {timeout:g} s: {what}"
        time.sleep(0.02)


ATTEMPTS = 3  # a real-time test whose host starved the part under test tries again, saying why


def _retry(reason: str, attempt: int) -> None:
    """Log why an attempt of a real-time test says nothing (a host that did not keep real time)."""
    if attempt + 1 >= ATTEMPTS:
        pytest.fail(f"the host did not keep real time in {ATTEMPTS} attempts: {reason}")
    warnings.warn(f"attempt {attempt + 1} of {ATTEMPTS} retried: {reason}", stacklevel=2)


@pytest.mark.parametrize("i", [0, 1, 2])  # k1 = 0, 20, 100
def test_thesis_singularity_over_ros_matches_in_process(node, i: int) -> None:
    from baxter_redundancy.ros import RobotStoppedError

    cfg = thesis.singularity_avoidance(quick=True)[i]
    ref = run_config(cfg)
    # (the stale-state bound is raised here: this test is about the path, test_killing_... about staleness)
    opts = {"master_uri": os.environ["ROS_MASTER_URI"], "stale_after": 0.5}
    for attempt in range(ATTEMPTS):
        p = node("--pose", "thesis_start", "--quiet")
        try:
            res = run_config(cfg, backend="ros", backend_options=opts)
        except RobotStoppedError as exc:  # the node starved for 0.5 s: the run says nothing of the path
            _retry(f"the run stopped: {exc}", attempt)
            _end(p)  # the next attempt's node starts at thesis_start again
            continue
        # a step 0.1 s late or more comes near the robot's 0.2 s command timeout: what the robot did
        # (a timeout) then depends on the host's load, not on the controller
        if res.stats["step_worst_late_s"] < 0.1:
            break
        _retry(f"a control step was {res.stats['step_worst_late_s']:.3f} s late", attempt)
        _end(p)
    # Within 1 mm of the in-process run while the host keeps real time. Two slips of a loaded host are
    # measured and allowed for on top, each worth (tool speed) x (slip): a step that starts late (the
    # loop's reference advances by dt per step whatever the wall clock, so the robot runs ahead of it),
    # and the age of the joint state when read (the node publishes at its own 100 Hz, out of phase with
    # the loop: the position read is up to a period old, and the error looks larger than it is).
    late = res.stats["step_worst_late_s"]
    old = res.stats["state_worst_age_s"]
    allowance = cfg["trajectory"]["speed"] * (late + old)
    assert abs(res.max_position_error - ref.max_position_error) < 1e-3 + allowance, (late, res.stats)
    assert abs(res.min_w - ref.min_w) < 2e-3
    robot_kinds = {
        "velocity_mode",
        "rejected",
        "saturated",
        "timeout",
        "limit_clip",
        "stale_state",
        "robot_stopped",
    }
    kinds, ref_kinds = {e.kind for e in res.events}, {e.kind for e in ref.events}
    assert kinds & robot_kinds == ref_kinds & robot_kinds  # what the robot did: always the same
    if late < 0.005 and res.stats["state_worst_age_s"] < 0.02:  # the host kept real time: all the same
        assert kinds == ref_kinds, res.stats
    else:  # a loaded host: the loop's own diagnostics may add task_infeasible / task_feasible pairs,
        # and a tracking loss when the measured slips took the error past the tolerance (the error
        # itself is bounded above by those slips)
        extra = {"task_infeasible", "task_feasible", "overrun"}
        st = res.stats
        tol_o = st["orientation_tolerance_rad"]
        if st["max_position_error_m"] > st["position_tolerance_m"] or (
            tol_o is not None and st["max_orientation_error_rad"] > tol_o
        ):
            extra |= {"tracking_lost", "tracking_recovered"}
        assert kinds - ref_kinds <= extra, (kinds, res.stats)
    # the measured final tool position (the node's own state) is within 2 mm of the in-process one
    assert np.linalg.norm(res.T[-1, :3, 3] - ref.T[-1, :3, 3]) < 2e-3 + allowance
    # the loop never runs ahead of its 0.01 s period; behind it only as late as its steps were
    assert 0.01 - 5e-4 < res.stats["step_period_median_s"] < 0.01 + 5e-4 + late, res.stats


def test_invalid_commands_are_never_published(node) -> None:
    node("--quiet")
    wire = Wire()
    arm = br.baxter.left_arm()
    with _robot() as robot:
        q = robot.joint_state("left").position
        assert np.allclose(q, arm.pose("neutral"), atol=1e-9)
        # the wire's subscriber is connected too (the node and the wire), so it sees every message
        pub = robot._t._by_topic[msgs.joint_command_topic("left")]
        _wait(lambda: pub.get_num_connections() >= 2, 60.0, "the node and the wire connected")
        bad = [np.zeros(6), np.array([0.1, np.nan, 0, 0, 0, 0, 0]), np.array([0, 0, 0, 0, 0, 0, 0.0])]
        bad[2][3] = -2.0  # e1 at 0.75 rad, lower limit -0.05: past it within 0.5 s
        for v in bad:
            assert robot.command_velocity("left", v, horizon=0.5) is False
            robot.step(0.01)
        assert robot.command_velocity("left", np.full(7, 0.05)) is True
        robot.step(0.05)
        kinds = [e.kind for e in robot.events]
    _wait(lambda: len(wire.msgs) >= 4 + 3, 60.0, "the exit holds reach the wire's subscriber")
    assert kinds.count("rejected") == 3
    sent = [m for _, m in wire.msgs]
    assert len(sent) >= 4 + 3  # 3 zero commands, 1 accepted, >= 3 exit holds
    for m in sent:
        c = np.array(m["command"])
        assert c.shape == (7,) and np.all(np.isfinite(c)) and m["names"] == list(arm.joint_names)
        if m["mode"] == 2:
            assert np.all(c == 0.0) or np.allclose(c, 0.05)
    assert [m["mode"] for m in sent[:4]] == [2, 2, 2, 2]
    assert [np.allclose(m["command"], 0.0) for m in sent[:4]] == [True, True, True, False]
    assert sent[-1]["mode"] == msgs.POSITION_MODE  # the exit hold
    wire.tr.close()


def test_killing_the_sim_node_stops_the_loop_once_its_state_is_stale(node) -> None:
    """The node killed: the loop stops at its first read after the last state is ``stale_after`` old.

    Measured, not assumed: the bound is stale_after plus one period and the loop's worst lateness (a
    loaded host reads late); the last state's arrival is the adapter's own record. stale_after is
    0.3 s here (0.1 s by default), so that a node starved before the kill rarely stops the run first
    (at load 13, 0.1 s did so in 2 of 3 attempts).
    """
    from baxter_redundancy.control import Controller, Manipulability
    from baxter_redundancy.loop import Line, run
    from baxter_redundancy.ros import RobotStoppedError

    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    for attempt in range(ATTEMPTS):
        p = node("--pose", "thesis_start", "--quiet")
        ctl = Controller(arm, Manipulability(), k1=20.0, dt=0.01)
        traj = Line.along(arm, q0, "y", "body", 0.05, 10.0)
        killed: list[float] = []
        with _robot(stale_after=0.3) as robot:

            def kill(robot=robot, p=p, killed=killed) -> None:
                time.sleep(1.0)
                killed.append(robot.time)  # before the kill: any stale state after it is the kill's
                p.kill()

            threading.Thread(target=kill, daemon=True).start()
            with pytest.raises(RobotStoppedError, match="old"):
                run(robot, ctl, traj)
            stale = [e for e in robot.events if e.kind == "stale_state"]
            last = robot._latest["left"].t - robot._t0  # when the last joint state arrived (robot time)
            late, bound = robot.timing.worst_late, robot.stale_after
        assert len(stale) == 1
        if not killed or stale[0].t < killed[0]:
            _retry(f"the state went stale before the kill (the node was starved): {stale[0].detail}", attempt)
            continue
        assert bound < stale[0].t - last < bound + 0.01 + late + 1e-3, (stale[0].t - last, late)
        break


def test_stopping_the_controller_the_node_times_out_and_holds(node, master) -> None:
    """A controller killed mid-motion: the node holds 0.2 s (its command timeout) after the last command.

    Under load both the node's messages and their arrival here are late: the joint states are judged
    by their stamps (when the node published them), and the bound on the hold's start is the timeout
    plus the lateness the node's own publication grid shows around the kill (its largest gap).
    """
    p = node("--pose", "neutral")
    _, env = master
    js: list[tuple[float, float, float]] = []  # (stamp, s0 angle, s0 velocity)
    from baxter_redundancy.ros import RospyTransport

    tr = RospyTransport()

    def on_js(m: dict) -> None:
        i = m["name"].index("left_s0")
        js.append((_stamp(m), m["position"][i], m["velocity"][i]))

    tr.subscribe(msgs.JOINT_STATES, msgs.TYPES["joint_states"], on_js)
    # a controller in another process: commands left_s0 at 0.2 rad/s at 100 Hz, then is killed (no hold)
    code = (
        f"import time, sys; sys.path.insert(0, {SRC!r})\n"
        "from baxter_redundancy.ros import BaxterROS, RospyTransport\n"
        "import numpy as np\n"
        # (a loaded host delays the joint states: the controller must not stop on staleness here)
        "r = BaxterROS(RospyTransport(), arms=('left',), wait=30.0, stale_after=30.0); r.start()\n"
        "print('started', flush=True)\n"
        "while True:\n"
        "    r.command_velocity('left', np.array([0.2, 0, 0, 0, 0, 0, 0.0])); r.step(0.01)\n"
    )
    ctl = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
    try:
        assert ctl.stdout.readline().strip() == "started"
        _wait(lambda: sum(v == pytest.approx(0.2) for _, _, v in js) >= 10, 60.0, "10 moving joint states")
        t_kill = time.time()  # the wall clock, as the stamps
        ctl.kill()  # SIGKILL: no hold, no goodbye
        ctl.wait()
        _wait(
            lambda: sum(t > t_kill + 1.0 for t, _, _ in js) >= 30, 60.0, "30 joint states 1 s after the kill"
        )
    finally:
        if ctl.poll() is None:
            ctl.kill()
            ctl.wait()
    tr.close()
    out = _end(p)
    got = sorted(js)  # by stamp
    moving = [t for t, _, v in got if v != 0.0]
    # 0.2 rad/s while commanded (the step that spans the timeout reports its average speed, below it)
    odd = sorted({v for _, _, v in got if not 0.0 <= v <= 0.2 + 1e-12})
    assert moving and not odd, odd
    last_moving = moving[-1]
    after = [(t, q, v) for t, q, v in got if t > last_moving]
    assert len(after) >= 30 and all(v == 0.0 for _, _, v in after)
    assert np.ptp([q for _, q, _ in after]) == 0.0  # holds: the angle does not change
    # the hold came at the timeout after the last command, which left at the kill at the latest; a
    # command in flight and the node's own ticks are as late as the node's publication grid shows
    stamps = np.array([t for t, _, _ in got if t_kill - 1.0 < t < t_kill + 1.0])
    lag = float(np.diff(stamps).max())
    assert last_moving < t_kill + 0.2 + 2.0 * lag + 0.01, (last_moving - t_kill, lag)
    assert "timeout" in out and "holding position" in out


def test_disabled_robot_refuses_to_start_unless_asked(node) -> None:
    from baxter_redundancy.ros import RobotStoppedError

    node("--disabled", "--quiet")
    with pytest.raises(RobotStoppedError, match="not enabled"):
        with _robot():
            pass
    with _robot(enable=True) as robot:
        assert robot.command_velocity("left", np.zeros(7)) is True


def test_cli_track_over_ros_and_dry_run(node, master, tmp_path: Path) -> None:
    uri, env = master
    e = {**env, "PYTHONPATH": SRC}
    cmd = [
        sys.executable,
        "-m",
        "baxter_redundancy.cli",
        "track",
        "--axis",
        "y",
        "--frame",
        "body",
        "--speed",
        "0.05",
        "--duration",
        "1",
        "--no-figures",
        "--backend",
        "ros",
        # the CLI flow is tested here, not the stale-state stop (test_killing_...): a loaded host can
        # delay a joint state past Baxter's 0.1 s default while this test shares it with the node
        "--stale-after",
        "2",
    ]
    dry = subprocess.run(
        [*cmd, "--dry-run", "--out", str(tmp_path / "dry")], env=e, capture_output=True, text=True
    )
    assert dry.returncode == 0, dry.stderr
    assert (
        "nothing was sent" in dry.stdout
        and "would publish /robot/limb/left/joint_command_timeout" in dry.stdout
    )
    away = subprocess.run(
        [*cmd, "--out", str(tmp_path / "a"), "--ros-master-uri", uri, "--pose", "thesis_start"],
        env=e,
        capture_output=True,
        text=True,
        input="",
    )
    assert away.returncode == 2  # no robot on the master
    assert away.stderr.count("\n") == 1 and "joint_states" in away.stderr
    node("--quiet")
    moved = subprocess.run(
        [*cmd, "--out", str(tmp_path / "b"), "--ros-master-uri", uri, "--pose", "thesis_start"],
        env=e,
        capture_output=True,
        text=True,
    )
    assert moved.returncode == 2 and "--move-to-start" in moved.stderr
    ok = subprocess.run(
        [
            *cmd,
            "--out",
            str(tmp_path / "c"),
            "--ros-master-uri",
            uri,
            "--pose",
            "thesis_start",
            "--move-to-start",
        ],
        env=e,
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "c" / "summary.json").exists()


def test_robot_disabled_mid_run_stops_the_loop_with_a_hold(node) -> None:
    from baxter_redundancy.control import Controller, Manipulability
    from baxter_redundancy.loop import Line, run
    from baxter_redundancy.ros import RobotStoppedError, RospyTransport

    node("--pose", "thesis_start", "--quiet")
    wire = Wire()
    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    ctl = Controller(arm, Manipulability(), k1=20.0, dt=0.01)
    tr = RospyTransport()
    disable = tr.advertise(msgs.SET_SUPER_ENABLE, msgs.TYPES["bool"])
    with _robot() as robot:
        threading.Timer(1.0, lambda: disable({"data": False})).start()
        with pytest.raises(RobotStoppedError, match="enabled=False"):
            run(robot, ctl, Line.along(arm, q0, "y", "body", 0.05, 10.0))
        assert [e.kind for e in robot.events][-1] == "robot_stopped"
    # the hold reaches the wire's subscriber (a loaded host delivers late: wait for it, no fixed sleep)
    _wait(lambda: any(m["mode"] == msgs.POSITION_MODE for _, m in wire.msgs), 60.0, "the exit hold")
    time.sleep(0.2)  # (and nothing after it: the hold is the last word)
    modes = [m["mode"] for _, m in wire.msgs]
    assert modes[-1] == msgs.POSITION_MODE and msgs.VELOCITY_MODE in modes
    tr.close()
    wire.tr.close()


def test_a_second_sim_node_refuses_to_publish_joint_states_unless_told(node, master) -> None:
    """Two robots on one master would interleave their joint states: the second sim-node refuses."""
    from baxter_redundancy.ros.node import topic_publishers

    uri, env = master
    first_node = node("--pose", "neutral", "--quiet")
    (first,) = topic_publishers(uri, msgs.JOINT_STATES)
    args = ("--ros-master-uri", uri, "--pose", "thesis_start", "--quiet", "--duration", "60")
    second = _node(env, *args)
    out = _communicate(second)  # (today's code served for 60 s, both robots interleaved)
    assert second.returncode == 2, out
    assert out.count("\n") == 1 and out.startswith("error: ") and "Traceback" not in out, out
    assert msgs.JOINT_STATES in out and first in out and "--allow-second-publisher" in out
    assert topic_publishers(uri, msgs.JOINT_STATES) == [first]  # nothing of the second one stays
    # every joint state on the topic is still the first robot's (neutral, not thesis_start)
    seen: list[np.ndarray] = []
    from baxter_redundancy.ros import RospyTransport

    tr = RospyTransport()
    names = list(br.baxter.left_arm().joint_names)
    tr.subscribe(
        msgs.JOINT_STATES,
        msgs.TYPES["joint_states"],
        lambda m: seen.append(np.array([m["position"][m["name"].index(n)] for n in names])),
    )
    deadline = time.monotonic() + 30.0
    while len(seen) < 20 and time.monotonic() < deadline:
        time.sleep(0.05)
    tr.close()
    assert len(seen) >= 20
    assert np.allclose(seen, br.baxter.left_arm().pose("neutral"), atol=1e-9)
    # told, it serves beside the first (and says nothing of it)
    told = _node(env, *args[:-1], "2", "--allow-second-publisher")
    out = _communicate(told)
    assert told.returncode == 0, out
    assert "serving a simulated Baxter" in out
    # a node killed without unregistering stays on the master's list; its refused port marks it dead
    first_node.kill()
    first_node.wait()
    assert topic_publishers(uri, msgs.JOINT_STATES) == []
    alone = _node(env, *args[:-1], "1")
    out = _communicate(alone)
    assert alone.returncode == 0, out
