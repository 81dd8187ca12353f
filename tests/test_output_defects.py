"""Issue 18, the output defects: the report's inputs (B, L, O, P), the second arm's caps and
streaming (D), an old run folder that cannot be removed (J), signals during `report` (K).

Each test fails on the code before the fix (checked by running it there); the run folders the
report reads are made here (synthetic runs of the real arm, saved by ``Result.save``), so the
tests need no demo run.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from baxter_redundancy import report as rp
from baxter_redundancy.loop.result import Result
from baxter_redundancy.robots import baxter

SRC = str(Path(__file__).resolve().parents[1] / "src")


# --------------------------------------------------------------------------- helpers
def fake_run(name: str, n: int, side: str = "left", clearance: bool = True) -> Result:
    """A run of ``n`` samples of the real arm (a small joint sweep from thesis_start), not simulated."""
    arm = baxter.arm(side)
    t = np.arange(n) * 0.01
    s = 0.2 * np.sin(np.linspace(0.0, 3.0, n))
    q = arm.pose("thesis_start") + s[:, None] * np.array([1, 0.5, 0, 0.5, 0, 0.5, 0])
    T = arm.fk(q, check_limits=False)
    T_des = T.copy()
    T_des[:, 0, 3] += 1e-4
    w = arm.manipulability(q, check_limits=False) if hasattr(arm, "manipulability") else np.ones(n)
    d = 0.05 + 0.1 * np.cos(np.linspace(0.0, 3.0, n)) if clearance else None
    return Result(
        name=name,
        t=t,
        q=q,
        qdot=np.gradient(q, axis=0) / 0.01,
        T_des=T_des,
        T=T,
        position_error=np.full(n, 1e-4),
        orientation_error=np.zeros(n),
        w=np.asarray(w, dtype=np.float64),
        sigma_min=np.full(n, 0.2),
        condition=np.full(n, 5.0),
        objective=np.full(n, np.nan),
        joint_names=arm.joint_names,
        lower=np.asarray(arm.lower),
        upper=np.asarray(arm.upper),
        velocity_limits=np.asarray(arm.velocity_limits),
        obstacle_distance=d,
        stats={"ok": True, "reason": None, "min_w": float(np.min(w))},
        meta={"config": {"run": {"arm": side, "tool": "hand"}}, "controller": {"k1": 0.0}},
    )


def demo_folder(root: Path, runs: list[Result]) -> Path:
    """A demo-like run folder: summary.json and one folder per run (as write_results lays it out)."""
    root.mkdir(parents=True, exist_ok=True)
    for r in runs:
        r.save(root / r.name)
    summary = [{"name": r.name, "min_w": r.min_w, "dir": r.name} for r in runs]
    (root / "summary.json").write_text(json.dumps(summary))
    return root


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, Path]:
    """A valid demo folder (two short runs), a real search folder (40-degree grid) and an ik folder."""
    from baxter_redundancy.analysis import search as S
    from baxter_redundancy.analysis.selfmotion import self_motion_family

    root = tmp_path_factory.mktemp("inputs")
    demo = demo_folder(root / "demo", [fake_run("a_run", 50), fake_run("b_run", 30, "right", False)])
    arm = baxter.left_arm()
    sj = S.run_search(arm, S.make_grid(arm, 40.0, [0.0]), n_starts=2).to_json()
    (root / "search").mkdir()
    (root / "search" / "search.json").write_text(json.dumps(sj))
    comps = self_motion_family(arm, arm.fk(arm.pose("thesis_start")), rng=0)
    rows = [[i, *c.q[k], c.s[k], c.w[k]] for i, c in enumerate(comps) for k in range(len(c.q))]
    (root / "ik").mkdir()
    head = ",".join(["component", *arm.joint_names, "s_rad", "w"])
    np.savetxt(root / "ik" / "manifold.csv", np.array(rows), delimiter=",", header=head, comments="")
    return {"demo": demo, "search": root / "search", "ik": root / "ik"}


def copy_of(folders: dict[str, Path], tmp_path: Path) -> dict[str, Path]:
    out = {}
    for k, p in folders.items():
        shutil.copytree(p, tmp_path / k)
        out[k] = tmp_path / k
    return out


def report_cli(f: dict[str, Path], out: Path, capsys) -> tuple[int, str]:
    """`report --demo --search --ik --out` in this process: (exit status, stderr)."""
    from baxter_redundancy.cli import main

    args = ["report", "--out", str(out), "--demo", str(f["demo"]), "--search", str(f["search"])]
    args += ["--ik", str(f["ik"])]
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(args)
    return int(e.value.code), capsys.readouterr().err


def one_error(code: int, err: str, *names: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for n in names:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# --------------------------------------------------------------------------- B: report inputs
def test_the_fixture_folders_give_a_report(folders, tmp_path, capsys) -> None:
    code, err = report_cli(folders, tmp_path / "rep", capsys)
    assert code == 0, err
    meta = json.loads((tmp_path / "rep" / "report.json").read_text())
    assert [r["name"] for r in meta["runs"]] == ["a_run", "b_run"]
    assert [r["samples"] for r in meta["runs"]] == [50, 30]


SUMMARY_CASES = [
    ('{"a": 1}', "must be a list of run entries"),
    ('[{"dir": "a_run"}]', "entry 0: has no 'name'"),
    ('[{"name": 3}]', "entry 0: 'name' must be a non-empty string"),
    ('["a_run"]', "entry 0 must be an object"),
    ("[", "is not valid JSON"),
    ("[]", "lists no run"),
    ('[{"name": "a_run", "dir": 7}]', "'dir' must be a string"),
]


@pytest.mark.parametrize("text, what", SUMMARY_CASES)
def test_a_corrupt_summary_json_is_one_line_naming_it(folders, tmp_path, capsys, text, what) -> None:
    # old code: {"a":1} -> AttributeError, no name -> KeyError: tracebacks (exit 1)
    f = copy_of(folders, tmp_path)
    (f["demo"] / "summary.json").write_text(text)
    one_error(*report_cli(f, tmp_path / "rep", capsys), "summary.json", what)
    assert not (tmp_path / "rep").exists()


META_CASES = [
    ("{", "is not valid JSON"),
    ("[]", "must be an object"),
    ('{"name": "a_run"}', "has no 'joint_names'"),
    ("drop:lower", "has no 'lower'"),
    ("set:lower=[1, 2]", "'lower' must be a list of 7 numbers"),
    ('set:events=[{"t": 0}]', "events[0] must be an object with the keys"),
    ("set:config=[]", "'config' must be an object"),
    ('set:config={"run": 5}', "'config'.'run' must be an object"),
    ("set:stats=3", "'stats' must be an object"),
    ('set:config={"run": {"arm": 5}}', "meta.json"),
]


@pytest.mark.parametrize("edit, what", META_CASES)
def test_a_corrupt_meta_json_is_one_line_naming_it(folders, tmp_path, capsys, edit, what) -> None:
    # old code: KeyError / AttributeError / TypeError tracebacks
    f = copy_of(folders, tmp_path)
    p = f["demo"] / "a_run" / "meta.json"
    if edit.startswith(("drop:", "set:")):
        meta = json.loads(p.read_text())
        op, _, rest = edit.partition(":")
        if op == "drop":
            del meta[rest]
        else:
            k, _, v = rest.partition("=")
            meta[k] = json.loads(v)
        p.write_text(json.dumps(meta))
    else:
        p.write_text(edit)
    line = one_error(*report_cli(f, tmp_path / "rep", capsys), what)
    assert "a_run" in line and "meta.json" in line


def _edit_csv(p: Path, how: str) -> None:
    text = p.read_text()
    head, _, body = text.partition("\n")
    if how == "truncated":
        p.write_text(text[: len(text) - 37])
    elif how == "header_only":
        p.write_text(head + "\n")
    elif how == "empty":
        p.write_text("")
    elif how == "renamed":
        p.write_text(head.replace(",q3,", ",joint3,") + "\n" + body)
    elif how == "short_row":
        lines = text.splitlines(keepends=True)
        lines[5] = ",".join(lines[5].split(",")[:9]) + "\n"
        p.write_text("".join(lines))
    elif how == "not_a_number":
        lines = text.splitlines(keepends=True)
        lines[3] = "x" + lines[3][1:]
        p.write_text("".join(lines))
    elif how == "missing":
        p.unlink()


CSV_CASES = [
    ("truncated", "is truncated"),
    ("header_only", "has a header but no rows"),
    ("empty", "is empty"),
    ("renamed", "has no column 'q3'"),
    ("short_row", "row 5 has 9 values, the header names"),
    ("not_a_number", "not a number"),
    ("missing", "is missing"),
]


@pytest.mark.parametrize("how, what", CSV_CASES)
def test_a_corrupt_timeseries_csv_is_one_line_naming_it(folders, tmp_path, capsys, how, what) -> None:
    # old code: a truncated file -> ValueError out of numpy, header-only -> IndexError,
    # renamed column -> KeyError: tracebacks
    f = copy_of(folders, tmp_path)
    _edit_csv(f["demo"] / "a_run" / "timeseries.csv", how)
    line = one_error(*report_cli(f, tmp_path / "rep", capsys), "timeseries.csv", what)
    assert "a_run" in line


def test_a_missing_meta_json_says_it_is_missing_not_cannot_write(folders, tmp_path, capsys) -> None:
    # L: old code said "cannot write <out>: No such file or directory"
    f = copy_of(folders, tmp_path)
    (f["demo"] / "b_run" / "meta.json").unlink()
    line = one_error(*report_cli(f, tmp_path / "rep", capsys), "b_run", "meta.json", "is missing")
    assert "cannot write" not in line


SEARCH_CASES = [
    ("{}", "is an empty object"),
    ("[]", "must be an object"),
    ("[1, 2]", "must be an object"),
    ('"x"', "must be an object"),
    ("drop:histogram", "has no 'histogram'"),
    ("drop:max", "has no 'max'"),
    ('set:max={"w": 1}', "'max': has no 'q'"),
    ('set:joint_maps=[{"joint": 1, "values": [1], "best_w": [], "worst_w": [1]}]', "'best_w' must be"),
    ('set:cases="many"', "'cases' must be a count"),
]


@pytest.mark.parametrize("edit, what", SEARCH_CASES)
def test_a_corrupt_search_json_is_one_line_naming_it(folders, tmp_path, capsys, edit, what) -> None:
    # old code: {} -> KeyError 'max', a list -> AttributeError: tracebacks
    f = copy_of(folders, tmp_path)
    p = f["search"] / "search.json"
    if edit.startswith(("drop:", "set:")):
        s = json.loads(p.read_text())
        op, _, rest = edit.partition(":")
        if op == "drop":
            del s[rest]
        else:
            k, _, v = rest.partition("=")
            s[k] = json.loads(v)
        p.write_text(json.dumps(s))
    else:
        p.write_text(edit)
    one_error(*report_cli(f, tmp_path / "rep", capsys), "search.json", what)


IK_CASES = [
    ("drop:component", "has no column 'component'"),
    ("drop:w", "has no column 'w'"),
    ("drop:left_e1", "names 6 joints"),
    ("header_only", "has a header but no rows"),
    ("truncated", "is truncated"),
]


@pytest.mark.parametrize("edit, what", IK_CASES)
def test_a_corrupt_manifold_csv_is_one_line_naming_it(folders, tmp_path, capsys, edit, what) -> None:
    # old code: no component -> KeyError: a traceback
    f = copy_of(folders, tmp_path)
    p = f["ik"] / "manifold.csv"
    text = p.read_text()
    head = text.partition("\n")[0]
    names = head.split(",")
    if edit.startswith("drop:"):
        i = names.index(edit[5:])
        lines = [",".join(x for j, x in enumerate(ln.split(",")) if j != i) for ln in text.splitlines()]
        p.write_text("\n".join(lines) + "\n")
    elif edit == "header_only":
        p.write_text(head + "\n")
    else:
        p.write_text(text[:-5])
    one_error(*report_cli(f, tmp_path / "rep", capsys), "manifold.csv", what)


# --------------------------------------------------------------------------- P: "dir" leading out
@pytest.mark.parametrize("where", ["../outside", "/etc", "symlink", "symlink_csv", "nested_escape", "."])
def test_a_dir_entry_leading_outside_the_demo_folder_is_refused(folders, tmp_path, capsys, where) -> None:
    # old code followed "dir" anywhere: "../x" read a run outside the folder, "/etc" a traceback
    f = copy_of(folders, tmp_path)
    outside = tmp_path / "outside"
    shutil.copytree(f["demo"] / "a_run", outside)  # a valid run: the old code would read it
    summary = json.loads((f["demo"] / "summary.json").read_text())
    if where == "symlink":
        os.symlink(outside, f["demo"] / "link")
        summary[0]["dir"] = "link"
    elif where == "symlink_csv":
        (f["demo"] / "a_run" / "timeseries.csv").unlink()
        os.symlink(outside / "timeseries.csv", f["demo"] / "a_run" / "timeseries.csv")
    elif where == "nested_escape":
        summary[0]["dir"] = "a_run/../../outside"
    else:
        summary[0]["dir"] = where
    (f["demo"] / "summary.json").write_text(json.dumps(summary))
    line = one_error(*report_cli(f, tmp_path / "rep", capsys))
    assert "outside" in line or "inside the run folder" in line, line
    assert "refused" in line or "must be a folder inside" in line, line
    assert not (tmp_path / "rep").exists()


# --------------------------------------------------------------------------- O: memory
def _big_run_folder(root: Path, blocks: int) -> tuple[Path, int]:
    """A run folder whose timeseries.csv has ``blocks`` x 4096 rows (one block's text repeated)."""
    r = fake_run("big", 4096)
    demo_folder(root, [r])
    csv = root / "big" / "timeseries.csv"
    text = csv.read_text()
    head, _, body = text.partition("\n")
    with open(csv, "w") as fh:
        fh.write(head + "\n")
        for _ in range(blocks):
            fh.write(body)
    return root, blocks * 4096


def test_report_memory_stays_flat_however_many_rows(tmp_path) -> None:
    """Peak memory of reading a 163,840-row run for the page is bounded by the kept frames, not the rows.

    The bound: the frames kept (600 rows of every column, as float64, and their poses (600, 4, 4)
    twice) times 10 for each of the two readings (the run for its page, then as another run's
    partner at 600 times), plus two parse blocks (4096 rows, as text and as floats). The old code
    parsed every row at once: 54 MB of floats for this run (a peak of 139 MB measured for one
    reading), far above it; the streamed readings peak at 7.8 MB.
    """
    root, rows = _big_run_folder(tmp_path / "big", 40)
    ncols = len(open(root / "big" / "timeseries.csv").readline().split(","))
    kept = rp.MAX_FRAMES * (ncols + 2 * 16) * 8
    block = 4096 * (ncols * 8 + len(open(root / "big" / "timeseries.csv").readlines(20000)[1]))
    bound = 2 * 10 * kept + 2 * block
    all_rows = rows * ncols * 8
    assert all_rows > 3 * bound  # the test can tell the two apart
    tracemalloc.start()
    try:
        runs, _ = rp.read_demo_folder(root)
        data = rp.run_data(runs[0])
        other = rp.read_run_folder(root / "big", at_times=np.linspace(0.0, 40.0, rp.MAX_FRAMES))  # a partner
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert data["summary"]["samples"] == rows and data["summary"]["shown"] == rp.MAX_FRAMES
    assert len(other.t) == rp.MAX_FRAMES
    assert peak < bound, (peak, bound)


def test_the_streamed_reading_gives_the_same_page_data_as_the_whole_reading(folders, tmp_path) -> None:
    """Frames, summary and the smallest clearance (over every row) are those of Result.load."""
    root = demo_folder(tmp_path / "d", [fake_run("long", 2500), fake_run("short", 40, clearance=False)])
    # the smallest clearance in a row that thinning drops: read from every row
    csv = root / "long" / "timeseries.csv"
    lines = csv.read_text().splitlines(keepends=True)
    names = lines[0].strip().split(",")
    ci = names.index("obstacle_distance_m")
    dropped = sorted(set(range(2500)) - set(np.round(np.linspace(0, 2499, 600)).astype(int).tolist()))
    k = 1 + dropped[len(dropped) // 2]  # a row that thinning drops (after the header line)
    vals = lines[k].rstrip("\n").split(",")
    vals[ci] = "-0.5"
    lines[k] = ",".join(vals) + "\n"
    csv.write_text("".join(lines))
    runs, _ = rp.read_demo_folder(root)
    for r in runs:
        whole = Result.load(root / r.name)
        a, b = rp.run_data(r), rp.run_data(whole)
        assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert runs[0].min_obstacle_distance == -0.5
    assert len(runs[0].t) == rp.MAX_FRAMES and runs[0].rows == 2500


def test_a_two_arm_partner_read_thinned_is_taken_at_the_runs_own_times(tmp_path) -> None:
    from baxter_redundancy.experiments.report import demo_report

    a, b = fake_run("pair_left", 1500), fake_run("pair_right", 1490, "right")  # braking lengths differ
    for r in (a, b):
        r.meta["config"]["second_arm"] = {"task": "hold"}
    root = demo_folder(tmp_path / "d", [a, b])
    runs, _ = rp.read_demo_folder(root)
    whole = [Result.load(root / n) for n in ("pair_left", "pair_right")]
    new, old = demo_report(runs), demo_report(whole)
    assert json.dumps(new["runs"], sort_keys=True) == json.dumps(old["runs"], sort_keys=True)
    assert new["runs"][0]["arms"][1]["run"] == "pair_right"


# --------------------------------------------------------------------------- J: cannot be removed
def _chattr(flag: str, *paths: Path) -> None:
    subprocess.run(["chattr", flag, *map(str, paths)], check=True, capture_output=True)


def _can_chattr(tmp_path: Path) -> str | None:
    if shutil.which("chattr") is None:
        return "no chattr"
    if os.geteuid() != 0:
        return "chattr +i needs root"
    p = tmp_path / "probe"
    p.write_text("x")
    try:
        _chattr("+i", p)
    except subprocess.CalledProcessError as exc:
        return f"this file system has no immutable flag ({exc.stderr.decode().strip()})"
    _chattr("-i", p)
    p.unlink()
    return None


def _old_folder(path: Path, kind: str = "track") -> Path:
    from baxter_redundancy._io import OutputFolder

    with OutputFolder(path, kind=kind) as out:
        (out.tmp / "run").mkdir()
        (out.tmp / "run" / "timeseries.csv").write_text("t\n0\n")
        (out.tmp / "summary.json").write_text("[]\n")
    return path


def _snapshot(root: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None) for p in sorted(root.rglob("*"))
    }


@pytest.mark.parametrize(
    "what, flag",
    [("run/timeseries.csv", "+i"), ("run", "+i"), ("summary.json", "+a"), (".", "+i")],
)
def test_an_old_run_folder_that_cannot_be_removed_is_refused_before_work(tmp_path, what, flag) -> None:
    # old code: accepted, then moved the old folder to a hidden .NAME.tmp-PID-... without its
    # marker (exit 0), never cleaned
    from baxter_redundancy._io import OutputFolder
    from baxter_redundancy.errors import ConfigError

    why = _can_chattr(tmp_path)
    if why:
        pytest.skip(why)
    old = _old_folder(tmp_path / "out")
    before = _snapshot(tmp_path)
    target = old / what
    _chattr(flag, target)
    try:
        with pytest.raises(ConfigError) as e:
            with OutputFolder(old, kind="track") as out:
                (out.tmp / "new.txt").write_text("new")
        msg = str(e.value)
        assert "cannot be replaced" in msg and ("immutable" in msg or "append-only" in msg), msg
        assert "\n" not in msg
    finally:
        _chattr(flag.replace("+", "-"), target)
    assert _snapshot(tmp_path) == before  # the old folder where it was, whole; nothing hidden beside it


def test_an_old_run_folder_made_unremovable_while_computing_is_kept_in_place(tmp_path) -> None:
    from baxter_redundancy._io import MARKER, OutputFolder, folder_kind
    from baxter_redundancy.errors import ConfigError

    why = _can_chattr(tmp_path)
    if why:
        pytest.skip(why)
    old = _old_folder(tmp_path / "out")
    before = _snapshot(tmp_path)
    target = old / "run" / "timeseries.csv"
    try:
        with pytest.raises(ConfigError, match="cannot be replaced"):
            with OutputFolder(old, kind="track") as out:
                (out.tmp / "new.txt").write_text("new")
                _chattr("+i", target)  # after the check of the place, before the swap
    finally:
        _chattr("-i", target)
    assert _snapshot(tmp_path) == before
    assert folder_kind(old) == "track" and (old / MARKER).exists()


def test_the_cli_refuses_an_unremovable_old_report_folder_in_one_line(tmp_path, capsys) -> None:
    from baxter_redundancy.cli import main

    why = _can_chattr(tmp_path)
    if why:
        pytest.skip(why)
    old = _old_folder(tmp_path / "rep", kind="report")
    before = _snapshot(tmp_path)
    _chattr("+i", old / "summary.json")
    try:
        capsys.readouterr()
        with pytest.raises(SystemExit) as e:
            main(["report", "--out", str(old), "--demo", str(tmp_path / "nope")])
        one_error(
            int(e.value.code), capsys.readouterr().err, "summary.json is immutable", "cannot be replaced"
        )
    finally:
        _chattr("-i", old / "summary.json")
    assert _snapshot(tmp_path) == before


def test_a_read_only_subfolder_is_replaced_by_root_and_refused_otherwise(tmp_path) -> None:
    """Root may remove what a read-only folder holds (so the replacement goes ahead, leaving nothing
    hidden); for anyone else the read-only folder is named before any work."""
    from baxter_redundancy._io import OutputFolder, unremovable_entry
    from baxter_redundancy.errors import ConfigError

    old = _old_folder(tmp_path / "out")
    os.chmod(old / "run", 0o555)
    try:
        if os.geteuid() == 0:
            assert unremovable_entry(old) is None
            with OutputFolder(old, kind="track") as out:
                (out.tmp / "new.txt").write_text("new")
            assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # nothing hidden left
            assert (old / "new.txt").exists() and not (old / "run").exists()
        else:
            with pytest.raises(ConfigError, match="run is a read-only folder"):
                OutputFolder(old, kind="track")
    finally:
        if (old / "run").exists():
            os.chmod(old / "run", 0o755)


# --------------------------------------------------------------------------- K: signals during clean-up
def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _rmtree_interrupted_midway(monkeypatch) -> list[int]:
    """shutil.rmtree that removes one file, then gets a real SIGINT, then goes on."""
    real = shutil.rmtree
    calls: list[int] = []

    def rmtree(path, *a, **k):
        files = [p for p in Path(path).rglob("*") if p.is_file()]
        if files and not calls:
            calls.append(1)
            files[0].unlink()
            os.kill(os.getpid(), signal.SIGINT)  # handled at the next bytecode: mid-removal
            for _ in range(1000):  # give the handler its chance before the real removal
                pass
        return real(path, *a, **k)

    monkeypatch.setattr(shutil, "rmtree", rmtree)
    return calls


def test_sigint_during_the_reports_temporary_demo_removal_leaves_nothing(
    folders, tmp_path, monkeypatch
) -> None:
    # old code: tempfile.TemporaryDirectory's removal cut short by the KeyboardInterrupt: a partly
    # removed baxter-redundancy-report-* folder left in the temporary place
    import tempfile

    from baxter_redundancy.experiments import demo as demo_mod
    from baxter_redundancy.experiments.report import full_report

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    monkeypatch.setattr(demo_mod, "run_demo", lambda out, **kw: shutil.copytree(folders["demo"], out))
    old = signal.signal(signal.SIGINT, _raise_interrupt)
    try:
        calls = _rmtree_interrupted_midway(monkeypatch)
        with pytest.raises(KeyboardInterrupt):
            full_report(None, folders["search"], folders["ik"])
    finally:
        signal.signal(signal.SIGINT, old)
    assert calls == [1]
    assert list(tmp.iterdir()) == []


def test_sigint_during_a_run_folders_clean_up_or_swap_leaves_nothing_half_done(tmp_path, monkeypatch) -> None:
    from baxter_redundancy._io import OutputFolder, folder_kind

    old = signal.signal(signal.SIGINT, _raise_interrupt)
    try:
        # the temporary of a failed run, interrupted while it is removed
        calls = _rmtree_interrupted_midway(monkeypatch)
        with pytest.raises(KeyboardInterrupt):
            with OutputFolder(tmp_path / "a", kind="track") as out:
                for i in range(5):
                    (out.tmp / f"f{i}").write_text("x")
                raise RuntimeError("the run failed")
        assert calls == [1] and list(tmp_path.iterdir()) == []
        # the old folder, interrupted while its entries are removed after the swap
        _old_folder(tmp_path / "b")
        import baxter_redundancy._io as io_mod

        real = io_mod._remove_ours

        def remove_ours(folder):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                pass
            return real(folder)

        monkeypatch.setattr(io_mod, "_remove_ours", remove_ours)
        with pytest.raises(KeyboardInterrupt):
            with OutputFolder(tmp_path / "b", kind="track") as out:
                (out.tmp / "new.txt").write_text("new")
    finally:
        signal.signal(signal.SIGINT, old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]  # no hidden half-removed old folder
    assert folder_kind(tmp_path / "b") == "track" and (tmp_path / "b" / "new.txt").exists()


def test_sigint_at_several_moments_of_report_leaves_no_temporary(folders, tmp_path) -> None:
    """`report` (running the quick demo into a temporary folder) interrupted at 5 moments spread
    over its own measured run time: each ends 130 (or 0 when done first), and neither the
    temporary place nor the output's parent holds anything but a complete report."""
    env = {**os.environ, "PYTHONPATH": SRC, "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    base = [sys.executable, "-m", "baxter_redundancy.cli", "report", "--quick", "--search"]
    base += [str(folders["search"]), "--ik", str(folders["ik"])]

    def start(out: Path) -> subprocess.Popen:
        return subprocess.Popen([*base, "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)  # fmt: skip

    t0 = time.monotonic()
    p = start(tmp_path / "full" / "rep")
    _, err = p.communicate(timeout=900)
    assert p.returncode == 0, err
    full = time.monotonic() - t0
    for i, frac in enumerate((0.35, 0.55, 0.75, 0.9, 0.97)):
        out = tmp_path / f"try{i}" / "rep"
        p = start(out)
        time.sleep(frac * full)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=900)
        assert p.returncode in (0, 130), (frac, p.returncode, err)
        assert "Traceback" not in err, err
        assert list((tmp_path / "tmp").iterdir()) == [], (frac, list((tmp_path / "tmp").iterdir()))
        left = sorted(x.name for x in out.parent.iterdir()) if out.parent.exists() else []
        assert left in ([], ["rep"]), (frac, left)
        if left:
            assert (out / "index.html").exists() and (out / ".baxter-redundancy-manifest.json").exists()


# --------------------------------------------------------------------------- D: the second arm's caps
def _two_arm(first_s: float, second_s: float, dt: float = 0.01, **run: Any) -> dict[str, Any]:
    from baxter_redundancy.experiments import reactive

    base = {name: cfg for name, cfg in reactive._scene_bases().items()}["crossing"]
    cfg = json.loads(json.dumps(base))
    cfg["run"].update({"dt": dt, "name": "pair", **run})
    cfg["trajectory"]["duration"] = first_s
    cfg["second_arm"]["trajectory"]["duration"] = second_s
    return cfg


def test_the_second_arms_duration_is_held_to_the_step_limit() -> None:
    # old code: only the first arm's duration was checked; 3600 s at dt = 1e-5 (3.6e8 steps) ran
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.config import validate
    from baxter_redundancy.loop.runner import MAX_STEPS

    with pytest.raises(ConfigError, match=r"\[second_arm.trajectory\].duration = 3600.0 s 360000000 steps"):
        validate(_two_arm(0.1, 3600.0, dt=1e-5), "cfg")
    with pytest.raises(ConfigError, match=r"\[second_arm.trajectory\].duration = 1e-06 s is shorter"):
        validate(_two_arm(0.1, 1e-6, dt=1e-5), "cfg")
    validate(_two_arm(0.1, MAX_STEPS * 1e-5 / 2, dt=1e-5), "cfg")  # within the limit: accepted


def test_the_second_arms_samples_are_capped_like_the_first_arms(monkeypatch, tmp_path) -> None:
    """A 0.1 s first trajectory and a 6 s second one at dt = 0.01, with the sample cap set to 150:
    the default record_every comes from the longer arm (4), so neither arm records more than the
    cap (and its braking steps); with record_every = 1 every step is streamed to the CSV and the
    Result in memory keeps at most the cap."""
    from baxter_redundancy.experiments import config as C
    from baxter_redundancy.experiments import runner as R

    monkeypatch.setattr(C, "MAX_SAMPLES", 150)
    monkeypatch.setattr(R, "MAX_SAMPLES", 150)
    cfg = C.validate(_two_arm(0.1, 6.0), "cfg")
    assert C.record_every(cfg) == 4  # old code: 1 (from the 0.1 s first trajectory only)
    runs = R.run_experiment(cfg)
    for r in runs:
        braking = round(r.stats.get("stop_time_s", 0.0) / 0.01) + 2
        assert len(r.t) <= 150 + braking, (r.name, len(r.t))
    cfg1 = C.validate(_two_arm(0.1, 6.0, record_every=1), "cfg")
    runs = R.run_experiment(cfg1, stream_to=tmp_path / "pair")
    assert not (tmp_path / "pair").exists()  # the arms' folders are beside it
    for r in runs:
        csv = tmp_path / r.name / "timeseries.csv"
        assert r.timeseries == csv and csv.exists(), r.name  # old code: not streamed at all
        rows = sum(1 for _ in open(csv)) - 1
        if r.t[-1] > 1.0:  # the long arm: the Result keeps at most the cap, the CSV has every step
            assert len(r.t) <= 150 < 600 <= rows
        else:
            assert len(r.t) == rows < 150
        assert r.t[-1] == pytest.approx(float(np.loadtxt(csv, delimiter=",", skiprows=rows)[0]), abs=1e-9)
    long = max(runs, key=lambda r: r.t[-1])
    assert long.t[-1] >= 6.0


def test_a_streamed_two_arm_run_gives_the_unstreamed_runs_results_and_files(tmp_path) -> None:
    from baxter_redundancy.experiments.config import validate
    from baxter_redundancy.experiments.runner import run_experiment

    cfg = validate(_two_arm(1.0, 0.7), "cfg")  # the arms brake at different times
    plain = run_experiment(cfg)
    streamed = run_experiment(cfg, stream_to=tmp_path / "s" / "pair")
    for a, b in zip(plain, streamed, strict=True):
        assert a.name == b.name and len(a.t) == len(b.t)
        for k in Result._SAMPLED:
            x, y = getattr(a, k), getattr(b, k)
            assert (x is None) == (y is None), k
            if x is not None and k != "step_time":  # the compute time: this machine's, run by run
                np.testing.assert_array_equal(x, y, err_msg=k)
        assert a.stats == b.stats and a.events == b.events
        a.save(tmp_path / "p" / a.name)
        b.save(tmp_path / "s" / b.name)  # keeps the streamed CSV
        assert (tmp_path / "p" / a.name / "timeseries.csv").read_bytes() == (
            tmp_path / "s" / b.name / "timeseries.csv"
        ).read_bytes()


def test_track_streams_both_arms_into_their_folders(tmp_path, capsys) -> None:
    from baxter_redundancy._io import MANIFEST
    from baxter_redundancy.cli import main

    def toml(tables: dict[str, Any], prefix: str = "") -> str:
        text = ""
        for name, t in tables.items():
            text += f"[{prefix}{name}]\n" + "".join(
                f"{k} = {json.dumps(v)}\n" for k, v in t.items() if not isinstance(v, dict)
            )
            text += toml({k: v for k, v in t.items() if isinstance(v, dict)}, f"{prefix}{name}.")
        return text

    cfg = _two_arm(0.3, 0.5)
    (tmp_path / "pair.toml").write_text(toml(cfg))
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["track", "-c", str(tmp_path / "pair.toml"), "--out", str(tmp_path / "out"), "--no-figures"])
    assert e.value.code in (0, 3), capsys.readouterr().err
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["pair_left", "pair_right"]
    summary = json.loads((out / "summary.json").read_text())
    listed = json.loads((out / MANIFEST).read_text())["entries"]
    for e_ in summary:
        csv = out / e_["dir"] / "timeseries.csv"
        assert listed[f"{e_['dir']}/timeseries.csv"] == csv.stat().st_size
        r = Result.load(out / e_["dir"])
        assert r.min_obstacle_distance == pytest.approx(e_["min_obstacle_distance_m"], abs=1e-9)
