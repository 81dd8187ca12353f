"""The thesis experiments' numeric claims, configs, run folders, the CLI, and a soak test."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from typer.testing import CliRunner

import baxter_redundancy as br
from baxter_redundancy.cli import app
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.errors import ConfigError
from baxter_redundancy.experiments import (
    RunFolder,
    load_toml,
    obstacle_avoidance,
    run_config,
    singularity_avoidance,
    validate,
)
from baxter_redundancy.experiments.reactive import reactive_configs
from baxter_redundancy.experiments.runner import teach_from
from baxter_redundancy.loop import Circle, run
from baxter_redundancy.sim import SimulatedBaxter


# ---- experiment 1: singularity avoidance (Figure 3.1) -------------------------------
@pytest.fixture(scope="module")
def singularity_runs():
    return [run_config(c) for c in singularity_avoidance()]


def test_min_w_grows_with_k1_while_the_path_error_stays_below_1mm(singularity_runs) -> None:
    k1 = [r.meta["controller"]["k1"] for r in singularity_runs]
    min_w = [r.min_w for r in singularity_runs]
    assert k1 == sorted(k1) and k1[0] == 0.0 and len(k1) >= 4
    assert all(b > a for a, b in itertools.pairwise(min_w)), min_w
    assert min_w[-1] > 1.15 * min_w[0]
    for r in singularity_runs:
        assert r.max_position_error < 1e-3, r.name
        assert r.max_orientation_error < 1e-3, r.name
        assert r.event_counts() == {"velocity_mode": 1}, r.name  # no rejection, timeout, saturation


def test_uncontrolled_run_heads_for_low_manipulability(singularity_runs) -> None:
    r0 = singularity_runs[0]
    assert r0.w[0] == pytest.approx(0.0887, abs=1e-4)
    assert r0.min_w < 0.7 * r0.w[0]  # w falls by over 30 % at the end of the line
    # lowest at the end of the line (or while braking after it)
    assert np.argmin(r0.w) >= len(r0.w) - 1 - r0.stats["stop_steps"]


# ---- experiment 2: obstacle avoidance (Figures 3.2 and 3.3) ------------------------
@pytest.mark.parametrize("index", [0, 1], ids=["body_y", "body_z"])
def test_obstacle_avoidance_claims(index: int) -> None:
    plain_cfg, ctl_cfg = obstacle_avoidance()[index]
    assert plain_cfg["trajectory"]["frame"] == "body"
    plain = run_config(plain_cfg)
    assert plain.min_obstacle_distance < 0.0  # uncontrolled: a link hits the sphere
    arm = br.baxter.arm(ctl_cfg["run"]["arm"])
    taught = teach_from(plain, arm, ctl_cfg)
    # theta_r keeps the tool pose of the contact configuration
    assert np.allclose(arm.fk(taught["theta_r"]), arm.fk(taught["q_hit"]), atol=1e-8)
    ctl = run_config(ctl_cfg, theta_r=taught["theta_r"])
    assert ctl.min_obstacle_distance > 0.0  # controlled: clear all the way
    assert ctl.max_position_error < 1e-3 and plain.max_position_error < 1e-3
    assert ctl.event_counts() == {"velocity_mode": 1}


# ---- configs ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"controller": {"kk": 1}}, r"unknown key \[controller\]\.kk"),
        ({"controler": {}}, r"unknown table \[controler\]"),
        ({"controller": {"k1": "big"}}, r"\[controller\]\.k1 must be a real number"),
        ({"controller": {"k1": -1.0}}, r"\[controller\]\.k1 must be in"),
        ({"trajectory": {"speed": 0}}, r"\[trajectory\]\.speed must be in"),
        ({"trajectory": {"axis": "w"}}, r"\[trajectory\]\.axis must be one of"),
        ({"run": {"q0_deg": [0, 0, 0]}}, r"\[run\]\.q0_deg must be a list of 7"),
        ({"run": {"seed": 1.5}}, r"\[run\]\.seed must be an integer"),
        ({"controller": {"teach": "yes"}}, r"\[controller\]\.teach must be true or false"),
        ({"obstacle": {"radius": 0.1}}, r"\[obstacle\]\.center is required"),
        ({"controller": {"objective": "posture"}}, r"\[controller\]\.theta_r_deg is required"),
        ({"controller": {"kp": 200.0}}, r"\[controller\]\.kp and \.ko"),
        ({"trajectory": {"kind": "point_to_point"}}, r"\[trajectory\]\.goal is required"),
    ],
)
def test_config_errors_name_the_key(data: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        validate(data)


def test_config_defaults_and_toml(tmp_path) -> None:
    cfg = validate({})
    assert cfg["run"]["q0"] == "thesis_start" and cfg["controller"]["k1"] == 0.0 and "obstacle" not in cfg
    p = tmp_path / "e.toml"
    p.write_text('[run]\nname = "x"\n[controller]\nk1 = 2\n')
    assert load_toml(p)["controller"]["k1"] == 2
    p.write_text("[run\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_toml(p)
    with pytest.raises(ConfigError, match="not found"):
        load_toml(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match=r"\[run\]\.q0"):
        run_config({"run": {"q0": "nowhere"}})


def test_shipped_toml_files_are_valid() -> None:
    from importlib.resources import files

    names = [f for f in files("baxter_redundancy.experiments").iterdir() if f.name.endswith(".toml")]
    assert len(names) >= 2
    for f in names:
        validate(__import__("tomllib").loads(f.read_text()), f.name)


def test_run_folder_is_atomic(tmp_path) -> None:
    out = tmp_path / "runs"
    with pytest.raises(RuntimeError), RunFolder(out) as folder:
        (folder.tmp / "half.csv").write_text("x")
        raise RuntimeError("interrupted")
    assert not out.exists() and list(tmp_path.iterdir()) == []
    with RunFolder(out) as folder:
        (folder.tmp / "summary.json").write_text("[1]")
    with pytest.raises(RuntimeError), RunFolder(out) as folder:
        (folder.tmp / "b.txt").write_text("2")
        raise RuntimeError
    # the old complete folder is kept (with the marker and the manifest of what the program wrote)
    assert sorted(p.name for p in out.iterdir()) == [
        ".baxter-redundancy-manifest.json",
        ".baxter-redundancy-run",
        "summary.json",
    ]
    with RunFolder(out) as folder:
        (folder.tmp / "summary.json").write_text("[3]")
    assert (out / "summary.json").read_text() == "[3]"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_run_folder_never_replaces_other_files(tmp_path) -> None:
    """A mistyped --out pointing at a folder of other files is refused, and nothing is touched."""
    other = tmp_path / "thesis"
    other.mkdir()
    (other / "chapter1.tex").write_text("keep me")
    with pytest.raises(ConfigError, match="not a run folder"):
        RunFolder(other)
    assert (other / "chapter1.tex").read_text() == "keep me"
    res = CliRunner().invoke(app, ["track", "--out", str(other), "--duration", "0.1"])
    assert res.exit_code == 2 and "not a run folder" in res.output
    assert [p.name for p in other.iterdir()] == ["chapter1.tex"]


# ---- command line ---------------------------------------------------------------
def test_demo_writes_the_run_folder(tmp_path) -> None:
    out = tmp_path / "demo"
    res = CliRunner().invoke(app, ["demo", "--out", str(out), "--quick", "--all"])  # + the reactive suite
    assert res.exit_code == 0, res.output  # (its time is benchmarks/bench_demo.py's, not a test's)
    summary = json.loads((out / "summary.json").read_text())
    names = [e["name"] for e in summary]
    assert names[:3] == ["singularity_k1_0", "singularity_k1_20", "singularity_k1_100"]
    assert any(n.startswith("obstacle_") for n in names)
    reactive = {c["run"]["name"] for _, _, c in reactive_configs()}
    for e in summary:
        for key in ("name", "k1", "min_w", "max_path_error_m", "min_obstacle_distance_m", "events", "dir"):
            assert key in e
        assert (e["min_obstacle_distance_m"] is None) == e["name"].startswith("singularity")
        header = (out / e["dir"] / "timeseries.csv").read_text().splitlines()[0].split(",")
        assert {"t", "q1", "q7", "x", "y", "z", "w"} <= set(header)
        if e["name"].startswith(("singularity", "obstacle_")):  # the thesis runs
            assert e["max_path_error_m"] < 1e-3
        else:  # the reactive scenes' runs (tests/test_reactive.py checks each method's promise)
            assert e["name"] in reactive or e["name"].rsplit("_", 1)[0] in reactive
    assert (out / "figures" / "reactive_crossing_clearance.png").stat().st_size > 10_000
    assert (out / "figures" / "singularity_w.png").stat().st_size > 10_000
    assert "singularity_k1_100" in res.output and "min w" in res.output


def test_track_from_options_and_errors(tmp_path) -> None:
    out = tmp_path / "t"
    res = CliRunner().invoke(
        app, ["track", "--out", str(out), "--k1", "20", "--duration", "1", "--no-figures"]
    )
    assert res.exit_code == 0, res.output
    (entry,) = json.loads((out / "summary.json").read_text())
    assert entry["k1"] == 20 and entry["max_path_error_m"] < 1e-3
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nk1 = -5\n")
    out2 = tmp_path / "t2"
    res = CliRunner().invoke(app, ["track", "--config", str(bad), "--out", str(out2)])
    assert res.exit_code == 2 and "[controller].k1" in res.output
    assert not out2.exists()


# ---- soak ---------------------------------------------------------------------------
@pytest.mark.slow
def test_soak_one_million_control_steps() -> None:
    """10^6 steps at 1 kHz: 200 turns of a circle; bounded error, no drift, a settled cycle."""
    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    period = 5.0
    circ = Circle(arm.fk(q0), radius=0.1, normal=(0, 0, 1), speed=2 * np.pi * 0.1 / period, duration=1000.0)
    ctl = Controller(arm, Manipulability(), k1=5.0, dt=0.001)
    # one sample per turn; no braking tail, so that every sample is a turn (tested in test_sim)
    res = run(SimulatedBaxter({"left": q0}), ctl, circ, record_every=5000, stop=False)
    assert res.stats["steps"] == 1_000_000 and len(res.t) == 201  # (no wall-clock bound: benchmarks time it)
    # over every step: the circle starts at full speed with the arm at rest, and the
    # acceleration bound (8 rad/s^2) lags the tool by 2.8 mm while it speeds up (t < 0.1 s)
    assert res.max_position_error < 5e-3 and res.max_orientation_error < 5e-3
    assert np.all(res.position_error[1:] < 2e-5) and np.all(res.orientation_error[1:] < 2e-5)
    assert res.stats["rejected_commands"] == 0
    # the full-speed start cannot keep the task direction within the acceleration bound: the
    # loop says so once, at the start, and never again over the million steps
    assert res.event_counts() == {"velocity_mode": 1, "task_infeasible": 1, "task_feasible": 1}
    assert all(e.t < 0.2 for e in res.events)
    # no drift: back at the start point at every turn, the last turns as close as the first
    start = res.T[0, :3, 3]
    gap = np.linalg.norm(res.T[:, :3, 3] - start, axis=1)
    assert gap.max() < 2e-5 and gap[-1] <= gap[1] + 1e-9
    # the null-space motion settles into a periodic cycle (no slow wander of the posture)
    dq = np.linalg.norm(np.diff(res.q, axis=0), axis=1)
    assert dq[-1] < 1e-9 and dq[-1] < 1e-4 * dq[0]
    assert res.min_w > 0.07 and np.all(res.q <= res.upper) and np.all(res.q >= res.lower)


def test_track_obstacle_toml_teaches_and_clears(tmp_path) -> None:
    from importlib.resources import files

    toml = files("baxter_redundancy.experiments") / "obstacle_body_y.toml"
    out = tmp_path / "obs"
    res = CliRunner().invoke(app, ["track", "--config", str(toml), "--out", str(out), "--no-figures"])
    assert res.exit_code == 0, res.output
    (entry,) = json.loads((out / "summary.json").read_text())
    assert entry["min_obstacle_distance_m"] > 0 and entry["max_path_error_m"] < 1e-3
    meta = json.loads((out / entry["dir"] / "meta.json").read_text())
    assert (
        meta["controller"]["objective"]["kind"] == "posture"
        and len(meta["controller"]["objective"]["theta_r"]) == 7
    )


def test_figures_read_results(singularity_runs, tmp_path) -> None:
    from baxter_redundancy.errors import InputError
    from baxter_redundancy.plots.control import (
        figure_joints,
        figure_manipulability,
        figure_obstacle_distance,
        figure_path,
    )

    fig = figure_manipulability(singularity_runs)
    (ax,) = fig.axes
    assert len(ax.lines) == len(singularity_runs)
    assert np.array_equal(ax.lines[-1].get_ydata(), singularity_runs[-1].w)
    assert len(figure_path(singularity_runs[:2]).axes) == 2
    fig = figure_joints(singularity_runs[0])
    assert len(fig.axes[0].lines) == 7 + 2  # joints + the two limits
    fig.savefig(tmp_path / "j.png")
    assert (tmp_path / "j.png").stat().st_size > 10_000
    with pytest.raises(InputError, match="no obstacle"):
        figure_obstacle_distance(singularity_runs[:1])
    with pytest.raises(InputError, match="no results"):
        figure_manipulability([])
