"""Physics safety of the closed loop (issue 18, A, N, G): what a written run may hold.

* N: the braking at a run's end is coordinated (one scale for the whole joint velocity), so
  the tool stops on its path.
* G: a loss of tracking caused by the collision dampers (or a contact) says ``obstacle``, not
  ``limits``.
* A: the MuJoCo backend refuses a start in contact, keeps its servo within the speed caps, and
  a physical push past a joint limit or a speed cap is an event that makes the run not ok.
"""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.experiments.runner import run_config
from baxter_redundancy.experiments.thesis import singularity_avoidance
from baxter_redundancy.loop import Line, run
from baxter_redundancy.loop.runner import braking_plan, diagnose
from baxter_redundancy.sim import SimulatedBaxter

ARM = br.baxter.left_arm()
Q0 = ARM.pose("thesis_start")
AMAX = np.array([8.0, 8.0, 8.0, 8.0, 16.0, 16.0, 16.0])  # the controller's default bound (rad/s^2)


def _off_line(res) -> np.ndarray:
    """Distance (m) of the tool from the straight line of the run's desired path, per sample."""
    p, pd = res.T[:, :3, 3], res.T_des[:, :3, 3]
    d = (pd[-1] - pd[0]) / np.linalg.norm(pd[-1] - pd[0])
    r = p - pd[0]
    return np.linalg.norm(r - np.outer(r @ d, d), axis=1)


# ---- N: coordinated braking ------------------------------------------------------------
def test_the_thesis_run_brakes_on_its_line() -> None:
    # singularity_k1_0 (the thesis's Figure 3.1 run): before, each joint braked at its own bound
    # and the tool left the line by 4.0 mm in the last samples; now it stays within 0.03 mm
    cfg = next(c for c in singularity_avoidance(quick=True) if c["run"]["name"] == "singularity_k1_0")
    res = run_config(cfg)
    ns = res.stats["stop_steps"]
    assert ns > 1 and res.stats["stop_coordinated"]
    off = _off_line(res)
    assert off[: -ns - 1].max() < 1e-4  # the task: on the line (measured 0.016 mm)
    assert off[-ns - 1 :].max() < 1e-4  # the braking: still on it (measured 0.030 mm; 4.0 mm before)
    # one scale for the whole vector: every braking command is parallel to the first
    v0 = res.qdot_cmd[-ns - 1]
    for v in res.qdot_cmd[-ns:-2]:  # (the command of the last braking step is 0)
        assert abs(v @ v0 / (np.linalg.norm(v) * np.linalg.norm(v0)) - 1.0) < 1e-12
    # within the acceleration bound, and at rest at the end
    dq = np.abs(np.diff(res.qdot_cmd[-ns - 2 : -1], axis=0))
    assert np.all(dq <= AMAX * 0.01 * (1 + 1e-9))
    assert np.all(res.qdot_cmd[-2] == 0.0) and np.all(res.qdot[-1] == 0.0)


@pytest.mark.parametrize("axis", ["x", "-z", "-x"])
def test_braking_stays_on_the_path_of_other_lines(axis: str) -> None:
    robot = SimulatedBaxter({"left": Q0})
    ctl = Controller(ARM, Manipulability(), k1=2.0, dt=0.01)
    res = run(robot, ctl, Line.along(ARM, Q0, axis, "body", 0.1, 1.0))
    ns = res.stats["stop_steps"]
    assert ns > 1 and res.stats["stop_coordinated"]
    # measured 0.010, 0.012, 0.006 mm (per-joint braking: 6.9, 0.23, 1.9 mm)
    assert _off_line(res)[-ns - 1 :].max() < 5e-5


def test_braking_plan_is_coordinated_within_every_bound() -> None:
    v = np.array([1.0, -0.5, 0.2, 0.0, 2.0, 0.0, -1.0])
    n, coordinated = braking_plan(v, Q0, AMAX, ARM.lower, ARM.upper, 0.01)
    assert coordinated and n == 13  # s0: 1 rad/s at 8 rad/s^2 = 0.125 s; w0 2/16 = 0.125 s -> 13 steps
    assert np.all(np.abs(v) / n <= AMAX * 0.01)  # each step's change within the bound
    assert braking_plan(np.zeros(7), Q0, AMAX, ARM.lower, ARM.upper, 0.01) == (0, True)


def test_braking_plan_falls_back_per_joint_near_a_limit() -> None:
    # s1 creeps towards its limit 1 mrad away while s0 needs 13 steps to stop: the coordinated
    # stop would carry s1 0.6 * 0.01 * 12 / 2 = 36 mrad: each joint brakes at its own bound instead
    q = Q0.copy()
    q[1] = ARM.upper[1] - 0.001
    v = np.array([1.0, 0.03, 0.0, 0.0, 0.0, 0.0, 0.0])
    n, coordinated = braking_plan(v, q, AMAX, ARM.lower, ARM.upper, 0.01)
    assert n == 13 and not coordinated


# ---- G: the obstacle reason ------------------------------------------------------------
def _qp_ball(**controller) -> dict:
    return {
        "run": {"name": "g", "arm": "left", "q0": "thesis_start", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "frame": "body", "speed": 0.05, "duration": 1.0},
        "controller": {"kp": 5.0, "ko": 5.0, "resolver": "qp", "objective": "none", "k1": 0.0, **controller},
        "obstacle": [{"name": "ball", "shape": "sphere", "center": [0.50, 0.45, 0.52], "radius": 0.05}],
    }


def test_dampers_that_hold_the_arm_are_named_obstacle_not_limits() -> None:
    # xi = 1e-300: the dampers allow no approach inside d_i = 0.3 m; the QP scales the task to 1 %
    res = run_config(_qp_ball(xi=1e-300))
    assert not res.stats["ok"] and res.stats["reason"] == "obstacle"  # was "limits"
    lost = next(e for e in res.events if e.kind == "tracking_lost")
    assert lost.detail.startswith("obstacle: ") and "collision dampers" in lost.detail


def test_a_dense_cloud_of_spheres_is_an_obstacle_loss() -> None:
    rng = np.random.default_rng(3)
    cfg = _qp_ball()
    cfg["obstacle"] = [
        {"name": f"b{i}", "shape": "sphere", "radius": 0.03,
         "center": (np.array([0.45, 0.45, 0.45]) + rng.uniform(-0.25, 0.25, 3)).round(3).tolist()}
        for i in range(40)
    ]  # fmt: skip
    res = run_config(cfg)
    assert not res.stats["ok"] and res.stats["reason"] == "obstacle"  # was "limits"


def test_diagnose_tells_the_dampers_from_the_joint_limits() -> None:
    p = ARM.fk(Q0)[:3, 3] + [0.0, 0.02, 0.0]
    assert diagnose(ARM, Q0, p, 0.1, False, clearance=0.05, influence=0.3)[0] == "obstacle"
    # a joint clamped at its box: the limits hold it, not the dampers
    assert diagnose(ARM, Q0, p, 0.1, False, clearance=0.05, influence=0.3, clamped=1)[0] == "limits"
    # the watched pair beyond the influence distance: not the dampers
    assert diagnose(ARM, Q0, p, 0.1, False, clearance=0.4, influence=0.3)[0] == "limits"
    why, detail = diagnose(ARM, Q0, p, 1.0, False, touching="forearm touches sphere 0")
    assert why == "obstacle" and "forearm touches sphere 0" in detail


# ---- A: MuJoCo runs within the limits, or flagged ----------------------------------------
mujoco = pytest.importorskip("mujoco")

from typer.testing import CliRunner  # noqa: E402

from baxter_redundancy.cli import app  # noqa: E402
from baxter_redundancy.geometry import link_capsules  # noqa: E402
from baxter_redundancy.loop import Result  # noqa: E402
from baxter_redundancy.mujoco import SERVO_MARGIN, MujocoBaxter, StartContactError  # noqa: E402

ELBOW_BALL = [0.42, 0.259, 0.63]  # the ball: 109 mm into the elbow at thesis_start
EXCEEDED = ("limit_exceeded", "speed_exceeded")


def _line_run(obstacles: list[dict], duration: float = 0.4, **run) -> dict:
    return {
        "run": {"name": "a", "arm": "left", "q0": "thesis_start", "dt": 0.01, **run},
        "trajectory": {"kind": "line", "axis": "y", "frame": "body", "speed": 0.05, "duration": duration},
        "controller": {"k1": 1.0},
        "obstacle": obstacles,
    }


def _within(res: Result, atol: float = 0.0) -> bool:
    """Every recorded angle within its limits and every executed speed within its cap."""
    cap = br.baxter.arm("left").velocity_limits
    return bool(
        np.all(res.q <= res.upper + atol)
        and np.all(res.q >= res.lower - atol)
        and np.all(np.abs(res.qdot) <= cap * (1 + atol))
    )


def _flagged(res: Result) -> list:
    """The breach events of a run that is flagged not ok (empty if it is not flagged)."""
    ev = [e for e in res.events if e.kind in EXCEEDED]
    return ev if (not res.stats["ok"] and res.stats["reason"] == "exceeded") else []


@pytest.mark.parametrize(
    "center, radius, part",
    [
        (ELBOW_BALL, 0.05, "elbow"),  # the ball, 109 mm deep
        (None, 0.05, "elbow"),  # 1 mm into the elbow capsule
        ([0.25, 0.26, 0.30], 0.12, "upper_arm"),  # a big ball round the upper arm
    ],
)
def test_a_start_in_contact_is_refused_before_any_motion(center, radius, part) -> None:
    if center is None:  # 1 mm into the elbow capsule, from its side
        center = _beside_elbow(radius, -0.001).tolist()
    with pytest.raises(StartContactError, match=rf"left arm's {part} touches .* mm deep"):
        MujocoBaxter({"left": Q0}, spheres=[(tuple(center), radius)])
    # the same posture may be rendered (nothing moves)
    MujocoBaxter({"left": Q0}, spheres=[(tuple(center), radius)], allow_start_contact=True)


def _beside_elbow(radius: float, gap: float) -> np.ndarray:
    """The centre (m) in {B} of a ball of ``radius`` ``gap`` m clear of the elbow capsule's middle."""
    caps = link_capsules(ARM, Q0, frame="body")
    k = 3  # the elbow capsule
    u = np.cross(caps.b[k] - caps.a[k], [0.0, 0.0, 1.0])
    return (caps.a[k] + caps.b[k]) / 2 + u / np.linalg.norm(u) * (caps.radius[k] + radius + gap)


def test_a_ball_one_millimetre_clear_is_no_contact() -> None:
    robot = MujocoBaxter({"left": Q0}, spheres=[(tuple(_beside_elbow(0.05, 0.001)), 0.05)])
    robot.step(0.01)
    assert robot.contacts == []


def test_arms_overlapping_at_the_start_are_refused() -> None:
    # both arms turned in by s0 = 1.2 rad, e1 bent 1 rad: the hands overlap by 120 mm (4x the cap before)
    q_left = np.array([-1.2, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0])
    q_right = np.array([1.2, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0])
    with pytest.raises(
        StartContactError, match=r"left arm's hand touches the right arm's hand \(1\d\d mm deep"
    ):
        MujocoBaxter({"left": q_left, "right": q_right})
    # a hand bent onto the torso is a start in contact too
    with pytest.raises(StartContactError, match="right arm's hand touches torso"):
        MujocoBaxter(
            {"left": np.array([-0.8, 0.0, 0.0, 1.0, 0.0, 0.5, 0.0]), "right": [0.8, 0, 0, 2.0, 0, 0.5, 0]}
        )


def test_track_refuses_a_start_in_contact_with_exit_2_and_writes_nothing(tmp_path) -> None:
    cfg = tmp_path / "ball.toml"
    cfg.write_text(
        '[run]\nname = "a1"\narm = "left"\nq0 = "thesis_start"\n\n'
        '[trajectory]\nkind = "line"\naxis = "y"\nspeed = 0.05\nduration = 0.5\n\n'
        f'[[obstacle]]\nshape = "sphere"\ncenter = {ELBOW_BALL}\nradius = 0.05\n'
    )
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["track", "-c", str(cfg), "--backend", "mujoco", "--out", str(out)])
    # before: the run was written (s0 0.086 rad past its limit, 14.8x the speed cap), exit 3
    assert res.exit_code == 2, res.output
    line = [x for x in res.output.splitlines() if x.startswith("error: ")]
    assert len(line) == 1 and "start in contact" in line[0] and "elbow" in line[0]
    assert not out.exists()


@pytest.mark.parametrize("ramp", [0.25, 0.0])
def test_the_servo_keeps_within_the_cap(ramp: float) -> None:
    # each joint alone from rest to its cap, ramped at the controller's default bound (full speed in
    # 0.25 s) or at once: the servo overshot the cap by 2.2 % (ramp) and up to 74 % (step, s0) with
    # commands at the cap; with the margin and the servo reference's window it stays below
    arm = br.baxter.left_arm()
    q0 = arm.pose("neutral")
    vmax = arm.velocity_limits
    worst = np.zeros(7)
    for j in range(7):
        robot = MujocoBaxter({"left": q0})
        sgn = 1.0 if q0[j] < (arm.lower[j] + arm.upper[j]) / 2 else -1.0
        for k in range(40):
            v = np.zeros(7)
            v[j] = sgn * vmax[j] * (min(1.0, (k + 1) * 0.01 / ramp) if ramp else 1.0)
            assert robot.command_velocity("left", v)
            for _ in range(10):
                robot.step(0.001)
                worst[j] = max(worst[j], float(np.max(np.abs(robot.velocities("left")) / vmax)))
    assert np.all(worst < 1.0)  # measured at most 0.952 (ramp), 0.966 (step)
    assert np.all(worst > 1.0 - SERVO_MARGIN - 0.01)  # the joints do reach their servo speed


def test_a_joint_driven_onto_its_stop_stays_within_its_limit() -> None:
    # e1 commanded at 1 rad/s towards its lower limit, 0.2 rad away, with a look-ahead too short to
    # reject it: the stop (stiffer than a contact, 1 mrad inside) holds the joint within the limit
    q = Q0.copy()
    q[3] = ARM.lower[3] + 0.2
    robot = MujocoBaxter({"left": q}, horizon=0.001)
    v = np.zeros(7)
    v[3] = -1.0
    lowest = np.inf
    for _ in range(400):
        robot.command_velocity("left", v)
        robot.step(0.001)
        lowest = min(lowest, float(robot.positions("left")[3]))
    assert ARM.lower[3] <= lowest < ARM.lower[3] + 0.002


def test_a_fast_ball_hitting_the_arm_is_a_flagged_run(tmp_path) -> None:
    # a ball at 5 m/s falls onto the elbow: the impact throws the arm past its caps; the run says so
    cfg = _line_run(
        [{"shape": "sphere", "center": [0.42, 0.259, 1.13], "radius": 0.05, "velocity": [0.0, 0.0, -5.0]}]
    )
    res = run_config(cfg, backend="mujoco")
    assert not _within(res)  # the physics did push it (measured 6.5x the cap)
    ev = _flagged(res)
    assert ev and res.stats["limits_exceeded"] == len(ev) and res.stats["max_speed_ratio"] > 1.0
    e = max(ev, key=lambda e: float(e.detail.rpartition("(")[2].rstrip("x)")))
    j = e.joint
    assert e.kind == "speed_exceeded" and e.detail.startswith(ARM.joint_names[j])
    # the event's worst value is the recorded one
    assert float(e.detail.rpartition("(")[2].rstrip("x)")) == pytest.approx(
        res.stats["max_speed_ratio"], rel=1e-3
    )
    assert res.stats["t_tracking_lost_s"] is not None and res.stats["t_tracking_lost_s"] <= e.t
    # what is saved says so too
    res.save(tmp_path / "run")
    back = Result.load(tmp_path / "run")
    assert not back.ok and back.reason == "exceeded"
    assert [x.kind for x in back.events if x.kind in EXCEEDED] == [x.kind for x in ev]


# ---- the property: no written run past a limit unless flagged -------------------------------
def _random_scene(seed: int) -> dict:
    """A random short run: a start near thesis_start, 1-3 balls near the arm (some thrown at it)."""
    rng = np.random.default_rng(seed)
    q0 = np.clip(Q0 + rng.uniform(-0.3, 0.3, 7), ARM.lower + 0.05, ARM.upper - 0.05)
    caps = link_capsules(ARM, q0, frame="body")
    obstacles = []
    for i in range(int(rng.integers(1, 4))):
        k = int(rng.integers(1, 7))
        on = caps.a[k] + rng.uniform(0, 1) * (caps.b[k] - caps.a[k])  # a point on a link's axis
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        r = float(rng.uniform(0.03, 0.08))
        gap = float(rng.uniform(0.03, 0.3))
        ob = {"name": f"b{i}", "shape": "sphere", "radius": r,
              "center": (on + u * (caps.radius[k] + r + gap)).round(4).tolist()}  # fmt: skip
        if rng.uniform() < 0.5:  # thrown at the link at up to 5 m/s
            ob["velocity"] = (-u * float(rng.uniform(0.2, 5.0))).round(3).tolist()
        obstacles.append(ob)
    axis = str(rng.choice(["x", "y", "z", "-x", "-y", "-z"]))
    resolver = str(rng.choice(["closed_form", "qp"]))
    ctl = {"k1": 1.0} if resolver == "closed_form" else {"resolver": "qp", "objective": "none", "k1": 0.0}
    return {
        "run": {"name": f"s{seed}", "arm": "left", "q0_deg": np.rad2deg(q0).round(3).tolist(), "dt": 0.01},
        "trajectory": {"kind": "line", "axis": axis, "frame": "body",
                       "speed": float(rng.uniform(0.02, 0.3)), "duration": 0.4},
        "controller": ctl,
        "obstacle": obstacles,
    }  # fmt: skip


SEEDS = range(14)


@pytest.mark.parametrize("backend", ["kinematic", "mujoco"])
def test_no_written_run_passes_a_limit_unless_flagged(backend, tmp_path) -> None:
    made = flagged = refused = 0
    for seed in SEEDS:
        cfg = _random_scene(seed)
        try:
            res = run_config(cfg, backend=backend)
        except StartContactError as exc:  # refused before any motion (MuJoCo only)
            assert backend == "mujoco" and "mm deep" in str(exc)
            refused += 1
            continue
        made += 1
        d = tmp_path / cfg["run"]["name"]
        res.save(d)
        for r, atol in ((res, 0.0), (Result.load(d), 1e-9)):  # the CSV keeps 10 digits
            if not _within(r, atol):
                ev = _flagged(r)
                assert ev, f"seed {seed}: past a limit or a cap but not flagged"
                for e in ev:
                    assert e.detail.startswith(ARM.joint_names[e.joint]) and (
                        "limit" in e.detail or "cap" in e.detail
                    )
        if _flagged(res):
            flagged += 1
            assert not _within(res)  # flagged only for a real breach
            # on MuJoCo only the physics forces one: a contact comes first (a thrown ball)
            t_breach = min(e.t for e in _flagged(res))
            assert any(e.kind == "contact" and e.t <= t_breach for e in res.events), seed
    assert made >= len(SEEDS) // 2
    if backend == "kinematic":
        assert flagged == 0 and refused == 0  # the ideal backend never leaves its limits
    else:
        assert flagged >= 1  # some thrown balls do push the arm past its caps (and are flagged)


@pytest.mark.parametrize("seed", range(8))
def test_fast_lines_without_contact_stay_within_the_limits_on_mujoco(seed: int) -> None:
    # 0.3 m/s lines from random starts: the controller drives joints at their caps and onto their
    # limits. Before, 3 of these 8 runs were past a cap (1.010x, 1.005x: the servo's catch-up and the
    # other joints' reaction) or a limit (0.04 mrad); now none is, and none is flagged
    rng = np.random.default_rng(100 + seed)
    q0 = np.clip(Q0 + rng.uniform(-0.5, 0.5, 7), ARM.lower + 0.02, ARM.upper - 0.02)
    cfg = {
        "run": {"name": "l", "arm": "left", "q0_deg": np.rad2deg(q0).round(3).tolist(), "dt": 0.01},
        "trajectory": {"kind": "line", "axis": str(rng.choice(["x", "y", "z", "-x", "-y", "-z"])),
                       "frame": "body", "speed": 0.3, "duration": 2.0},
        "controller": {"k1": float(rng.choice([0.0, 5.0]))},
    }  # fmt: skip
    res = run_config(cfg, backend="mujoco")
    assert _within(res) and res.stats["limits_exceeded"] == 0 and res.stats["reason"] != "exceeded"
    assert res.stats["max_speed_ratio"] < 1.0 and res.stats["max_limit_excess_rad"] < 0.0
