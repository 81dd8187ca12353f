"""Follow-ups of the sixth adversarial pass (issue 20's round, 2026-12-22)."""

from __future__ import annotations

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.ros import BaxterROS
from baxter_redundancy.ros.node import SimNodeCore
from baxter_redundancy.ros.transport import DryRunTransport
from baxter_redundancy.sim import SimulatedBaxter


def test_the_ros_adapter_checks_limits_from_where_an_aged_state_has_taken_the_arm() -> None:
    """The adapter's look-ahead started from the latest joint state, which may be up to ``stale_after``
    (0.1 s) old, while the arm moving towards a limit is nearer to it than that state says. s0 runs at
    0.5 rad/s with 0.04 rad to its upper limit; the state stops arriving for 0.08 s. From the state's
    posture the next 0.01 s ask 0.005 rad (accepted before); from where the arm is, 0.04 + 0.005 rad:
    past the limit, rejected, and the rejection is in the run's events."""
    arm = br.baxter.left_arm()
    hi = float(arm.upper[0])
    q0 = arm.pose("neutral").copy()
    q0[0] = hi - 0.06
    tr = DryRunTransport(SimNodeCore(SimulatedBaxter(q0={"left": q0})))
    v = np.zeros(7)
    v[0] = 0.5
    with BaxterROS(tr, wait=0.5) as robot:
        for _ in range(4):  # 0.04 s at 0.5 rad/s: s0 moves 0.02 rad and its measured speed is 0.5
            assert robot.command_velocity("left", v, horizon=0.01)
            robot.step(0.01)
        s = robot.joint_state("left")
        left = hi - float(s.position[0])
        assert 0.03 < left < 0.045 and abs(float(s.velocity[0]) - 0.5) < 1e-6
        fresh = robot.command_velocity("left", v, horizon=0.01)  # a fresh state: 0.005 rad of `left`
        assert fresh
        tr._deliver = lambda out: None  # the state stops arriving (the robot keeps running)
        tr._t += 0.08  # ... for 0.08 s, within stale_after
        n_rejected = sum(e.kind == "rejected" for e in robot.events)
        # from the state's posture: 0.5 * 0.01 = 0.005 rad of `left` (accepted before this fix); from
        # where the arm is, 0.5 * (0.08 + 0.01) = 0.045 rad, past the limit
        assert not robot.command_velocity("left", v, horizon=0.01)
        assert sum(e.kind == "rejected" for e in robot.events) == n_rejected + 1


def test_run_refuses_callbacks_that_are_not_functions_and_distances_that_are_not() -> None:
    """``run(obstacle_distance=...)`` took a callback answering the wrong shape or NaN into the Result, and a
    non-callable ``obstacle_distance``, ``progress`` or ``sink`` raised TypeError mid-run."""
    import pytest

    from baxter_redundancy.control import Controller
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.loop import run
    from baxter_redundancy.loop.trajectory import Line

    arm = br.baxter.left_arm()

    def once(**kw: object) -> object:
        robot = SimulatedBaxter()
        q0 = robot.joint_positions("left")
        line = Line(arm.fk(q0), np.array([0.0, 1.0, 0.0]), 0.02, 0.2)
        return run(robot, Controller(arm, dt=0.01), line, **kw)

    for key in ("obstacle_distance", "progress", "sink"):
        with pytest.raises(InputError, match=f"{key} must be a function or None, got int"):
            once(**{key: 3})
    with pytest.raises(InputError, match=r"shape \(2,\) for \d+ samples"):
        once(obstacle_distance=lambda a, Q: np.zeros(2))
    with pytest.raises(InputError, match="NaN"):
        once(obstacle_distance=lambda a, Q: np.full(len(Q), np.nan))
    res = once(obstacle_distance=lambda a, Q: [0.25] * len(Q))  # a list of the right length is fine
    assert res.obstacle_distance.shape == (len(res.t),) and float(res.obstacle_distance[0]) == 0.25


def test_arm_with_urdf_is_refused_not_ignored(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """``model``, ``ik`` and ``search`` took ``--arm right`` with ``--urdf`` and ignored it; a URDF arm is
    --base to --tip, so the option is refused (status 2, one line)."""
    import subprocess
    import sys

    from baxter_redundancy.robots.builtin import urdf_text

    f = tmp_path / "panda.urdf"
    f.write_text(urdf_text("panda"))
    base = [sys.executable, "-m", "baxter_redundancy"]
    common = ["--urdf", str(f), "--base", "panda_link0", "--tip", "panda_link8"]
    ok = subprocess.run([*base, "model", *common], capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    for cmd in (["model"], ["ik", "--pose", "0.4", "0", "0.4", "0", "0", "0", "1"], ["search", "--dry-run"]):
        r = subprocess.run(
            [*base, *cmd, *common, "--arm", "right"], capture_output=True, text=True, timeout=300
        )
        assert r.returncode == 2, (cmd, r.returncode, r.stderr)
        assert "--arm applies to baxter" in r.stderr and "Traceback" not in r.stderr
