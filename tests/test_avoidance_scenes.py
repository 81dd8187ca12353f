"""The benchmark's scene generator keeps its promises on every scene of a seed, and the scoring
measures what it says (experiments/avoidance.py)."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from baxter_redundancy.errors import InputError
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import CAPSULE_NAMES, link_capsules, sphere_distance
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()
N_CHECKED = A.N_SCENES  # every scene of the benchmark's seed


@pytest.fixture(scope="module")
def scenes() -> list[A.AvoidanceScene]:
    return A.generate_scenes(N_CHECKED, seed=A.SEED, arm=ARM)


@pytest.fixture(scope="module")
def uncontrolled_runs(scenes: list[A.AvoidanceScene]) -> list[A.SceneRun]:
    return [A.run_scene(ARM, s, A.uncontrolled) for s in scenes]


def _pair_distances(q: np.ndarray, c: np.ndarray, R: float) -> np.ndarray:
    """(N, K) signed link-sphere distances by the library's distance function (an independent path
    from the generator's own segment arithmetic)."""
    return sphere_distance(ARM, q, c, R, frame="body", check_limits=False)


def test_scene_shapes_and_ranges(scenes: list[A.AvoidanceScene]) -> None:
    kinds = {s.kind for s in scenes}
    assert kinds == {"line", "circle"}
    counts = np.array([len(s.radii) for s in scenes])
    assert counts.min() == 1 and counts.max() == 5
    assert set(np.unique(counts)) == {1, 2, 3, 4, 5}
    for s in scenes:
        assert np.allclose(s.q0, ARM.pose("thesis_start"))
        assert s.centers.shape == (len(s.radii), 3)
        assert np.all((s.radii >= A.SPHERE_RADIUS[0]) & (s.radii <= A.SPHERE_RADIUS[1]))
        assert np.isclose(np.linalg.norm(s.direction), 1.0)
        if s.kind == "circle":
            assert A.CIRCLE_RADIUS[0] <= s.circle_radius <= A.CIRCLE_RADIUS[1]
            assert abs(s.direction @ s.toward) < 1e-12


def test_spheres_clear_of_the_start(scenes: list[A.AvoidanceScene]) -> None:
    for s in scenes:
        for c, R in zip(s.centers, s.radii, strict=True):
            d = _pair_distances(s.q0, c, float(R))
            assert d.min() >= A.START_CLEARANCE, (s.index, d.min())


def test_spheres_on_the_swept_volume_and_clear_of_the_path(
    scenes: list[A.AvoidanceScene], uncontrolled_runs: list[A.SceneRun]
) -> None:
    path = [CAPSULE_NAMES.index(k) for k in A.PATH_LINKS]
    for s, run in zip(scenes, uncontrolled_runs, strict=True):
        assert run.position_error.max() < A.PATH_TOLERANCE, s.index
        assert not any(kind in A.LIMIT_EVENTS for _, kind, _ in run.events), s.index
        for c, R in zip(s.centers, s.radii, strict=True):
            d = _pair_distances(run.q, c, float(R))  # (N + 1, K)
            # the uncontrolled arm's links go at least MIN_DEPTH deep into every sphere
            assert d.min() <= -A.MIN_DEPTH + 1e-12, (s.index, d.min())
            # the links the tool pose fixes stay PATH_CLEARANCE away along the whole path
            assert d[:, path].min() >= A.PATH_CLEARANCE, (s.index, d[:, path].min())


def test_the_tool_path_fixes_the_wrist_and_hand() -> None:
    """Why PATH_LINKS: two postures with the same tool pose have the same wrist and hand capsules
    (up to the 1 cm w1 offset at the wrist's near end)."""
    from baxter_redundancy.geometry import teach_posture

    q = ARM.pose("thesis_start")
    c = link_capsules(ARM, q, frame="body").b[3] + [0.0, 0.05, 0.05]
    moved = teach_posture(ARM, q, c, 0.05, clearance=0.1, frame="body").theta_r
    assert np.abs(moved - q).max() > 0.1  # a real self-motion
    a, b = (link_capsules(ARM, x, frame="body") for x in (q, moved))
    hand = CAPSULE_NAMES.index("hand")
    wrist = CAPSULE_NAMES.index("wrist")
    assert np.allclose(a.a[hand], b.a[hand], atol=1e-7) and np.allclose(a.b[hand], b.b[hand], atol=1e-7)
    assert np.allclose(a.b[wrist], b.b[wrist], atol=1e-7)
    assert np.linalg.norm(a.a[wrist] - b.a[wrist]) <= 2 * 0.0101


def test_scenes_are_seeded_and_independent_of_the_count(scenes: list[A.AvoidanceScene]) -> None:
    again = A.generate_scenes(5, seed=A.SEED, arm=ARM)
    for s, t in zip(scenes[:5], again, strict=True):
        assert s.to_dict() == t.to_dict()
    other = A.generate_scene(0, seed=A.SEED + 1, arm=ARM)
    assert other.to_dict() != scenes[0].to_dict()
    with pytest.raises(InputError, match="n must be an integer"):
        A.generate_scenes(0)


def test_score_measures_penetration_path_error_and_limits(
    scenes: list[A.AvoidanceScene], uncontrolled_runs: list[A.SceneRun]
) -> None:
    s, run = scenes[0], uncontrolled_runs[0]
    sc = A.score(ARM, s, run)
    assert sc.penetration and not sc.success  # the uncontrolled arm hits, by construction
    assert sc.min_clearance <= -A.MIN_DEPTH
    per = np.min([_pair_distances(run.q, c, float(R)).min() for c, R in zip(s.centers, s.radii, strict=True)])
    assert sc.min_clearance == pytest.approx(per, abs=1e-12)
    assert sc.max_path_error == pytest.approx(run.position_error.max())
    assert sc.limits_ok
    # a command past a speed cap fails the limit criterion even where nothing else is wrong
    fast = run._replace(qdot=run.qdot.copy())
    fast.qdot[3, 0] = 1.01 * ARM.velocity_limits[0]
    assert not A.score(ARM, s, fast).limits_ok
    # a scene without spheres: the same run succeeds
    empty = A.AvoidanceScene(**{**s.__dict__, "centers": np.zeros((0, 3)), "radii": np.zeros(0)})
    assert A.score(ARM, empty, run).success


def test_methods_avoid_where_k1_0_hits(scenes: list[A.AvoidanceScene]) -> None:
    """On scene 1 the taught posture, the gradient projection and our QP keep clear where the
    uncontrolled arm goes 3 cm deep; the QP keeps its stopping distance d_s."""
    s = scenes[1]
    assert A.score(ARM, s, A.run_scene(ARM, s, A.uncontrolled)).min_clearance < -0.02
    for name in ("taught posture", "gradient projection", "QP"):
        run = A.run_scene(ARM, s, A.METHODS[name])
        sc = A.score(ARM, s, run)
        assert sc.success, (name, sc)
        assert run.step_s.shape == (round(s.duration / A.DT),) and np.all(run.step_s > 0)
        if name == "QP":
            assert sc.min_clearance >= A.STOP_DISTANCE - 1e-3


def test_every_method_stays_within_the_limits(scenes: list[A.AvoidanceScene]) -> None:
    """Whatever it does about the spheres, no method of the library commands past a speed cap or a
    joint limit, or gives a NaN, on the first 6 scenes."""
    for s in scenes[:6]:
        for name, method in A.METHODS.items():
            run = A.run_scene(ARM, s, method)
            sc = A.score(ARM, s, run)
            assert sc.limits_ok and not run.error, (s.index, name, run.events[:3], run.error)


def test_a_smaller_stopping_distance_lets_the_qp_through_a_gap() -> None:
    """Scene 104 of seed 3 (a tuning seed, not the benchmark's): the elbow must pass the spheres
    within about 8 mm. With d_s = 2 cm the dampers hold the nearest pair at d_s and the path slips
    (11 mm); with the benchmark's d_s (5 mm) QP + clearance passes clear and on the path."""
    s = A.generate_scene(104, seed=3, arm=ARM)
    wide = A.score(ARM, s, A.run_scene(ARM, s, partial(A.qp_clearance, d_s=0.02)))
    assert not wide.success and wide.limits_ok and not wide.penetration
    assert wide.min_clearance == pytest.approx(0.02, abs=1e-3)  # held at its d_s
    assert wide.max_path_error > 2 * A.SUCCESS_PATH_ERROR
    narrow = A.score(ARM, s, A.run_scene(ARM, s, A.qp_clearance))
    assert narrow.success, narrow
    assert A.STOP_DISTANCE - 1e-3 <= narrow.min_clearance < 0.012
    assert narrow.max_path_error < 1e-3
