"""Issue 8, items 6, 8 (recording) and 13 (run rules, memory): the outcome of a run.

Tracking failures are detected in the closed loop (events, ok / reason, ``track`` exits 3),
the executed joint velocities are recorded beside the commanded ones, the run rules for
dt / duration / record_every are refused with the key named, and a long run keeps a
bounded number of samples in memory (the rest is streamed to disk).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import ArrayLike
from typer.testing import CliRunner

import baxter_redundancy as br
from baxter_redundancy.cli import app
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.experiments.config import MAX_SAMPLES, validate
from baxter_redundancy.experiments.runner import run_config
from baxter_redundancy.loop import Line, Result, run
from baxter_redundancy.loop.result import TimeseriesWriter
from baxter_redundancy.sim import SimulatedBaxter

ARM = br.baxter.left_arm()
Q0 = ARM.pose("thesis_start")
cli = CliRunner()


def _track(tmp_path: Path, *args: str) -> tuple[object, Path]:
    out = tmp_path / "out"
    res = cli.invoke(app, ["track", "--no-figures", "--out", str(out), *args])
    return res, out


def _lost(res: Result) -> list[str]:
    return [e.detail for e in res.events if e.kind == "tracking_lost"]


# ---- item 6: tracking failure is not silent -------------------------------------------
def test_track_leaving_the_workspace_exits_3_with_the_folder_written(tmp_path) -> None:
    res, out = _track(tmp_path, "--speed", "0.5", "--duration", "6")
    assert res.exit_code == 3, res.output
    assert "missed tolerance" in res.stderr and "workspace" in res.stderr
    entry = json.loads((out / "summary.json").read_text())[0]
    assert entry["ok"] is False and entry["reason"] == "workspace"
    assert entry["max_path_error_m"] > 1.0
    meta = json.loads((out / "run" / "meta.json").read_text())
    lost = [e for e in meta["events"] if e["kind"] == "tracking_lost"]
    # 0.5 m/s from rest: the acceleration bound first lags the tool by > 10 mm (t ~ 0.03 s), it
    # catches up, then the line leaves the workspace (about t = 0.96 s) and the run never recovers
    assert [e["detail"].split(":")[0] for e in lost] == ["acceleration", "workspace"]
    assert lost[0]["t"] < 0.1 and 0.5 < lost[1]["t"] < 1.5
    assert meta["stats"]["t_tracking_lost_s"] == lost[0]["t"]
    kinds = [e["kind"] for e in meta["events"] if e["kind"].startswith("tracking")]
    assert kinds == ["tracking_lost", "tracking_recovered", "tracking_lost"]
    assert (out / "run" / "timeseries.csv").exists()
    assert "FAILED" in res.stdout


def test_a_normal_track_is_ok_and_exits_0(tmp_path) -> None:
    res, out = _track(tmp_path, "--duration", "1")
    assert res.exit_code == 0, res.output
    entry = json.loads((out / "summary.json").read_text())[0]
    assert entry["ok"] is True and entry["reason"] is None
    assert "tracking_lost" not in entry["events"]
    assert " ok " in res.stdout


def test_the_tolerance_decides_and_recovery_is_an_event() -> None:
    """A point-to-point move lags by up to 0.62 mm, then settles: with a 0.1 mm tolerance the
    run is lost during the move, recovered after it, and not ok; with the default it is ok."""
    cfg = {
        "trajectory": {"kind": "point_to_point", "goal": [0.7, 0.3, 0.4], "duration": 1.0},
        "run": {"duration": 2.0, "position_tolerance_m": 1e-4},
    }
    tight = run_config(cfg)
    kinds = [e.kind for e in tight.events if e.kind.startswith("tracking")]
    assert kinds == ["tracking_lost", "tracking_recovered"]
    assert not tight.ok and tight.reason == "tracking" and tight.summary()["ok"] is False
    assert tight.stats["lost_steps"] > 0 and tight.stats["position_tolerance_m"] == 1e-4
    t_lost, t_back = (e.t for e in tight.events if e.kind.startswith("tracking"))
    assert 0.0 < t_lost < 0.5 and 1.0 < t_back < 2.0
    cfg["run"]["position_tolerance_m"] = 0.01
    assert run_config(cfg).ok


_E1_AT_LIMIT = Q0.copy()
_E1_AT_LIMIT[3] = ARM.upper[3]


@pytest.mark.parametrize(
    ("cfg", "reason"),
    [
        # 2 m/s along z from rest within 0.2 s: the joints cannot accelerate that fast
        ({"trajectory": {"axis": "z", "speed": 2.0, "duration": 0.2}}, "acceleration"),
        # thesis_start (e0 = w0 = w2 = 0) with e1 at its upper limit cannot raise the tool
        # along body z: e1 is clamped and the six others cannot carry the task
        (
            {
                "run": {"q0_deg": np.degrees(_E1_AT_LIMIT).tolist()},
                "trajectory": {"axis": "z", "frame": "body", "speed": 0.05, "duration": 1.0},
                "controller": {"objective": "joint_limits"},
            },
            "limits",
        ),
        # the thesis line, ten seconds longer: beyond the reach
        ({"trajectory": {"duration": 12.0}}, "workspace"),
    ],
)
def test_the_reason_names_what_stopped_the_task(cfg: dict, reason: str) -> None:
    res = run_config(cfg)
    assert not res.ok and res.reason == reason
    assert _lost(res)[-1].startswith(f"{reason}:")
    if reason == "limits":  # the controller said so when it happened, before the error grew
        first = next(e for e in res.events if e.kind == "task_infeasible")
        assert first.t == 0.0 and res.stats["infeasible_steps"] > 0
        assert first.t < next(e.t for e in res.events if e.kind == "tracking_lost")


def test_a_singular_arm_is_named_as_such() -> None:
    """At an interior singular posture (sigma_min 5e-5, found by minimising sigma_min with the
    tool within 0.75 of the reach bound) with the target beside the tool, the reason is the
    singularity; at thesis_start (sigma_min 0.19) it is not."""
    from baxter_redundancy.loop.runner import diagnose, reach

    q = np.array([-0.322, 0.144, 3.054, 0.2, 2.094, 2.094, -3.059])
    shoulder, _ = reach(ARM)
    p = ARM.fk(q)[:3, 3]
    radial = (p - shoulder) / np.linalg.norm(p - shoulder)
    side = np.cross(radial, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    why, detail = diagnose(ARM, q, p + 0.02 * side, 1.0, False)
    assert why == "singular" and "sigma_min of J = 5.33e-05" in detail
    p0 = ARM.fk(Q0)[:3, 3]
    assert diagnose(ARM, Q0, p0 + 0.02 * side, 1.0, False)[0] == "tracking"
    assert diagnose(ARM, Q0, p0 + 0.02 * side, 1.0, False, accel_limited=True)[0] == "acceleration"
    assert diagnose(ARM, Q0, p0 + 0.02 * side, 1.0, False, infeasible=True)[0] == "limits"
    assert diagnose(ARM, Q0, p0 + 0.02 * side, 1.0, True)[0] == "rejected"


def test_pose_tasks_watch_the_orientation_too() -> None:
    """Same run, a tolerance on the orientation error only (the position tolerance huge)."""
    cfg = {"run": {"position_tolerance_m": 10.0, "orientation_tolerance_rad": 1e-5}}
    assert not run_config(cfg).ok  # the thesis line's orientation error reaches 3e-5 rad
    cfg["controller"] = {"task": "position"}  # a position task ignores the orientation
    res = run_config(cfg)
    assert res.ok and res.stats["orientation_tolerance_rad"] is None


def test_every_thesis_run_is_ok_with_the_defaults(tmp_path) -> None:
    from baxter_redundancy.experiments.demo import run_demo

    entries = run_demo(tmp_path / "demo", quick=True, figures=False, reactive_runs=False)
    assert len(entries) == 7 and all(e["ok"] is True and e["reason"] is None for e in entries)


@pytest.mark.parametrize(
    ("run_table", "key"),
    [
        ({"position_tolerance_m": 0.0}, "position_tolerance_m"),
        ({"position_tolerance_m": -1.0}, "position_tolerance_m"),
        ({"position_tolerance_m": float("inf")}, "position_tolerance_m"),
        ({"position_tolerance_m": "1cm"}, "position_tolerance_m"),
        ({"position_tolerance_m": 11.0}, "position_tolerance_m"),
        ({"orientation_tolerance_rad": 0.0}, "orientation_tolerance_rad"),
        ({"orientation_tolerance_rad": 4.0}, "orientation_tolerance_rad"),
        ({"orientation_tolerance_rad": True}, "orientation_tolerance_rad"),
    ],
)
def test_tolerance_keys_are_validated(run_table: dict, key: str) -> None:
    with pytest.raises(ConfigError, match=rf"\[run\]\.{key}"):
        validate({"run": run_table})


def test_tolerance_defaults() -> None:
    r = validate({})["run"]
    assert r["position_tolerance_m"] == 0.01 and r["orientation_tolerance_rad"] == 0.05
    with pytest.raises(InputError, match="position_tolerance"):
        ctl = Controller(ARM, Manipulability(), dt=0.01)
        run(SimulatedBaxter({"left": Q0}), ctl, Line.along(ARM, Q0, "y"), position_tolerance=0.0)


# ---- item 8: executed beside commanded ------------------------------------------------
class RejectingBaxter(SimulatedBaxter):
    """A SimulatedBaxter sent a NaN command at chosen steps: the robot rejects it whole."""

    def __init__(self, bad: set[int], **kw: object) -> None:
        super().__init__(**kw)  # type: ignore[arg-type]
        self.bad, self.count = bad, 0

    def command_velocity(self, arm: str, qdot: ArrayLike, horizon: float | None = None) -> bool:
        k, self.count = self.count, self.count + 1
        return super().command_velocity(arm, np.full(7, np.nan) if k in self.bad else qdot, horizon)


def test_executed_and_commanded_differ_exactly_where_a_command_was_rejected(tmp_path) -> None:
    bad = {3, 40, 41, 150}
    robot = RejectingBaxter(bad, q0={"left": Q0})
    ctl = Controller(ARM, Manipulability(), k1=5.0, dt=0.01)
    res = run(robot, ctl, Line.along(ARM, Q0, "y", "body", 0.1, 2.0))
    assert res.stats["rejected_commands"] == len(bad) and res.event_counts()["rejected"] == len(bad)
    d = res.save(tmp_path / "run")
    lines = (d / "timeseries.csv").read_text().splitlines()
    names = lines[0].split(",")
    data = np.loadtxt(d / "timeseries.csv", delimiter=",", skiprows=1)
    qd = data[:, [names.index(f"qd{i}") for i in range(1, 8)]]
    qd_cmd = data[:, [names.index(f"qd_cmd{i}") for i in range(1, 8)]]
    assert names.index("qd_cmd1") == names.index("qd7") + 1  # beside
    differ = set(np.flatnonzero(np.any(qd != qd_cmd, axis=1)).tolist())
    assert differ == bad
    rows = sorted(bad)
    assert np.all(qd[rows] == 0.0) and np.all(np.abs(qd_cmd[rows]).max(axis=1) > 0.0)
    # what the robot did: the joints held still over a rejected step
    assert np.array_equal(res.q[4], res.q[3]) and not np.array_equal(res.q[3], res.q[2])
    back = Result.load(d)
    assert np.allclose(back.qdot_cmd[rows], res.qdot_cmd[rows], rtol=1e-9) and np.all(back.qdot[rows] == 0)
    # the rejections are short: tracking holds
    assert res.ok


def test_normal_runs_execute_what_was_commanded() -> None:
    res = run_config({"trajectory": {"duration": 1.0}})
    assert np.array_equal(res.qdot, res.qdot_cmd) and np.abs(res.qdot[:-1]).max() > 0.0


# ---- item 13: run rules, refused at the CLI with one line -----------------------------
def _one_error_line(res, *words: str) -> None:
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


@pytest.mark.parametrize(
    ("toml", "args", "words"),
    [
        ("[run]\nrecord_every = 1e26\n", [], ["[run].record_every", "integer"]),
        (
            "[run]\nrecord_every = 100000000000000000000\n",
            [],
            ["[run].record_every", "between 1 and 100,000,000"],
        ),
        (None, ["--record-every", "0"], ["[run].record_every", "between 1 and"]),
        (None, ["--dt", "1e-300"], ["[run].dt", "must be in [1e-06, 0.2)"]),
        (None, ["--dt", "1e-5", "--duration", "3600"], ["[run].dt", "360000000 steps", "100000000"]),
        (None, ["--duration", "0.005"], ["[trajectory].duration", "[run].dt", "shorter"]),
        ("[run]\nduration = 0.001\n", [], ["[run].duration", "[run].dt", "shorter"]),
        (None, ["--position-tolerance", "-1"], ["[run].position_tolerance_m"]),
        (None, ["--orientation-tolerance", "0"], ["[run].orientation_tolerance_rad"]),
    ],
)
def test_run_rules_are_refused_with_one_line(tmp_path, toml: str | None, args: list[str], words) -> None:
    if toml is not None:
        (tmp_path / "e.toml").write_text(toml)
        args = ["-c", str(tmp_path / "e.toml"), *args]
    res, out = _track(tmp_path, *args)
    _one_error_line(res, *words)
    assert not out.exists()


def test_the_runner_refuses_a_duration_shorter_than_dt() -> None:
    ctl = Controller(ARM, Manipulability(), dt=0.01)
    with pytest.raises(InputError, match=r"duration 0\.004 s is shorter than dt 0\.01 s"):
        run(SimulatedBaxter({"left": Q0}), ctl, Line.along(ARM, Q0, "y"), 0.004)
    with pytest.raises(InputError, match="record_every"):
        run(SimulatedBaxter({"left": Q0}), ctl, Line.along(ARM, Q0, "y"), record_every=1e26)  # type: ignore[arg-type]


# ---- item 13: memory stays bounded --------------------------------------------------------
def test_a_long_run_records_a_bounded_number_of_samples() -> None:
    """2e5 steps at 1 kHz with the default recording: at most MAX_SAMPLES (+ the last) samples,
    every step still checked (the whole-run extrema cover every step)."""
    cfg = {
        "run": {"dt": 0.001, "duration": 200.0},
        "trajectory": {"speed": 0.0005, "duration": 200.0},
        "controller": {"objective": "none"},
    }
    res = run_config(cfg)
    assert res.stats["steps"] == 200_000 and res.meta["record_every"] == 2
    assert len(res.t) == res.stats["recorded_samples"] == MAX_SAMPLES + 1
    assert res.t[-1] == pytest.approx(200.0) and res.ok
    held = sum(getattr(res, k).nbytes for k in Result._SAMPLED if getattr(res, k) is not None)
    assert held < 120 * 8 * (MAX_SAMPLES + 1)  # about 90 floats a sample, whatever the steps


def test_streamed_samples_go_to_disk_and_the_result_keeps_a_bounded_subset(tmp_path) -> None:
    ctl = Controller(ARM, Manipulability(), k1=5.0, dt=0.001)
    path = tmp_path / "run" / "timeseries.csv"
    with TimeseriesWriter(path) as sink:
        res = run(
            SimulatedBaxter({"left": Q0}),
            ctl,
            Line.along(ARM, Q0, "y", "body", 0.04, 10.0),
            sink=sink,
            keep=500,
            stop=False,  # the streaming alone (the braking tail is tested in test_sim)
        )
    assert sink.rows == 10_001 and len(path.read_text().splitlines()) == 10_002
    assert (
        len(res.t) <= 501 and res.stats["samples_in_memory_every"] == 21 and res.t[-1] == pytest.approx(10.0)
    )
    full = np.loadtxt(path, delimiter=",", skiprows=1)
    names = path.read_text().splitlines()[0].split(",")
    idx = np.r_[np.arange(0, 10_001, 21), 10_000]  # evenly spaced, the last included
    assert len(res.t) == len(idx) and np.allclose(full[idx, 0], res.t, atol=1e-12)
    assert np.allclose(full[idx, 1:8], res.q, atol=1e-9)
    assert res.stats["min_sigma"] == pytest.approx(
        full[:, names.index("sigma_min")].min(), rel=1e-8
    )  # over every sample
    # saving into the streamed folder keeps the full file
    res.timeseries = path
    res.save(path.parent)
    assert len(path.read_text().splitlines()) == 10_002
    assert json.loads((path.parent / "meta.json").read_text())["stats"]["recorded_samples"] == 10_001


def test_track_record_every_option(tmp_path) -> None:
    res, out = _track(tmp_path, "--duration", "1", "--record-every", "10")
    assert res.exit_code == 0, res.output
    ns = json.loads((out / "run" / "meta.json").read_text())["stats"]["stop_steps"]
    assert ns > 1  # the braking after the line is recorded step by step
    assert len((out / "run" / "timeseries.csv").read_text().splitlines()) == 1 + 10 + ns + 1


@pytest.mark.parametrize("dt", ["0.2", "0.3"])
def test_track_refuses_a_period_at_or_above_the_command_timeout(tmp_path, dt: str) -> None:
    res, out = _track(tmp_path, "--dt", dt, "--duration", "1")
    assert res.exit_code == 2
    line = res.stderr.strip()
    assert "\n" not in line and "[run].dt" in line and "0.2 s command timeout" in line
    assert not out.exists()
