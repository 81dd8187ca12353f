"""Issue 18, defects B, C, F, H, I, L, M and Q (inputs): every input ends in a documented status with
one line of error (never a traceback, exit 1), outputs are valid JSON, and every name and start is
checked before any computation."""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from tests._cli import cli, cli_process, one_error_line
from tests._cli import xvfb as xvfb_display

import baxter_redundancy as br

SRC = str(Path(__file__).resolve().parents[1] / "src")


_cli = cli
_one_error_line = one_error_line


_run = cli_process


def _error_line(res: subprocess.CompletedProcess) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    return lines[0]


def _validate(data: dict, source: str = "exp.toml") -> dict:
    from baxter_redundancy.experiments.config import validate

    return validate(data, source)


def _config_error(data: dict, source: str = "exp.toml") -> str:
    with pytest.raises(br.ConfigError) as ei:
        _validate(data, source)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


# ---- B. inputs that ended in a traceback ---------------------------------------------------


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--duration", "-1"], "--duration must be a positive finite number of seconds, got -1.0"),
        (["--duration", "nan"], "--duration must be a positive finite number of seconds, got nan"),
        (["--duration", "inf"], "--duration must be a positive finite number of seconds, got inf"),
        (["--name", "a/b"], "--name 'a/b' is not a ROS node name"),
        (["--name", ""], "--name '' is not a ROS node name"),
        (["--name", "x y"], "--name 'x y' is not a ROS node name"),
        (["--ros-master-uri", "http://127.0.0.1:99999"], "(Port out of range 0-65535)"),
        (["--ros-master-uri", "http://127.0.0.1:0"], "(port 0 is not in 1-65535)"),
        (["--ros-master-uri", "http://[::1"], "(Invalid IPv6 URL)"),
        (["--pose", "bogus"], "--pose: unknown pose 'bogus'; known poses: neutral, thesis_start, zeros"),
        (["--rate", "1e9"], "--rate must be a rate in Hz, > 0 and at most 1000, got 1000000000.0"),
        (["--rate", "0"], "--rate must be a rate in Hz, > 0 and at most 1000, got 0.0"),
    ],
)
def test_sim_node_arguments_are_checked_before_connecting(args: list[str], text: str) -> None:
    # old code: a traceback (exit 1) from rospy or urllib (or, without a master, 10 s of waiting
    # and "no ROS master answers" before --duration was looked at)
    line = _one_error_line(_cli("sim-node", *args))
    assert text in line


@pytest.mark.parametrize("uri", ["http://127.0.0.1:99999", "http://h:abc", "ftp://h:11311"])
def test_track_ros_master_uri_is_checked(uri: str, tmp_path: Path) -> None:
    # old code: ValueError "Port out of range 0-65535" (exit 1) for the first two
    out = tmp_path / "t"
    r = _cli("track", "--backend", "ros", "--ros-master-uri", uri, "--duration", "0.1", "--out", str(out))
    line = _one_error_line(r)
    assert f"--ros-master-uri {uri!r} is not a ROS master URI" in line and "1-65535" in line
    assert not out.exists()


def test_track_ros_master_uri_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_MASTER_URI", "http://127.0.0.1:70000")
    line = _one_error_line(
        _cli("track", "--backend", "ros", "--duration", "0.1", "--out", str(tmp_path / "t"))
    )
    assert "$ROS_MASTER_URI 'http://127.0.0.1:70000' is not a ROS master URI" in line


def _stale_display() -> str:
    """An X display number nothing serves (no socket in /tmp/.X11-unix)."""
    for n in range(917, 999):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}"):
            return f":{n}"
    pytest.skip("no free X display number")  # pragma: no cover


def _env(**kw: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL")}
    env.update({k: v for k, v in kw.items() if v is not None})
    return env


def _leftovers(folder: Path, *expected: str) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in expected)


@pytest.mark.parametrize("value", ["bogus", "EGLX"])
@pytest.mark.parametrize("video", [True, False])
def test_mujoco_gl_bogus_is_refused(value: str, video: bool, tmp_path: Path) -> None:
    # old code: RuntimeError "invalid value for environment variable MUJOCO_GL" from `import mujoco`
    args = ["track", "--backend", "mujoco", "--duration", "0.05", "--no-figures", "--out", "t"]
    res = _run([*args, *(["--video"] if video else [])], tmp_path, _env(MUJOCO_GL=value))
    line = _error_line(res)
    assert f"MUJOCO_GL={value!r} is not an OpenGL platform of MuJoCo" in line
    assert _leftovers(tmp_path) == []


def test_stale_display_with_video_renders_off_screen(tmp_path: Path) -> None:
    # old code: mujoco.FatalError from mjr_makeContext (exit 1): GLFW could not open the display
    from baxter_redundancy.mujoco.render import missing

    if missing("egl") and missing("osmesa"):
        pytest.skip("neither EGL nor OSMesa: install libegl1 libgl1 or libosmesa6")
    args = ["track", "--backend", "mujoco", "--video", "--duration", "0.05", "--no-figures", "--out", "t"]
    res = _run(args, tmp_path, _env(DISPLAY=_stale_display()))
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "t" / "run" / "video.mp4").stat().st_size > 0
    assert _leftovers(tmp_path, "t") == []


def test_stale_display_with_glfw_video_is_refused(tmp_path: Path) -> None:
    args = ["track", "--backend", "mujoco", "--video", "--duration", "0.05", "--no-figures", "--out", "t"]
    disp = _stale_display()
    line = _error_line(_run(args, tmp_path, _env(DISPLAY=disp, MUJOCO_GL="glfw")))
    assert f"the X display DISPLAY={disp!r} does not answer" in line and "MUJOCO_GL=egl" in line
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize(
    ("display", "text"),
    [
        ("stale", "does not answer"),
        ("wayland", "WAYLAND_DISPLAY='no-such-wayland-0' does not answer"),
    ],
)
def test_stale_display_with_viewer_is_refused_and_leaves_nothing(
    display: str, text: str, tmp_path: Path
) -> None:
    # old code: "ERROR: could not initialize GLFW", exit 1 from MuJoCo's C code, and the run's
    # temporary folder and a MUJOCO_LOG.TXT left in the current folder
    env = (
        _env(DISPLAY=_stale_display())
        if display == "stale"
        else _env(WAYLAND_DISPLAY="no-such-wayland-0", XDG_RUNTIME_DIR=str(tmp_path))
    )
    args = ["track", "--backend", "mujoco", "--viewer", "--duration", "0.05", "--no-figures", "--out", "t"]
    line = _error_line(_run(args, tmp_path, env))
    assert "--viewer needs a display" in line and text in line and "--video" in line
    assert _leftovers(tmp_path) == []  # no MUJOCO_LOG.TXT, no .t.tmp-* folder


@pytest.fixture()
def display_without_glx() -> Iterator[str]:
    """An Xvfb without the GLX extension (OpenGL): a display that answers but cannot show a window."""
    import shutil

    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        pytest.skip("Xvfb not found (Debian package xvfb)")
    with xvfb_display(xvfb, "-extension", "GLX", screen="640x480x24") as display:
        yield display


def test_display_without_opengl_viewer_refused_video_off_screen(
    display_without_glx: str, tmp_path: Path
) -> None:
    # old code: "ERROR: could not create window", exit 1 from C, MUJOCO_LOG.TXT and the temporary
    # left behind (--viewer); "mujoco.FatalError: gladLoadGL error" (--video)
    from baxter_redundancy.mujoco.render import missing

    env = _env(DISPLAY=display_without_glx)
    args = ["track", "--backend", "mujoco", "--duration", "0.05", "--no-figures"]
    line = _error_line(_run([*args, "--viewer", "--out", "v"], tmp_path, env))
    assert "has no OpenGL (no GLX extension)" in line and "--video" in line
    assert _leftovers(tmp_path) == []
    if missing("egl") and missing("osmesa"):
        return
    res = _run([*args, "--video", "--out", "t"], tmp_path, env)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "t" / "run" / "video.mp4").stat().st_size > 0


def test_display_problem_none_without_and_with_reason() -> None:
    from baxter_redundancy.mujoco.render import display_problem

    saved = {k: os.environ.pop(k, None) for k in ("DISPLAY", "WAYLAND_DISPLAY")}
    try:
        assert display_problem() == "no display: DISPLAY and WAYLAND_DISPLAY are unset"
        os.environ["DISPLAY"] = _stale_display()
        assert "does not answer" in (display_problem() or "")
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null"])
def test_track_config_device_is_refused(path: str) -> None:
    # old code: /dev/zero was read without bound (MemoryError at 2.75 GB)
    if not os.path.exists(path):
        pytest.skip(f"no {path}")
    line = _one_error_line(_cli("track", "-c", path))
    assert f"experiment file {path} is a character device, not a regular file" in line


def test_track_config_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "exp.toml"
    os.mkfifo(fifo)
    line = _one_error_line(_cli("track", "-c", str(fifo)))  # old code: blocked in open() forever
    assert "is a FIFO (named pipe), not a regular file" in line


def test_track_config_too_large_is_refused_unread(tmp_path: Path) -> None:
    from baxter_redundancy.experiments.config import MAX_CONFIG_BYTES

    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(MAX_CONFIG_BYTES + 1)  # sparse: nothing written
    line = _one_error_line(_cli("track", "-c", str(big)))
    assert f"has {MAX_CONFIG_BYTES + 1:,} bytes, more than the {MAX_CONFIG_BYTES:,}" in line
    ok = tmp_path / "ok.toml"  # a normal file still loads
    ok.write_text('[run]\nname = "x"\n' + "#" * 1000 + "\n")
    from baxter_redundancy.experiments.config import load_toml

    assert load_toml(ok)["run"]["name"] == "x"


# ---- C. non-finite values in outputs --------------------------------------------------------


def _strict_json(path: Path) -> object:
    def refuse(token: str) -> None:
        raise AssertionError(f"{path.name} holds {token}: not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_far_obstacle_writes_valid_json_and_documented_csv(tmp_path: Path) -> None:
    # old code: "min_obstacle_distance_m": Infinity in summary.json and meta.json
    cfg = tmp_path / "far.toml"
    cfg.write_text(
        '[run]\nname = "far"\n[trajectory]\nduration = 0.2\n'
        '[[obstacle]]\nshape = "sphere"\ncenter = [0.0, 9.9, 9.9]\nradius = 0.1\n'
    )
    out = tmp_path / "out"
    r = _cli("track", "-c", str(cfg), "--out", str(out), "--no-figures")
    assert r.exit_code == 0, r.output
    summary = _strict_json(out / "summary.json")
    meta = _strict_json(out / "far" / "meta.json")
    assert summary[0]["min_obstacle_distance_m"] is None  # type: ignore[index]
    assert meta["summary"]["min_obstacle_distance_m"] is None  # type: ignore[index]
    # the CSV holds the IEEE token `inf` (no obstacle within the clearance range), read back as inf
    with open(out / "far" / "timeseries.csv") as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(out / "far" / "timeseries.csv", delimiter=",", skiprows=1, ndmin=2)
    d = data[:, names.index("obstacle_distance_m")]
    assert np.isposinf(d).all()
    from baxter_redundancy.loop import Result

    assert np.isposinf(Result.load(out / "far").obstacle_distance).all()  # loaded back


def test_json_text_is_strict_json() -> None:
    from baxter_redundancy._io import json_text, json_value

    value = {
        "a": math.inf,
        "b": np.float64("nan"),
        "c": np.array([1.0, -np.inf, 2.5]),
        "d": (np.int64(3), np.bool_(True), Path("x/y")),
        "e": [{"f": np.float32(0.5)}],
    }
    text = json_text(value)
    assert text.endswith("\n") and "Infinity" not in text and "NaN" not in text
    assert json.loads(text) == {
        "a": None,
        "b": None,
        "c": [1.0, None, 2.5],
        "d": [3, True, "x/y"],
        "e": [{"f": 0.5}],
    }
    assert json_value(1e308) == 1e308
    with pytest.raises(TypeError, match="not JSON-serialisable: object"):
        json_text(object())


def test_csv_writer_documents_and_writes_the_non_finite_tokens(tmp_path: Path) -> None:
    from baxter_redundancy._io import write_csv_rows

    doc = write_csv_rows.__doc__ or ""
    assert "``inf``, ``-inf`` or ``nan``" in doc and "obstacle_distance_m" in doc
    p = tmp_path / "t.csv"
    with open(p, "wb") as fh:
        write_csv_rows(fh, [[1.0, math.inf, -math.inf, math.nan]], ["a", "b", "c", "d"])
    assert p.read_text() == "a,b,c,d\n1,inf,-inf,nan\n"


# ---- F. [second_arm] errors ------------------------------------------------------------------


def test_second_arm_start_errors_name_the_table_and_the_file() -> None:
    # old code: "[run].q0: unknown pose 'bogus'" without the file, after the run had started
    msg = _config_error({"second_arm": {"q0": "bogus"}})
    assert msg.startswith("exp.toml: [second_arm].q0: unknown pose 'bogus'"), msg
    msg = _config_error({"second_arm": {"q0_deg": [0, 0, 0, -50, 0, 0, 0]}})
    assert msg.startswith("exp.toml: [second_arm].q0_deg: joint right_e1 = -50 deg"), msg
    msg = _config_error({"run": {"arm": "right"}, "second_arm": {"q0_deg": [100, 0, 0, 0, 0, 0, 0]}})
    assert msg.startswith("exp.toml: [second_arm].q0_deg: joint left_s0 = 100 deg"), msg
    msg = _config_error({"run": {"q0": "nope"}})
    assert msg.startswith("exp.toml: [run].q0: unknown pose 'nope'"), msg


def test_second_arm_start_error_on_the_command_line(tmp_path: Path) -> None:
    cfg = tmp_path / "sa.toml"
    cfg.write_text('[trajectory]\nduration = 0.1\n[second_arm]\nq0 = "bogus"\n')
    line = _one_error_line(_cli("track", "-c", str(cfg), "--out", str(tmp_path / "o")))
    assert f"error: {cfg}: [second_arm].q0: unknown pose 'bogus'" in line
    assert not (tmp_path / "o").exists()


# ---- H. names checked before any computation ---------------------------------------------------


def _no_run(monkeypatch: pytest.MonkeyPatch) -> None:
    from baxter_redundancy.experiments import runner

    def refuse(*a: object, **k: object) -> None:
        raise AssertionError("the run was computed before its name was checked")

    monkeypatch.setattr(runner, "run_experiment", refuse)


@pytest.mark.parametrize("name", ["figures", "summary.json", "experiment.json"])
def test_reserved_run_name_refused_before_the_run(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # old code: refused by write_results, after the whole run (9.8 s for --name figures)
    _no_run(monkeypatch)
    line = _one_error_line(_cli("track", "--name", name, "--out", str(tmp_path / "o")))
    assert f"[run].name {name!r} is reserved for the run folder's own entries" in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("arm", ["left", "right"])
def test_two_arm_derived_names_checked_before_the_run(
    arm: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # old code: a 128-character name computed both arms fully, then "... (133 characters)"
    _no_run(monkeypatch)
    cfg = tmp_path / "two.toml"
    cfg.write_text(f'[run]\narm = "{arm}"\n[trajectory]\nduration = 0.1\n[second_arm]\ntask = "hold"\n')
    name = "n" * 128
    line = _one_error_line(_cli("track", "-c", str(cfg), "--name", name, "--out", str(tmp_path / "o")))
    n = 128 + 1 + len(arm)
    assert "names the run of each arm '<name>_<arm>'" in line and f"({n} characters)" in line
    assert "shorten [run].name" in line
    assert not (tmp_path / "o").exists()
    # the longest name that fits is accepted
    ok = _validate({"run": {"name": "n" * 122}, "second_arm": {"task": "hold"}})
    from baxter_redundancy.experiments.config import run_names

    assert [len(x) for x in run_names(ok)] == [127, 128]


# ---- I. control, format and separator characters outside ASCII ------------------------------


@pytest.mark.parametrize(
    ("name", "what"),
    [
        ("a\u0085b", "U+0085 is a control character"),
        ("a\u2028b", "U+2028 is a line separator"),
        ("a\u2029b", "U+2029 is a paragraph separator"),
        ("\u202ecod.exe", "U+202E is a format character"),
        ("a\u200bb", "U+200B is a format character"),
        ("a\ufeffb", "U+FEFF is a format character"),
        ("a\ue000b", "U+E000 is a private-use character"),
        ("a\U000e0001b", "U+E0001 is a format character"),
        ("a\udcffb", "U+DCFF is a surrogate (a byte that is not UTF-8)"),  # argv byte 0xff
    ],
)
def test_run_name_refuses_unicode_controls(name: str, what: str, tmp_path: Path) -> None:
    # old code: only ASCII controls (< 32, 127) were refused
    msg = _config_error({"run": {"name": name}})
    assert "[run].name must be one folder name" in msg and what in msg
    line = _one_error_line(_cli("track", "--name", name, "--out", str(tmp_path / "o")))
    assert what in line


def test_run_name_byte_length_and_plain_unicode() -> None:
    from baxter_redundancy.validate import MAX_NAME_BYTES

    msg = _config_error({"run": {"name": "\u00e9" * 112}})  # 112 characters, 224 bytes
    assert f"at most {MAX_NAME_BYTES} bytes in UTF-8, got 112 characters of 224 bytes" in msg
    for fine in ("caf\u00e9 r\u00e9sultat", "\u65e5\u672c\u8a9e", "a\u00a0b", "\u00e9" * 111):
        assert _validate({"run": {"name": fine}})["run"]["name"] == fine


# ---- L. misleading messages ------------------------------------------------------------------


def _closed_port() -> socket.socket:
    """A socket bound to a port of 127.0.0.1 that does not listen: connections are refused."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    return s


def test_unreachable_scheduler_says_so_and_creates_nothing(tmp_path: Path) -> None:
    # old code: "cannot write to ...: Timed out trying to connect" after 30 s, the folder created
    with _closed_port() as s:
        address = f"tcp://127.0.0.1:{s.getsockname()[1]}"
        out = tmp_path / "s"
        line = _one_error_line(_cli("search", "--step", "40", "--scheduler", address, "--out", str(out)))
    assert f"cannot connect to the Dask scheduler at {address}" in line and "cannot write" not in line
    assert not out.exists()


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:99999", "inproc://x", "tcp://:8786"])
def test_malformed_scheduler_refused_before_any_folder(address: str, tmp_path: Path) -> None:
    # old code: ValueError tracebacks (port out of range; inproc: "not enough values to unpack")
    out = tmp_path / "s"
    line = _one_error_line(_cli("search", "--step", "40", "--scheduler", address, "--out", str(out)))
    assert f"--scheduler {address!r} is not an address like tcp://HOST:PORT" in line
    assert not out.exists()


def _parse_limit_message(msg: str) -> tuple[float, float]:
    import re

    m = re.search(r"= (\S+) deg .*the limits are \[(\S+), (\S+)\] deg", msg)
    assert m is not None, msg
    return float(m.group(1)), float(m.group(2))


@pytest.mark.parametrize(("joint", "excess_deg"), [(5, 3e-5), (1, 3e-5), (3, 1e-4), (5, 1e-9 + 1e-5)])
def test_limit_printed_with_the_digits_that_differ(joint: int, excess_deg: float) -> None:
    # old code: "joint left_w1 = -89.9945 deg ... the limits are [-89.9945, ...]"
    from baxter_redundancy.experiments.runner import initial_configuration

    left = br.baxter.left_arm()
    q = np.degrees(left.pose("neutral"))
    q[joint] = math.degrees(left.lower[joint]) - excess_deg
    from baxter_redundancy.robots.arm import LIMIT_SNAP

    assert math.radians(q[joint]) < left.lower[joint] - LIMIT_SNAP  # outside the snap tolerance
    with pytest.raises(br.ConfigError) as ei:
        initial_configuration(left, {"q0_deg": q.tolist()})
    value, lower = _parse_limit_message(str(ei.value))
    assert value < lower  # the printed figures show the value below the limit


def test_joint_limit_error_shows_the_difference() -> None:
    left = br.baxter.left_arm()
    q = left.pose("neutral")
    q[3] = left.lower[3] - 1e-9
    with pytest.raises(br.JointLimitError) as ei:
        left.check(q)
    import re

    m = re.search(r"= (\S+) rad is below the lower limit \[(\S+), ", str(ei.value))
    assert m is not None and float(m.group(1)) < float(m.group(2)), str(ei.value)
    assert "= -0.050000001 rad" in str(ei.value) and "[-0.05, " in str(ei.value)


@pytest.mark.parametrize("objective", ["posture", "joint_limits", "manipulability", "clearance"])
def test_mk_objective_error_suggests_what_mk_accepts(objective: str) -> None:
    # old code: "resolver 'mk' takes objective 'none', 'clearance' ... or 'manipulability'", and
    # the next rule refused 'clearance' (and 'manipulability')
    data = {"controller": {"resolver": "mk", "objective": objective, "theta_r_deg": [0.0] * 7}}
    if objective != "posture":
        del data["controller"]["theta_r_deg"]
    msg = _config_error(data)
    assert f"[controller].objective = {objective!r}: resolver 'mk' takes only objective 'none'" in msg
    assert "'clearance'" not in msg.split("takes")[1]
    assert _validate({"controller": {"resolver": "mk", "objective": "none"}})


def test_qp_objective_error_suggestions_are_accepted() -> None:
    msg = _config_error({"controller": {"resolver": "qp", "objective": "joint_limits"}})
    assert "resolver 'qp' takes objective 'none', 'clearance'" in msg and "'manipulability'" in msg
    for ok in ("none", "clearance", "manipulability"):
        assert _validate({"controller": {"resolver": "qp", "objective": ok}})


@pytest.mark.parametrize("normal", [[1e-300, 0, 0], [0, 1e-200, 0], [1e-7, 0, 0]])
def test_tiny_circle_normal_names_the_key(normal: list[float]) -> None:
    # old code: validated, then "normal must be a finite non-zero 3-vector, got [7.07e-301, ...]"
    # from the trajectory, naming no key
    msg = _config_error({"trajectory": {"kind": "circle", "normal": normal}})
    assert "exp.toml: [trajectory].normal must be a 3-vector of length above 1e-06 (the circle's axis)" in msg
    msg = _config_error(
        {"second_arm": {"task": "trajectory", "trajectory": {"kind": "circle", "normal": normal}}}
    )
    assert "[second_arm.trajectory].normal must be a 3-vector of length above 1e-06" in msg
    assert _validate({"trajectory": {"kind": "circle", "normal": [1e-5, 0, 0]}})


# ---- M. teach only with the posture objective --------------------------------------------------


_SPHERE = {"center": [0.6, 0.2, 0.2], "radius": 0.1}


@pytest.mark.parametrize("objective", ["manipulability", "none", "joint_limits", "clearance"])
def test_teach_without_posture_objective_refused(objective: str) -> None:
    # old code: accepted; the taught theta_r was thrown away and the run reported ok
    msg = _config_error({"controller": {"teach": True, "objective": objective}, "obstacle": _SPHERE})
    assert (
        f"[controller].teach = true teaches theta_r, the posture objective's, but [controller].objective "
        f"is {objective!r}: set objective = 'posture' or remove teach"
    ) in msg


def test_teach_and_theta_r_deg_both_given_refused() -> None:
    msg = _config_error(
        {"controller": {"teach": True, "objective": "posture", "theta_r_deg": [0.0] * 7}, "obstacle": _SPHERE}
    )
    assert "[controller].teach = true and [controller].theta_r_deg are both given" in msg
    ok = _validate({"controller": {"teach": True, "objective": "posture"}, "obstacle": _SPHERE})
    assert ok["controller"]["teach"] is True


# ---- Q. search --dry-run answers -------------------------------------------------------------


@pytest.mark.parametrize(("step", "chunk"), [("0.75", None), ("2", "10")])
def test_search_dry_run_answers_a_grid_over_the_chunk_cap(step: str, chunk: str | None) -> None:
    # old code: "error: --chunk-size 4194304: ... above the maximum 2,000,000 chunks" (exit 2)
    import re

    from baxter_redundancy.analysis import search as S

    args = ["search", "--dry-run", "--step", step, *(["--chunk-size", chunk] if chunk else [])]
    r = _cli(*args)
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "estimated grid time here" in text
    for n in (8, 64, 512):
        assert f"{n} cores" in text
    m = re.search(r"a real run needs --chunk-size (\d+) or more", text)
    assert m is not None, text
    need = int(m.group(1))
    left = br.baxter.left_arm()
    # the exact figure: that chunk size fits the cap, one less does not
    assert S.make_grid(left, float(step), chunk_size=need).n_chunks <= S.MAX_CHUNKS
    with pytest.raises(br.ConfigError, match="above the maximum 2,000,000"):
        S.make_grid(left, float(step), chunk_size=need - 1)
    given = int(chunk) if chunk else S.DEFAULT_CHUNK
    assert f"--chunk-size {given:,} makes" in text and "above the maximum 2,000,000" in text


def test_search_real_run_over_the_chunk_cap_gives_the_exact_chunk_size(tmp_path: Path) -> None:
    from baxter_redundancy.cli.search import min_chunk_size

    out = tmp_path / "s"
    line = _one_error_line(_cli("search", "--step", "2", "--chunk-size", "10", "--out", str(out)))
    from baxter_redundancy.analysis import search as S

    spec = S.make_grid(br.baxter.left_arm(), 2.0, chunk_size=1 << 40)
    assert f"use --chunk-size {min_chunk_size(spec)} or more" in line
    assert not out.exists()


def test_search_dry_run_within_the_cap_says_the_chunks() -> None:
    r = _cli("search", "--dry-run", "--step", "20")
    assert r.exit_code == 0, r.output
    assert "chunks: 8 of --chunk-size 4,194,304 (at most 2,000,000 chunks are allowed)" in " ".join(
        r.output.split()
    )


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--stale-after", "0.5"], "--stale-after need --backend ros"),
        (
            ["--backend", "ros", "--dry-run", "--stale-after", "0"],
            "--stale-after must be a number of seconds",
        ),
        (
            ["--backend", "ros", "--dry-run", "--stale-after", "nan"],
            "--stale-after must be a number of seconds",
        ),
    ],
)
def test_track_stale_after_is_checked(args: list[str], text: str) -> None:
    line = _one_error_line(_cli("track", "--duration", "0.1", *args))
    assert text in line
