"""`demo` and `track`: an error during a run is the one line the command leaves, and a `--pose` that is
not one of the arm's named poses is refused (exit status 2, naming the arm's poses)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console
from tests._cli import cli, cli_process, one_error_line

from baxter_redundancy.errors import ConfigError


def test_an_error_inside_the_progress_bar_leaves_no_frame_of_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """The bar of `demo` and `track` (captured output: rich prints the last frame when it stops): an
    error raised while it shows takes it away, so nothing but the error is printed; without an error
    the final frame stays."""
    import baxter_redundancy.cli.demo as D

    def shown(fail: bool) -> str:
        buf = io.StringIO()
        monkeypatch.setattr("rich.progress.get_console", lambda: Console(file=buf, width=80))
        with pytest.raises(ConfigError) if fail else _nothing():
            with D._progress() as bar:
                task = bar.add_task("a_run_name", total=10)
                bar.update(task, completed=3)
                if fail:
                    raise ConfigError("bad")
        return buf.getvalue()

    assert shown(fail=True) == ""
    assert "a_run_name" in shown(fail=False)


class _nothing:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def test_track_an_error_during_the_run_is_one_line(tmp_path: Path) -> None:
    """A MuJoCo run whose start touches the ball fails when the backend opens, after the bar has started:
    stdout stays empty (before: the bar's first frame), stderr is the one error line, status 2."""
    pytest.importorskip("mujoco")
    cfg = tmp_path / "touch.toml"
    cfg.write_text(
        '[run]\nname = "touch"\n[trajectory]\nduration = 0.2\n[controller]\nk1 = 5.0\n'
        '[obstacle]\ncenter = [0.3, 0.0, 0.0]\nradius = 0.3\nframe = "base"\n'
    )
    r = cli_process(
        ["track", "-c", str(cfg), "--backend", "mujoco", "--no-figures", "--out", str(tmp_path / "out")],
        tmp_path,
    )
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "start in contact" in lines[0], r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("pose", ["thesis_start", "neutral"])
def test_track_a_pose_the_arm_does_not_have_is_refused(tmp_path: Path, pose: str) -> None:
    """`--pose thesis_start` for the Panda used to run from the Panda's own default start, silently."""
    out = tmp_path / "out"
    line = one_error_line(cli("track", "--robot", "panda", "--pose", pose, "--no-figures", "--out", str(out)))
    assert f"unknown pose {pose!r}" in line and "known poses: ready" in line, line
    assert not out.exists()


def test_track_a_pose_the_arm_has_passes_the_check() -> None:
    """The Panda's own pose, and any Baxter pose (the config checks Baxter's), pass; no option, no check."""
    from baxter_redundancy.cli.demo import check_pose
    from baxter_redundancy.experiments.config import validate

    panda = validate({"robot": {"name": "panda"}, "run": {"q0": "ready"}}, "test")
    check_pose(panda, "ready")
    check_pose(validate({}, "test"), "thesis_start")
    check_pose(validate({"robot": {"name": "panda"}}, "test"), None)
    with pytest.raises(ConfigError, match="unknown pose 'zeros' for panda; known poses: ready"):
        check_pose(validate({"robot": {"name": "panda"}}, "test"), "zeros")


def test_demo_has_no_pose_option(tmp_path: Path) -> None:
    """`demo --robot panda --pose ...` is one line too (the demo's starts are computed, not chosen)."""
    r = cli_process(
        ["demo", "--robot", "panda", "--pose", "thesis_start", "--out", str(tmp_path / "o")], tmp_path
    )
    assert r.returncode == 2 and r.stdout == "", r.stdout
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "--pose" in lines[0], r.stderr
