"""The feasibility sweep of the avoidance benchmark (benchmarks/avoidance_feasibility.py): its verdict
on a scene no method solves, checked by IK from random starts, and on a scene the QP solves."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import avoidance_feasibility as F
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.kinematics.ik import ik_many
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


def test_intervals_join_the_run_through_zero() -> None:
    bins = np.zeros(F.NB, bool)
    assert F.intervals(bins) == []
    bins[[0, 1, 2, 10, 358, 359]] = True
    assert F.intervals(bins) == [(358, 2), (10, 10)]
    bins[:] = True
    assert F.intervals(bins) == [(0, F.NB - 1)]


def test_scene_167_has_no_clear_posture_of_its_pose() -> None:
    """Seed 0, scene 167 (failed by every method): the sweep's reachable set empties at 3.1 s, where
    no traced posture is clear; 200 IK solutions of that pose from random starts are all in
    penetration too, so no method that follows the pose can keep clear."""
    s = A.generate_scene(167, seed=0, arm=ARM)
    b = F.explain(s)
    assert b is not None
    assert b.t == pytest.approx(3.10, abs=0.051)
    assert b.free == [] and b.reach_before  # something was reachable 50 ms before
    assert -5e-3 < b.best[0] < 0.0
    assert all(best < 0.0 for _, best in b.others)
    T = s.trajectory(ARM).sample(np.array([b.t]))
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = T.R[0], T.p[0]
    seeds = np.random.default_rng(0).uniform(ARM.lower, ARM.upper, size=(200, ARM.n))
    res = ik_many(ARM, np.broadcast_to(pose, (200, 4, 4)), seed=seeds, rng=0, tol=1e-10, tol_rot=1e-10)
    assert res.success.sum() > 100
    d = A.clearance(ARM, res.q[res.success], s)
    assert d.max() < 0.0
    assert d.max() <= b.best[0] + 1e-4  # the traced self-motion found the best of them


def test_a_scene_the_qp_solves_is_feasible() -> None:
    s = A.generate_scene(0, seed=0, arm=ARM)
    assert F.explain(s, components=False) is None
    assert F.feasible(s) == (True, None)
    assert A.score(ARM, s, A.run_scene(ARM, s, A.qp_clearance)).success
