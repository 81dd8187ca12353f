"""The global manipulability search (issue 4): grid, exactness, resume, refinement, Dask, CLI."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import baxter_redundancy as br
from baxter_redundancy.analysis import search as S
from baxter_redundancy.cli import app

VOLATILE = {
    "seconds",
    "seconds_grid",
    "seconds_refine",
    "evaluations_per_second",
    "backend",
    "chunks_resumed",
}


def stable(d: object) -> object:
    """search.json without timings and backend names."""
    if isinstance(d, dict):
        return {k: stable(v) for k, v in d.items() if k not in VOLATILE}
    if isinstance(d, list):
        return [stable(v) for v in d]
    return d


def narrowed(arm: br.Arm, rng: np.random.Generator) -> br.Arm:
    """The arm with random sub-intervals of its joint limits (a random sub-grid)."""
    lo, hi = np.array(arm.lower), np.array(arm.upper)
    a = rng.uniform(lo, lo + 0.5 * (hi - lo))
    b = rng.uniform(a + 0.25 * (hi - a), hi)
    return replace(arm, chain=replace(arm.chain, lower=a, upper=b))


def plain(arm: br.Arm, spec: S.GridSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every grid configuration (N, 7), its w by the general per-configuration kernel,
    and the mask of those with joints 1 and 7 at their first grid value."""
    Qs, first = [], []
    for o in range(len(spec.offsets)):
        vals = spec.values(o)
        Q = np.stack(np.meshgrid(*vals, indexing="ij"), axis=-1).reshape(-1, 7)
        Qs.append(Q)
        first.append((Q[:, 0] == vals[0][0]) & (Q[:, 6] == vals[6][0]))
    Q = np.concatenate(Qs)
    return Q, arm.state(Q).w, np.concatenate(first)


# --------------------------------------------------------------------------- grid
def test_grid_definition_and_exact_count(left: br.Arm) -> None:
    spec = S.make_grid(left)
    assert [round(math.degrees(o), 9) for o in spec.offsets] == [0, 2.5, 5, 7.5, 10, 12.5, 15, 17.5]
    for o, off in enumerate(spec.offsets):
        for j, v in enumerate(spec.values(o)):
            k = np.arange(len(v))
            np.testing.assert_allclose(v, left.lower[j] + off + k * spec.step, atol=1e-15)
            assert v[-1] <= left.upper[j]
            assert left.lower[j] + off + len(v) * spec.step > left.upper[j]  # no value missing
    # The thesis's estimate is 8 x the offset-0 grid; the offsets shrink some joints' grids.
    assert spec.cases_offset0_estimate == S.THESIS_CASES == 410_572_800
    assert spec.cases == 325_766_700
    assert spec.cases == sum(int(np.prod(spec.counts(o))) for o in range(8))
    assert spec.evaluations == sum(int(np.prod(spec.counts(o)[1:6])) for o in range(8))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"step_deg": 0.0}, "positive"),
        ({"step_deg": -5.0}, "positive"),
        ({"step_deg": float("nan")}, "positive"),
        ({"offsets_deg": [20.0]}, r"outside \[0, step\)"),
        ({"offsets_deg": [-1.0]}, r"outside \[0, step\)"),
        ({"offsets_deg": []}, "at least one"),
        ({"top_k": 0}, "top_k"),
    ],
)
def test_bad_arguments(left: br.Arm, kwargs: dict, match: str) -> None:
    with pytest.raises(br.ConfigError, match=match):
        S.make_grid(left, **kwargs)


def test_cli_bad_arguments_fail_before_work(tmp_path: Path) -> None:
    runner = CliRunner()
    for args, msg in [
        (["--step", "0"], "positive"),
        (["--offsets", "0 25"], "outside [0, step)"),
        (["--arm", "middle"], "unknown arm"),
        (["--offsets", "a,b"], "--offsets"),
        (["--workers", "2", "--scheduler", "tcp://x:1"], "not both"),
        (["--scheduler", "localhost"], "tcp://HOST:PORT"),
        (["stray"], "unexpected arguments"),
    ]:
        out = tmp_path / "o"
        r = runner.invoke(app, ["search", "--out", str(out), *args])
        assert r.exit_code == 2, r.output
        assert msg in r.output
        assert not out.exists()


# --------------------------------------------------------------------------- exactness
def test_grid_extremes_equal_plain_evaluation(left: br.Arm, rng: np.random.Generator) -> None:
    for brute in (False, True):
        arm = narrowed(left, rng)
        spec = S.make_grid(arm, 30.0, [0.0, 11.0], brute_force=brute, top_k=5, chunk_size=3000)
        res = S.run_search(arm, spec, refine=False)
        Q, w, first = plain(arm, spec)
        assert res.cases == len(w)
        assert res.max.w == pytest.approx(w.max(), rel=1e-12)
        assert res.min.w == pytest.approx(w.min(), rel=1e-12, abs=1e-18)
        assert arm.state(res.max.q).w == pytest.approx(w.max(), rel=1e-12)
        assert arm.state(res.min.q).w == pytest.approx(w.min(), rel=1e-12, abs=1e-18)
        # Top-k: of all configurations (brute force), of distinct joints 2-6 (reduced).
        wk = w if brute else w[first]
        np.testing.assert_allclose([e.w for e in res.top_max], np.sort(wk)[::-1][:5], rtol=1e-12)
        np.testing.assert_allclose([e.w for e in res.top_min], np.sort(wk)[:5], rtol=1e-12, atol=1e-18)
        assert res.hist_counts.sum() == len(w)
        assert res.mean_w == pytest.approx(w.mean(), rel=1e-10)
        # Per-joint maps: best w with joint j fixed at each value.
        for j, m in enumerate(res.joint_maps):
            for x, b in zip(m.values[:4], m.best[:4], strict=True):
                assert b == pytest.approx(w[np.isclose(Q[:, j], x, atol=1e-12)].max(), rel=1e-12)


def test_reduced_search_equals_brute_force(left: br.Arm, rng: np.random.Generator) -> None:
    """w depends only on joints 2-6: the reduced search equals brute force on random sub-grids."""
    for tool in ("hand", "electric_gripper", "gripper"):  # brute force uses the tool point
        arm = narrowed(br.baxter.arm(str(rng.choice(["left", "right"])), tool=tool), rng)
        step = float(rng.uniform(25.0, 45.0))
        offs = sorted(set(np.round(rng.uniform(0, step, 2), 3).tolist()))
        kw = {"top_k": 3, "chunk_size": 5000, "nbins": 512}
        r = S.run_search(arm, S.make_grid(arm, step, offs, **kw), refine=False)
        b = S.run_search(arm, S.make_grid(arm, step, offs, brute_force=True, **kw), refine=False)
        assert r.cases == b.cases and b.evaluations == b.cases > r.evaluations
        assert r.max.w == pytest.approx(b.max.w, rel=1e-12)
        assert r.min.w == pytest.approx(b.min.w, rel=1e-10, abs=1e-17)
        np.testing.assert_allclose(r.max.q[1:6], b.max.q[1:6], atol=1e-12)
        assert r.mean_w == pytest.approx(b.mean_w, rel=1e-12)
        # Histograms agree up to values within rounding of a bin edge.
        assert r.hist_counts.sum() == b.hist_counts.sum()
        assert np.abs(np.cumsum(r.hist_counts - b.hist_counts)).max() <= 1e-6 * b.cases
        for mr, mb in zip(r.joint_maps, b.joint_maps, strict=True):
            np.testing.assert_allclose(mr.values, mb.values, atol=1e-15)
            np.testing.assert_allclose(mr.best, mb.best, rtol=1e-12)
            np.testing.assert_allclose(mr.worst, mb.worst, rtol=1e-9, atol=1e-17)


# --------------------------------------------------------------------------- resume
def test_resume_after_interruption_gives_identical_answer(left: br.Arm, tmp_path: Path) -> None:
    spec = S.make_grid(left, 25.0, [0.0, 5.0, 12.5], top_k=4, chunk_size=4000)
    n_chunks = len(spec.chunks())
    assert n_chunks > 10
    ref = S.run_search(left, spec, out_dir=tmp_path / "ref")

    seen = []

    def stop_after_4(p: S.Progress) -> None:
        seen.append(p.chunks_done)
        if p.chunks_done >= 4:
            raise S.SearchInterrupted("killed")

    out = tmp_path / "run"
    with pytest.raises(S.SearchInterrupted):
        S.run_search(left, spec, out_dir=out, refine=False, progress=stop_after_4)
    ck = next((out / "checkpoints").iterdir())
    assert len(list(ck.glob("chunk_*.npz"))) == 4
    assert not list(ck.glob(".*tmp")) and not (out / "search.json").exists()
    # A second interruption, then the rest.
    seen.clear()

    def stop_after_9(p: S.Progress) -> None:
        if p.chunks_done >= 9:
            raise S.SearchInterrupted("killed again")

    with pytest.raises(S.SearchInterrupted):
        S.run_search(left, spec, out_dir=out, refine=False, progress=stop_after_9)
    res = S.run_search(left, spec, out_dir=out)
    assert res.chunks_resumed == 9
    assert stable(res.to_json()) == stable(ref.to_json())
    # Another grid (other arguments) does not reuse these checkpoints.
    other = S.make_grid(left, 25.0, [0.0, 5.0], top_k=4, chunk_size=4000)
    assert S.run_search(left, other, out_dir=out, refine=False).chunks_resumed == 0


# --------------------------------------------------------------------------- refinement
@pytest.fixture(scope="module")
def default_result() -> S.SearchResult:
    arm = br.baxter.left_arm()
    return S.run_search(arm, S.make_grid(arm))


def test_refined_max_is_a_stationary_point_above_the_grid(default_result: S.SearchResult) -> None:
    arm = br.baxter.left_arm()
    res = default_result
    rm = res.refined_max
    assert rm is not None
    assert rm.best.w >= res.max.w >= max(e.w for e in res.top_max)
    assert rm.best.w >= res.hist_edges[np.flatnonzero(res.hist_counts)[-1]]  # >= every grid value
    q = rm.best.q
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
    st = arm.state(q, gradient=True)
    assert st.w == pytest.approx(rm.best.w, rel=1e-12)
    xi = st.xi
    at_lo, at_hi = np.isclose(q, arm.lower, atol=1e-9), np.isclose(q, arm.upper, atol=1e-9)
    free = ~(at_lo | at_hi)
    assert np.abs(xi[free]).max() < 1e-6  # stationary in the free joints
    assert np.all(xi[at_lo] <= 1e-6) and np.all(xi[at_hi] >= -1e-6)  # KKT on active limits
    assert rm.projected_gradient < 1e-6
    assert rm.agreement >= 2 and len(rm.starts) >= 2
    # Random perturbations within the limits never beat it.
    rng = np.random.default_rng(3)
    P = np.clip(q + rng.normal(scale=1e-3, size=(200, 7)), arm.lower, arm.upper)
    assert arm.manipulability(P).max() <= rm.best.w * (1 + 1e-12)
    assert 0.13 < rm.best.w < 0.15


def test_refined_min_is_singular_within_limits(default_result: S.SearchResult) -> None:
    arm = br.baxter.left_arm()
    rn, sing = default_result.refined_min, default_result.singularity
    assert rn is not None and sing is not None
    q = rn.best.q
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
    assert arm.state(q).w < 1e-12
    assert rn.best.w <= default_result.min.w
    J = arm.jacobian(q)
    u = sing.lost_direction
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert np.linalg.norm(J.T @ u) < 1e-10  # no joint velocity moves the tool along u
    assert np.linalg.norm(J @ sing.null_motion) < 1e-10
    assert sing.kind and sing.description
    assert sing.lost_linear**2 + sing.lost_angular**2 == pytest.approx(1.0)


def test_default_search_json(default_result: S.SearchResult) -> None:
    d = json.loads(json.dumps(default_result.to_json()))
    assert d["cases"] == 325_766_700 and d["thesis_cases_estimate"] == 410_572_800
    for key in ("max", "min", "refined_max", "refined_min"):
        assert len(d[key]["q"]) == 7
        assert d[key]["volume"] == pytest.approx(br.ball_volume(6) * d[key]["w"])
    assert d["seconds"] > 0
    assert d["refined_max"]["certificate"]["candidates"] >= 2


# --------------------------------------------------------------------------- dask
def test_dask_local_cluster_gives_identical_results(left: br.Arm, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    spec = S.make_grid(left, 30.0, [0.0, 7.5], top_k=3, chunk_size=3000)
    local = S.run_search(left, spec, refine=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        res = S.run_search(left, spec, out_dir=tmp_path, refine=False, scheduler=cluster.scheduler_address)
    assert res.backend.startswith("dask")
    assert stable(res.to_json()) == stable(local.to_json())


# --------------------------------------------------------------------------- CLI
def test_cli_search_writes_results_and_figures(tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "out"
    r = runner.invoke(
        app, ["search", "--step", "40", "--offsets", "0", "10", "--top", "3", "--out", str(out)]
    )
    assert r.exit_code == 0, r.output
    d = json.loads((out / "search.json").read_text())
    assert {"cases", "max", "min", "refined_max", "refined_min", "seconds"} <= set(d)
    assert d["offsets_deg"] == [0.0, 10.0] and d["step_deg"] == pytest.approx(40.0)
    assert d["refined_max"]["w"] >= d["max"]["w"]
    for name in ("histogram.png", "joint_maps.png", "postures.png"):
        assert (out / name).stat().st_size > 1000
    assert "refined max" in r.output and "cases" in r.output
    assert not list(out.glob(".*tmp*"))
    r = runner.invoke(app, ["search", "--dry-run", "--out", str(tmp_path / "dry")])
    assert r.exit_code == 0, r.output
    assert "325,766,700" in r.output and "estimated" in r.output
    assert not (tmp_path / "dry").exists()


def test_docstring_example() -> None:
    import doctest

    result = doctest.testmod(S, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0
