"""The family benchmark's generator keeps its promises (benchmarks/bench_families.py, issue 20).

One scene of each family of the tuning seed, measured with public outputs only: the uncontrolled run
follows the path within 1 mm and goes 1-4 cm (+1 cm elsewhere on the run) into every obstacle at the
upper arm, elbow or forearm; no obstacle comes within 5 cm of the wrist or hand (the tool path is not
blocked) at any sample of that run; the start is 5 cm clear of every obstacle; the families' shapes,
paths and motions are what the script documents.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_families as F
from baxter_redundancy.experiments import avoidance as A
from baxter_redundancy.geometry import ProximityModel
from baxter_redundancy.loop.trajectory import PointToPoint
from baxter_redundancy.robots import baxter

ARM = baxter.left_arm()


@pytest.mark.parametrize("family", F.FAMILIES)
def test_family_scene_promises(family: str) -> None:
    s = F.generate(ARM, family, 0, F.TUNING_SEED)
    again = F.generate(ARM, family, 0, F.TUNING_SEED)
    assert s.to_dict() == again.to_dict()  # a pure function of (family, index, seed)
    run = A.run_scene(ARM, s, A.uncontrolled)
    assert not run.error and run.position_error.max() < A.PATH_TOLERANCE
    model = ProximityModel(ARM, s.scene, body=False, self_collision=False, influence=1.0)
    d_arm = np.full(len(s.obstacles), np.inf)
    for i, q in enumerate(run.q):
        p = model.compute(q, i * A.DT)
        tool = np.isin(p.link, F.PATH_LINKS)
        assert not tool.any() or p.d[tool].min() >= F.PATH_CLEARANCE - 1e-9  # the tool path is not blocked
        for j in range(len(s.obstacles)):
            m = (p.other == j) & np.isin(p.link, list(F.LINKS.values()))
            if m.any():
                d_arm[j] = min(d_arm[j], float(p.d[m].min()))
        if i == 0:
            assert p.d.min() >= F.START_CLEARANCE - 1e-9
    assert np.all(d_arm <= -F.DEPTH[0] + 0.002) and np.all(d_arm >= -F.DEPTH[1] - 0.01)
    shapes = {ob["shape"] for ob in s.obstacles}
    moving = ["velocity" in ob or "waypoints" in ob for ob in s.obstacles]
    if family == "shapes":
        assert shapes <= {"capsule", "box"}
    if family in ("crossing", "below"):
        assert moving == [True]
    else:
        assert not any(moving)
    if family == "crossing":
        assert 0.1 <= np.linalg.norm(s.obstacles[0]["velocity"]) <= 0.5
    if family == "below":
        w = np.asarray(s.obstacles[0]["waypoints"])
        assert w[-1, 3] > w[0, 3]  # it rises
    if family == "p2p":
        assert isinstance(s.path, PointToPoint)
        ang = np.arccos(np.clip((np.trace(s.path.start[:3, :3].T @ s.path.goal[:3, :3]) - 1) / 2, -1, 1))
        assert 0.3 - 1e-9 <= ang <= 0.8 + 1e-9
    if family == "clutter":
        assert 3 <= len(s.obstacles) <= 5
