"""The NEO adapter of the avoidance benchmark (benchmarks/neo_baxter.py): the rtb model is our arm,
its collision shapes are our capsules, and the claim about rtb's collision damper holds.

Needs the ``bench`` extra (roboticstoolbox-python, spatialgeometry with coal); skipped without it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("roboticstoolbox", reason="the bench extra (roboticstoolbox-python) is not installed")
pytest.importorskip("coal", reason="spatialgeometry's closest points need coal")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import neo_baxter as N
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import link_capsules, sphere_distance
from baxter_redundancy.robots import baxter
from baxter_redundancy.testing import sample_configurations

ARM = baxter.left_arm()


@pytest.fixture(scope="module")
def robot():
    return N.baxter_robot(ARM)


def test_rtb_model_is_our_kinematics(robot) -> None:
    Q = sample_configurations(ARM, 50, rng=1)
    for q in Q:
        assert np.abs(robot.fkine(q).A - ARM.fk(q, frame="body")).max() < 1e-12
    assert np.allclose(robot.qlim, [ARM.lower, ARM.upper])
    assert np.allclose(robot.qdlim, ARM.velocity_limits)


def test_rtb_shapes_are_our_capsules(robot) -> None:
    """Per link, coal's distance to the rtb shapes equals our capsule's (the wrist within its 1 cm split)."""
    import spatialgeometry as sg
    import spatialmath as sm

    rng = np.random.default_rng(2)
    Q = sample_configurations(ARM, 20, rng=2)
    worst, worst_wrist = 0.0, 0.0
    for q in Q:
        N.set_configuration(robot, q)
        caps = link_capsules(ARM, q, frame="body")
        for _ in range(5):
            k = int(rng.integers(1, 7))
            c = caps.b[k] + rng.normal(scale=0.1, size=3)
            ob = sg.Sphere(0.05, pose=sm.SE3.Trans(c))
            ours = sphere_distance(ARM, q, c, 0.05, frame="body")
            rtb_d = {}
            for li in range(1, 8):
                ds = [col.closest_point(ob, 10.0)[0] for col in robot.links[li].collision]
                rtb_d[li] = min(ds)
            for cap, li in ((1, 1), (2, 2), (3, 3), (4, 4), (6, 7)):
                worst = max(worst, abs(rtb_d[li] - ours[cap]))
            worst_wrist = max(worst_wrist, abs(min(rtb_d[5], rtb_d[6]) - ours[5]))
    assert worst < 1e-8
    assert worst_wrist <= 0.0101


def _shape_distances(robot, ob, q) -> np.ndarray:
    N.set_configuration(robot, q)
    return np.array(
        [col.closest_point(ob, 10.0)[0] for li in range(1, 8) for col in robot.links[li].collision]
    )


def test_collision_damper_rows_against_finite_differences(robot) -> None:
    """The world-frame row n^T J_p gives d(distance)/dt (as NEO's paper writes it); rtb 1.5's
    link_collision_damper row does not (the finding in neo_baxter's docstring)."""
    import spatialgeometry as sg
    import spatialmath as sm

    q = np.array(ARM.pose("thesis_start"))
    caps = link_capsules(ARM, q, frame="body")
    ob = sg.Sphere(0.05, pose=sm.SE3.Trans(caps.b[3] + [0.0, 0.05, 0.14]))
    ob.v = np.zeros(6)
    rng = np.random.default_rng(0)
    h = 1e-6
    err_world, err_rtb = [], []
    for _ in range(5):
        qd = rng.normal(scale=0.1, size=7)
        d0 = _shape_distances(robot, ob, q)
        rate = (_shape_distances(robot, ob, q + h * qd) - _shape_distances(robot, ob, q - h * qd)) / (2 * h)
        near = d0 < N.DI
        N.set_configuration(robot, q)
        Aw, _ = N.world_collision_damper(robot, ob, q)
        Ar, _ = robot.link_collision_damper(ob, q, N.DI, N.DS, N.XI, start=robot.links[1], end=robot.links[7])
        assert Aw.shape == Ar.shape == (int(near.sum()), 7)
        # the damper bounds the approach speed: row . qdot = -d(distance)/dt
        err_world.append(np.abs(Aw @ qd + rate[near]).max() / np.abs(rate[near]).max())
        err_rtb.append(np.abs(Ar @ qd + rate[near]).max() / np.abs(rate[near]).max())
    assert max(err_world) < 1e-5
    assert min(err_rtb) > 0.5  # rtb's rows are off by more than half the rate itself


def test_neo_tracks_a_free_path_within_the_caps() -> None:
    scene = A.generate_scene(0)
    free = A.AvoidanceScene(**{**scene.__dict__, "centers": np.zeros((0, 3)), "radii": np.zeros(0)})
    for damper in ("rtb", "world"):
        run = A.run_scene(ARM, free, N.neo(damper=damper))
        sc = A.score(ARM, free, run)
        assert sc.success, (damper, sc)
        assert sc.max_path_error < 1e-3
        assert np.all(np.abs(run.qdot) <= ARM.velocity_limits * (1 + 1e-9))
