"""Issue 8, items 10-13 (inputs): every bad input gets a clear, typed error; far targets and huge
angles give true answers; long IK solves can be interrupted."""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from tests._cli import cli, one_error_line

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.kinematics.ik import IKOptions, ik_many, pose_errors

SRC = str(Path(__file__).resolve().parents[1] / "src")


@pytest.fixture(scope="module")
def left() -> br.Arm:
    return br.baxter.left_arm()


_cli = cli
_one_error_line = one_error_line


# ---- 10. IK: far targets, options, Ctrl-C -----------------------------------------------


@pytest.mark.parametrize("distance", [1e3, 1e155, 1e300])
@pytest.mark.parametrize("position_only", [False, True])
def test_ik_far_target_reports_true_residual(left: br.Arm, distance: float, position_only: bool) -> None:
    # old code: a target 1e155 m away gave position_error 0.0 (the squared cost overflowed to
    # inf, so no attempt was ever recorded as the best)
    T = np.eye(4)
    T[0, 3] = distance
    r = left.ik(T, rng=0, position_only=position_only, max_restarts=3)
    assert not r.success
    dp, th = pose_errors(left, r.q, T)
    assert np.isfinite(r.position_error) and np.isfinite(r.orientation_error)
    assert r.position_error == pytest.approx(float(dp), rel=1e-12)
    assert r.position_error >= distance - 2.0  # the arm reaches ~1.1 m
    assert r.orientation_error == pytest.approx(float(th), abs=1e-9)
    assert np.all(r.q >= left.lower) and np.all(r.q <= left.upper)


def test_ik_many_far_target_reports_true_residual(left: br.Arm) -> None:
    T = np.broadcast_to(np.eye(4), (3, 4, 4)).copy()
    T[:, 1, 3] = [1e10, 1e155, 1e300]
    R = ik_many(left, T, rng=0, max_restarts=2)
    assert not R.success.any()
    np.testing.assert_allclose(R.position_error, [1e10, 1e155, 1e300], rtol=1e-9)


def test_ik_refuses_non_finite_target(left: br.Arm) -> None:
    T = np.eye(4)
    T[2, 3] = np.inf
    with pytest.raises(InputError, match="T_target contains NaN or infinite"):
        left.ik(T)


def test_ik_many_chunking_gives_the_same_answers(left: br.Arm, monkeypatch: pytest.MonkeyPatch) -> None:
    """The Python-level rounds of ik_many (interruptible) equal one round with every attempt."""
    from baxter_redundancy.kinematics import _ik_kernels as K
    from baxter_redundancy.kinematics import ik as ik_module
    from baxter_redundancy.kinematics.ik import _seed_int

    rng = np.random.default_rng(3)
    Ts = left.fk(rng.uniform(left.lower, left.upper, (40, 7)))
    Ts[:5, 0, 3] += 2.0  # unreachable: all restarts used
    monkeypatch.setattr(ik_module, "_MANY_WORK", 25)  # slices of 25 targets, one attempt a round
    R = ik_many(left, Ts, rng=11, max_restarts=30)
    c = left.chain
    Q0 = np.ascontiguousarray(np.broadcast_to(0.5 * (left.lower + left.upper), (40, 7)))
    Qb, infos, ok = Q0.copy(), np.zeros((40, K.INFO_SIZE)), np.zeros(40, dtype=bool)
    states = np.empty(40, dtype=np.uint64)
    K.init_many(_seed_int(11), states, infos, ok)
    left_over = K.solve_many_chunk(
        Ts, Q0, True, c.dh, c.T_flange_tool, c.lower, c.upper, False, 1e-6, 1e-6, 25, 31, 31, 2.0,
        states, Qb, infos, ok,
    )  # fmt: skip
    assert left_over == 0
    np.testing.assert_array_equal(R.success, ok)
    np.testing.assert_array_equal(R.q, Qb)
    np.testing.assert_array_equal(R.restarts, infos[:, K.INFO_ATTEMPTS] - 1)
    assert not R.success[:5].any() and np.all(R.restarts[:5] == 30)


@pytest.mark.parametrize(
    ("field", "value", "rule"),
    [
        ("time_limit", "1", "time_limit must be a positive finite number of seconds or None, got '1'"),
        ("time_limit", float("nan"), "time_limit must be a positive finite number of seconds"),
        ("time_limit", 1j, "time_limit must be a positive finite number of seconds or None, got 1j"),
        ("tol", "1e-6", "tol must be a positive finite number, got '1e-6'"),
        ("tol", True, "tol must be a positive finite number, got True"),
        ("max_step", float("inf"), "max_step must be a positive finite number, got inf"),
        ("max_restarts", 2.5, "max_restarts must be a non-negative integer, got 2.5"),
        ("max_iter", 0, "max_iter must be a positive integer, got 0"),
    ],
)
def test_ik_options_typed_errors(left: br.Arm, field: str, value: object, rule: str) -> None:
    T = left.fk(left.pose("neutral"))
    with pytest.raises(InputError) as ei:
        left.ik(T, **{field: value})
    assert rule in str(ei.value) and "\n" not in str(ei.value)
    with pytest.raises(InputError):
        IKOptions(**{field: value})  # type: ignore[arg-type]


_SLOW_IK = """
import signal, sys, numpy as np, baxter_redundancy as br
signal.signal(signal.SIGINT, signal.default_int_handler)  # (a background job may inherit SIGINT ignored)
arm = br.baxter.left_arm()
T = np.eye(4); T[0, 3] = 5.0  # unreachable: every restart is used
arm.ik(T, rng=0, max_restarts=40)  # compile / load the kernels
print("ready", flush=True)
try:
    arm.ik(T, rng=0, max_restarts=10**12)
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(7)
sys.exit(0)
"""


def _interrupt(cmd: list[str], ready_line: str | None, settle: float) -> tuple[int, str, str, float]:
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        if ready_line is not None:
            assert p.stdout is not None
            assert p.stdout.readline().strip() == ready_line
        time.sleep(settle)
        assert p.poll() is None, "the solve ended before it was interrupted"
        t0 = time.perf_counter()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=120)  # a hang guard: the old code never ended
        return p.returncode, out, err, time.perf_counter() - t0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def test_ik_api_is_interruptible() -> None:
    # old code: one compiled call ran all 10**12 attempts; SIGINT was never seen
    rc, out, _err, _dt = _interrupt([sys.executable, "-c", _SLOW_IK], "ready", 0.5)
    assert rc == 7 and "KeyboardInterrupt" in out  # (how soon is no test's business: any load stretches it)


def test_ik_cli_is_interruptible_exit_130() -> None:
    cmd = [
        sys.executable,
        "-c",
        "import sys; from baxter_redundancy.cli import main; sys.argv[0] = 'baxter-redundancy'; main()",
        "ik", "--pose", "5", "0", "0", "0", "0", "0", "1", "--max-restarts", str(10**12),
    ]  # fmt: skip
    # the CLI prints nothing before it solves: wait 3x what this machine, loaded as it is now, takes
    # to import the CLI and load the IK kernels (a SIGINT during the imports is Python's, not ours)
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    probe = "from baxter_redundancy.cli import main\n" + _SLOW_IK.split('print("ready"')[0]
    subprocess.run([sys.executable, "-c", probe], env=env, check=True, timeout=600)
    startup = time.perf_counter() - t0
    rc, _out, err, _dt = _interrupt(cmd, None, max(4.0, 3.0 * startup))
    assert rc == 130, err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--tol", "nan"], "--tol must be a positive finite number (m and rad), got nan"),
        (["--tol", "0"], "--tol must be a positive finite number (m and rad), got 0.0"),
        (["--max-restarts", "-1"], "--max-restarts must be >= 0, got -1"),
        (["--time-limit", "inf"], "--time-limit must be a positive finite number of seconds, got inf"),
    ],
)
def test_ik_cli_option_errors(args: list[str], text: str) -> None:
    r = _cli("ik", "--pose", "0.5", "0", "0", "0", "0", "0", "1", *args)
    assert text in _one_error_line(r)


# ---- 11. batched manipulability of huge angles ------------------------------------------


def _reference_w(arm: br.Arm, Q: np.ndarray) -> np.ndarray:
    """w from the general kernel at the angles reduced by numpy's (correctly reduced) sin/cos."""
    return arm.state(np.arctan2(np.sin(Q), np.cos(Q)), check_limits=False).w


@pytest.mark.parametrize("scale", [1e6, 1e8, 1e11, 1e15, 1e100, 1e300, -1e300])
def test_batched_w_of_huge_angles(left: br.Arm, scale: float) -> None:
    # old code: relative error 1e-4 at 1e11 rad, 0.6 at 1e15, NaN at 1e300
    rng = np.random.default_rng(5)
    Q = rng.uniform(left.lower, left.upper, (64, 7)) + scale
    Q[::2] *= -1.0
    ref = _reference_w(left, Q)
    wb = left.manipulability(Q, check_limits=False)
    ws = np.array([left.manipulability(q, check_limits=False) for q in Q])
    assert np.isfinite(wb).all()
    np.testing.assert_allclose(wb, ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ws, ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(wb, ws, rtol=1e-9, atol=1e-12)


def test_batched_w_unchanged_in_range(left: br.Arm) -> None:
    rng = np.random.default_rng(6)
    Q = rng.uniform(left.lower, left.upper, (256, 7))
    np.testing.assert_allclose(left.manipulability(Q), left.state(Q).w, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_batched_w_refuses_non_finite(left: br.Arm, bad: float) -> None:
    Q = np.tile(left.pose("neutral"), (4, 1))
    Q[2, 3] = bad
    with pytest.raises(InputError, match=rf"joint left_e1 is {bad!s}.*configuration 2 of the batch.*finite"):
        left.manipulability(Q, check_limits=False)


# ---- 12. search grid: counted, not materialised; clear refusals -------------------------


def test_grid_is_counted_without_materialising(left: br.Arm, monkeypatch: pytest.MonkeyPatch) -> None:
    from baxter_redundancy.analysis import search as S

    spec = S.make_grid(left, 2.0)
    n = spec.n_chunks
    assert n == len(spec.chunks()) and n > 10_000
    monkeypatch.setattr(S.GridSpec, "chunks", lambda self: pytest.fail("chunks() materialised"))
    assert spec.n_chunks == n
    assert S.estimate(spec, sample_evaluations=20_000)["evaluations"] == spec.evaluations
    # the counts are products of per-joint counts
    c = [
        math.floor((u - lo) / math.radians(2.0) + 1e-9) + 1
        for lo, u in zip(left.lower, left.upper, strict=True)
    ]
    assert spec.counts(0).tolist() == c
    assert spec.evaluations == sum(math.prod(spec.counts(o)[1:6].tolist()) for o in range(8))


def test_search_fine_step_is_counted_not_materialised(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    # old code: over a minute and 7 GB, then MemoryError. A dry run answers (issue 18 Q: the chunk
    # size a real run needs); a real run is refused cleanly, before any folder; neither builds
    # the list of chunks.
    from baxter_redundancy.analysis import search as S

    monkeypatch.setattr(S.GridSpec, "chunks", lambda self: pytest.fail("chunks() materialised"))
    r = _cli("search", "--dry-run", "--step", "0.5")
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())
    assert "w evaluations: 184,598,849,736,000" in text and "a real run needs --chunk-size" in text
    line = _one_error_line(_cli("search", "--step", "0.5", "--out", str(tmp_path / "s")))
    assert (
        "--chunk-size 4,194,304" in line and "1.85e+14 w evaluations" in line and "maximum 2,000,000" in line
    )
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--step", "1e-300"], "--step 1e-300 deg: the grid would need about 1e1512 w evaluations"),
        (["--step", "0.01"], "above the maximum 1e+15; use a larger step"),
        (["--step", "nan"], "--step must be a positive finite number of degrees, got nan"),
        (["--step", "-1"], "--step must be a positive finite number of degrees, got -1.0"),
        (["--top", "100000000"], "--top must be between 1 and 1,000"),
        (["--top", "0"], "--top must be between 1 and 1,000 (best and worst configurations kept), got 0"),
        (["--chunk-size", "0"], "--chunk-size must be >= 1, got 0"),
        # was accepted, then ran to the 2,000,000-box cap before refusing
        (["--certify", "--certify-tol", "1e-300"], "--certify-tol 1e-300 is below 1e-12"),
    ],
)
def test_search_cli_refusals(args: list[str], text: str, tmp_path: Path) -> None:
    r = _cli("search", "--dry-run", "--out", str(tmp_path / "s"), *args)
    assert text in _one_error_line(r)
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("kw", "text"),
    [
        ({"step_deg": 1e-300}, "step 1e-300 deg: the grid would need about 1e1512 w evaluations"),
        ({"top_k": 10**8}, "top_k must be between 1 and 1,000, got 100000000"),
        ({"top_k": "10"}, "top_k must be an integer >= 1, got '10'"),
        ({"top_k": 2.5}, "top_k must be an integer >= 1, got 2.5"),
        ({"nbins": 1 << 30}, "nbins must be between 1 and 16,777,216"),
        ({"chunk_size": None}, "chunk_size must be an integer >= 1, got None"),
    ],
)
def test_make_grid_refusals(left: br.Arm, kw: dict, text: str) -> None:
    from baxter_redundancy.analysis.search import make_grid

    with pytest.raises(br.ConfigError) as ei:
        make_grid(left, **kw)
    assert text in str(ei.value)


def test_gridspec_direct_construction_refuses_absurd_step(left: br.Arm) -> None:
    from baxter_redundancy.analysis.search import GridSpec

    with pytest.raises(br.ConfigError, match="the grid would need about 1e"):
        GridSpec("left", "hand", left.joint_names, left.lower, left.upper, left.chain.dh,
                 np.zeros(3), 1e-300, (0.0,))  # fmt: skip


# ---- 13. config ranges, q0 conflicts, degree edge, complex, typed errors ------------------


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ("trajectory", "goal", [1e300, 0.0, 0.0]),
        ("trajectory", "goal", [0.0, 11.0, 0.0]),
        ("trajectory", "goal_rpy_deg", [0.0, 1e300, 0.0]),
        ("trajectory", "goal_rpy_deg", [0.0, 0.0, -400.0]),
        ("trajectory", "points", [[0.5, 0.0, 0.0], [0.0, 0.0, 1e300]]),
        ("trajectory", "normal", [0.0, 0.0, 1e300]),
        ("controller", "theta_r_deg", [0.0, 0.0, 0.0, 1e300, 0.0, 0.0, 0.0]),
        ("controller", "h2", [1.0, 1.0, 1.0, 1e300, 1.0, 1.0, 1.0]),
        ("controller", "gain_bound", [0.5, 1e300]),
        ("run", "q0_deg", [0.0, 0.0, 0.0, 1e300, 0.0, 0.0, 0.0]),
        ("obstacle", "center", [1e300, 0.0, 0.0]),
    ],
)
def test_config_range_checks(table: str, key: str, value: list) -> None:
    from baxter_redundancy.experiments.config import validate

    data: dict = {table: {key: value}}
    if table == "trajectory" and key in ("goal_rpy_deg",):
        data[table].update(kind="point_to_point", goal=[0.5, 0.2, 0.1])
    with pytest.raises(br.ConfigError) as ei:
        validate(data, "cfg")
    msg = str(ei.value)
    # (gain_bound's qdot_h is > 0, an open end: 0 would switch the bound (3.4) off silently)
    assert f"[{table}].{key} entry" in msg and re.search(r"must be in [\[(]", msg) and "\n" not in msg


def test_config_q0_and_q0_deg_conflict() -> None:
    from baxter_redundancy.experiments.config import validate

    with pytest.raises(br.ConfigError, match=r"\[run\].q0 = 'neutral' and \[run\].q0_deg are both given"):
        validate({"run": {"q0": "neutral", "q0_deg": [0.0] * 7}}, "cfg")
    assert validate({"run": {"q0_deg": [0.0] * 7}}, "cfg")["run"]["q0_deg"] == [0.0] * 7


def test_start_exactly_at_a_limit_in_degrees_is_accepted(left: br.Arm) -> None:
    from baxter_redundancy.experiments.runner import initial_configuration

    q_deg = np.degrees(left.pose("neutral"))
    q_deg[3] = np.degrees(left.lower[3])  # e1 lower limit -0.05 rad: radians(degrees(x)) < x
    assert np.radians(q_deg[3]) < left.lower[3]  # the rounding the old code tripped over
    q_deg[1] = np.degrees(left.upper[1]) + 5e-6  # a limit typed to 5 decimals, rounded up
    q0 = initial_configuration(left, {"q0_deg": q_deg.tolist()})
    assert q0[3] == left.lower[3] and q0[1] == left.upper[1]
    # genuinely outside stays an error naming the joint and the limit
    q_deg[3] = np.degrees(left.lower[3] - 1e-5)
    with pytest.raises(
        br.ConfigError, match=r"joint left_e1 = -2.86536 deg \(-0.05001 rad\) is below the lower"
    ):
        initial_configuration(left, {"q0_deg": q_deg.tolist()})
    with pytest.raises(br.JointLimitError):  # the library's check stays strict
        left.check(np.where(np.arange(7) == 3, left.lower - 1e-12, left.pose("neutral")))


@pytest.mark.parametrize("bad", [[0.1j] * 7, np.full(7, 0.5 + 0.0j), [0.0] * 6 + ["a"], [True] * 7])
def test_joint_values_must_be_real_numbers(left: br.Arm, bad: object) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # old code: a ComplexWarning and the imaginary part dropped
        for call in (
            lambda: left.fk(bad),
            lambda: left.manipulability(bad),
            lambda: left.jacobian(np.array([bad, bad], dtype=object) if isinstance(bad, list) else bad),
            lambda: left.check(bad, check_limits=False),
        ):
            with pytest.raises(InputError, match=r"joint configuration must be (real|numeric), got"):
                call()
        T = left.fk(left.pose("neutral")).astype(complex)
        with pytest.raises(InputError, match="T_target must be real, got complex"):
            left.ik(T)
        with pytest.raises(InputError, match="seed must be real"):
            left.ik(T.real, seed=np.zeros(7, dtype=complex))
        with pytest.raises(InputError, match="J must be real"):
            br.manipulability(np.eye(6, 7, dtype=complex))


def test_ellipsoid_volume_wrong_shape() -> None:
    from baxter_redundancy.kinematics.manipulability import ellipsoid_volume

    J = np.eye(6, 7)
    with pytest.raises(InputError, match=r"J must have shape \(\.\.\., m, n\), got shape \(7,\)"):
        ellipsoid_volume(J[0])
    with pytest.raises(InputError, match="unknown axes 3"):
        ellipsoid_volume(J, axes=3)  # type: ignore[arg-type]
    assert ellipsoid_volume(J) == pytest.approx(math.pi**3 / 6)


def test_controller_constructor_typed_errors(left: br.Arm) -> None:
    from baxter_redundancy.control.controller import Controller
    from baxter_redundancy.control.objectives import Manipulability, Posture, WeightedSum

    cases = [
        ({"gain_bound": (0.5,)}, "gain_bound must be a pair (k3, qdot_h) or None, got (0.5,)"),
        ({"gain_bound": "ab"}, "gain_bound must be a pair (k3, qdot_h) or None, got 'ab'"),
        ({"objective": "manip"}, "objective must be an Objective (e.g. Manipulability()"),
        ({"k1": "5"}, "k1 must be a real number, got str '5'"),
        ({"dt": None}, "dt must be a real number, got NoneType None"),
        ({"speed_limits": ["a"] * 7}, "speed_limits must be numeric"),
        ({"speed_limits": [1j] * 7}, "speed_limits must be real"),
    ]
    for kw, text in cases:
        with pytest.raises(br.ConfigError) as ei:
            Controller(left, **kw)
        assert text in str(ei.value), (kw, str(ei.value))
    with pytest.raises(br.ConfigError, match="arm must be an Arm"):
        Controller("left")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="theta_r must be numeric, got 'abc'"):
        Posture("abc")
    with pytest.raises(InputError, match=r"h2 must be a number or 7 numbers, got shape \(3,\)"):
        Posture(np.zeros(7), h2=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="objective weight must be a finite number, got 'x'"):
        WeightedSum([("x", Manipulability())])
    with pytest.raises(InputError, match=r"must be \(weight, Objective\) pairs"):
        WeightedSum([Manipulability()])  # type: ignore[list-item]


# ---- round 2 (re-probe of main) ----------------------------------------------------------


def _sim_cases():
    from baxter_redundancy.sim import SimulatedBaxter

    z = np.zeros(7)
    return [
        (lambda: SimulatedBaxter().step("0.1"), "dt must be numeric, got '0.1'"),
        (lambda: SimulatedBaxter().step(True), "dt must be numeric, got True"),
        (lambda: SimulatedBaxter().step(0.01 + 0j), "dt must be real, got complex"),
        (
            lambda: SimulatedBaxter().step([0.01, 0.01]),
            "dt must be one finite number > 0 (s), got [0.01, 0.01]",
        ),
        (lambda: SimulatedBaxter(timeout="1"), "timeout must be numeric, got '1'"),
        (lambda: SimulatedBaxter(timeout=float("nan")), "timeout must be one finite number > 0 (s), got nan"),
        (lambda: SimulatedBaxter(horizon="1"), "horizon must be numeric, got '1'"),
        (lambda: SimulatedBaxter(horizon=True), "horizon must be numeric, got True"),
        (lambda: SimulatedBaxter().command_velocity("left", "abc"), "qdot must be numeric, got 'abc'"),
        (
            lambda: SimulatedBaxter().command_velocity("left", z + 0.1j),
            "qdot must be real, got complex values [0.1j,",
        ),
        (lambda: SimulatedBaxter().command_velocity("left", [True] * 7), "qdot must be numeric, got [True,"),
        (lambda: SimulatedBaxter().command_velocity("left", z, horizon="0.1"), "horizon must be numeric"),
        (lambda: SimulatedBaxter({"left": [0.1j] * 7}), "joint configuration must be real"),
        (lambda: SimulatedBaxter({"left": ["0"] * 7}), "joint configuration must be numeric"),
    ]


@pytest.mark.parametrize("k", range(14))
def test_simulated_baxter_numeric_arguments_typed(k: int) -> None:
    # old code: raw TypeError / ValueError, or '1' and True accepted as 1.0, or a ComplexWarning
    import warnings

    call, text = _sim_cases()[k]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError) as ei:
            call()
    assert text in str(ei.value) and "\n" not in str(ei.value), str(ei.value)


def test_simulated_baxter_valid_numbers_still_accepted() -> None:
    from baxter_redundancy.sim import SimulatedBaxter

    r = SimulatedBaxter(timeout=np.float32(0.2), horizon=1)
    assert r.timeout == pytest.approx(0.2) and r.horizon == 1.0
    assert r.command_velocity("left", np.full(7, 1, dtype=np.int64) * 0) is True
    r.step(np.float64(0.01))
    assert r.time == pytest.approx(0.01)


def test_trajectory_numeric_arguments_typed(left: br.Arm) -> None:
    import warnings

    from baxter_redundancy.loop import Circle, Line, PointToPoint, Waypoints, run

    q0 = left.pose("neutral")
    T0 = left.fk(q0)
    cases = [
        (lambda: Line.along(left, q0, speed="0.1"), "speed must be numeric, got '0.1'"),
        (lambda: Line.along(left, q0, duration=True), "duration must be numeric, got True"),
        (lambda: Line.along(left, q0, axis=1), "axis must be a string x, y or z"),
        (
            lambda: Line(T0, [0, 0, 0], 0.1, 1.0),
            "direction must be a finite non-zero 3-vector, got [0.0, 0.0, 0.0]",
        ),
        (lambda: PointToPoint(T0, T0, "1"), "duration must be numeric, got '1'"),
        (lambda: PointToPoint(T0.astype(complex), T0, 1.0), "start must be real, got complex"),
        (lambda: Circle(T0, 1j), "radius must be real, got complex values 1j"),
        (lambda: Circle(T0, 0.1, speed=float("inf")), "speed must be one finite number > 0 (m/s), got inf"),
        (
            lambda: Circle(T0, 0.1, normal=np.zeros(3)),
            "normal must be a finite non-zero 3-vector, got [0.0, 0.0, 0.0]",
        ),
        (lambda: Circle(T0, 0.1, normal=["a", 0, 1]), "normal must be numeric"),
        (
            lambda: Circle(T0, 0.1, toward=[0, 0, 2]),
            "toward must not be parallel to normal = [0.0, 0.0, 1.0]",
        ),
        (lambda: Waypoints(T0, [[0.5, 0, 0]], "1"), "durations must be numeric, got '1'"),
        (lambda: Waypoints(T0, [[0.5, 0, 0]], [True]), "durations must be numeric, got [True]"),
        (
            lambda: Waypoints(T0, [[0.5, 0, 0]], [-1.0]),
            "durations[0] must be one finite number > 0 (s), got -1.0",
        ),
        (lambda: Waypoints(T0, [[0.5, 0, 1j]], 1.0), "waypoints[0] must be real, got complex"),
        (lambda: Waypoints(T0, [[0.5, 0, np.nan]], 1.0), "waypoints[0] must be finite, got [0.5, 0.0, nan]"),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for call, text in cases:
            with pytest.raises(br.ConfigError) as ei:
                call()
            assert text in str(ei.value) and "\n" not in str(ei.value), (text, str(ei.value))
    # run(): duration and tolerances are real numbers too ('1' was accepted, '0.1' a raw TypeError)
    from baxter_redundancy.control.controller import Controller
    from baxter_redundancy.sim import SimulatedBaxter

    ctl = Controller(left)
    line = Line.along(left, q0, duration=0.05)
    for kw, text in [
        ({"duration": "1"}, "duration must be numeric, got '1'"),
        ({"position_tolerance": "0.1"}, "position_tolerance must be numeric, got '0.1'"),
        ({"orientation_tolerance": 0.0}, "orientation_tolerance must be one number > 0 (inf allowed) (rad)"),
    ]:
        with pytest.raises(InputError, match=re.escape(text)):
            run(SimulatedBaxter({"left": q0}), ctl, line, **kw)
    assert run(SimulatedBaxter({"left": q0}), ctl, line, orientation_tolerance=math.inf).t[-1] > 0


def test_ik_cli_refuses_non_unit_quaternion() -> None:
    # old code: 0 0 0 2 normalised silently, exit 0
    line = _one_error_line(_cli("ik", "--pose", "0.6", "0.2", "0.2", "0", "0", "0", "2"))
    assert "--pose quaternion (QX QY QZ QW) = [0.0, 0.0, 0.0, 2.0] has norm 2, not 1 (within 0.001)" in line
    r = _cli("ik", "--pose", "0.6", "0.2", "0.4", "0", "0.7071", "0", "0.7071")  # rounded: |q| = 0.99999
    assert r.exit_code == 0 and "solved" in r.output, r.output
    from baxter_redundancy.cli.ik import pose_matrix

    assert np.allclose(pose_matrix((0, 0, 0, 0, 0, 0, 1.0009))[:3, :3], np.eye(3))
    with pytest.raises(InputError, match=r"has norm 1\.0011, not 1"):
        pose_matrix((0, 0, 0, 0, 0, 0, 1.0011))


def test_ik_tolerance_floor(left: br.Arm) -> None:
    # old code: --tol 1e-300 accepted, then NOT REACHED (exit 3)
    line = _one_error_line(_cli("ik", "--pose", "0.6", "0.2", "0.4", "0", "1", "0", "0", "--tol", "1e-300"))
    assert "--tol 1e-300 is below the smallest tolerance 1e-12 (m and rad): below double precision" in line
    for field in ("tol", "tol_rot"):
        with pytest.raises(InputError, match=rf"IK option {field} = 1e-13 is below 1e-12"):
            IKOptions(**{field: 1e-13})
    assert IKOptions(tol=1e-12, tol_rot=1e-12).tol == 1e-12


def test_search_workers_bounded() -> None:
    # old code: --workers 100000 --dry-run exited 0 (a real run would start 100000 processes)
    from baxter_redundancy.cli.search import max_workers

    assert max_workers() == 8 * (os.cpu_count() or 1)
    line = _one_error_line(_cli("search", "--dry-run", "--workers", "100000"))
    assert f"--workers must be between 1 and {max_workers()}" in line and "got 100000" in line
    assert "got 0" in _one_error_line(_cli("search", "--dry-run", "--workers", "0"))
    assert _cli("search", "--dry-run", "--workers", str(max_workers())).exit_code == 0


def test_config_circle_normal_zero_names_the_key() -> None:
    # old code: "normal must be a non-zero 3-vector, got array([0., 0., 0.])" (no key, numpy repr)
    from baxter_redundancy.experiments.config import validate

    with pytest.raises(br.ConfigError) as ei:
        validate({"trajectory": {"kind": "circle", "radius": 0.05, "normal": [0, 0, 0]}}, "cfg")
    assert str(ei.value) == (
        "cfg: [trajectory].normal must be a non-zero 3-vector (the circle's axis), got [0.0, 0.0, 0.0]"
    )
    assert validate({"trajectory": {"kind": "circle", "radius": 0.05, "normal": [0, 0, 2]}}, "cfg")


def test_config_q0_deg_outside_limits_in_file_units(left: br.Arm) -> None:
    # old code: "... rad ...; pass check_limits=False to analyse configurations outside the limits"
    from baxter_redundancy.experiments.runner import initial_configuration

    with pytest.raises(br.ConfigError) as ei:
        initial_configuration(left, {"q0_deg": [0, 0, 0, -2.87, 0, 0, 0]})
    msg = str(ei.value)
    assert msg == (
        "[run].q0_deg: joint left_e1 = -2.87 deg (-0.0500909 rad) is below the lower limit; "
        f"the limits are [{math.degrees(left.lower[3]):.6g}, {math.degrees(left.upper[3]):.6g}] deg"
    )
    assert "check_limits" not in msg and "-2.86479" in msg
    with pytest.raises(br.ConfigError, match=r"\[run\].q0_deg: joint left_s0 = 100 deg .* above the upper"):
        initial_configuration(left, {"q0_deg": [100, 0, 0, 0, 0, 0, 0]})
