"""The built-in arms' collision capsules (robots/data/<arm>/capsules.json, fitted by tools/fit_capsules.py).

* every collision-mesh vertex (from the installed example-robot-data / rtb-data; skipped when absent) and
  every collision primitive of Sawyer's URDF lies inside its capsule to 1 mm, the links placed by
  yourdfpy (not by our chain) at random postures;
* Panda's capsule distances (proximity rows: scene spheres and boxes, own links) equal coal's;
* their gradients equal finite differences of the distances;
* the model round-trips through Arm.describe / from_description, and an arm without one is refused.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import ProximityModel, Scene, link_capsules, sphere_distance_gradient
from baxter_redundancy.geometry.scene import Obstacle
from baxter_redundancy.geometry.shapes import Box, Sphere
from baxter_redundancy.robots import builtin
from baxter_redundancy.robots.capsules import CapsuleModel, fit_capsule, model_of

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import fit_capsules as FC

ARMS = ("panda", "iiwa14", "xarm7", "sawyer")


def _seg_dist(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((P - a) @ ab / max(float(ab @ ab), 1e-30), 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * ab), axis=1)


def test_fit_capsule_contains_and_is_tight():
    rng = np.random.default_rng(3)
    # points of a cylinder r 0.05, length 0.3 along a tilted axis: the fit is that capsule or smaller
    u = np.array([1.0, 2.0, 2.0]) / 3.0
    e1 = np.cross(u, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    ang = rng.uniform(0, 2 * np.pi, 400)
    s = rng.uniform(0.0, 0.3, 400)
    P = 0.05 * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2) + s[:, None] * u + [0.1, 0, 0]
    a, b, r = fit_capsule(P)
    assert np.all(_seg_dist(P, a, b) <= r + 1e-12)
    # no bigger than the capsule they were drawn in (the fit minimises the volume)
    vol = np.pi * r * r * np.linalg.norm(b - a) + 4 / 3 * np.pi * r**3
    assert vol <= (np.pi * 0.05**2 * 0.3 + 4 / 3 * np.pi * 0.05**3) * 1.01  # to 1 % (a local optimiser)
    assert abs(abs(float((b - a) @ u)) / np.linalg.norm(b - a) - 1.0) < 1e-3  # along the drawn axis
    with pytest.raises(InputError, match="finite"):
        fit_capsule(np.zeros((0, 3)))


def _mesh_pairs(name: str):
    """(capsule index, link, vertices (M, 3) in the link frame) for arm ``name``'s collision geometry."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(builtin.urdf_text(name))
    links = {el.get("name"): el for el in root.findall("link")}
    out = []
    for k, (_, lnames) in enumerate(FC.LINKS[name]):
        for ln in lnames:
            for col in links[ln].findall("collision"):
                P, _ = FC._geometry_points(col.find("geometry"), name)
                T = FC._origin(col.find("origin"))
                out.append((k, ln, P @ T[:3, :3].T + T[:3, 3]))
    return out


@pytest.mark.parametrize("name", ARMS)
def test_every_collision_vertex_inside_its_capsule(name):
    yourdfpy = pytest.importorskip("yourdfpy")
    if name in FC.PACKAGES and FC.package_root(name) is None:
        pytest.skip(f"{FC.PACKAGES[name][0]} (the meshes of {name}) is not installed")
    pairs = _mesh_pairs(name)
    d = builtin.ROBOTS[name]
    urdf = yourdfpy.URDF.load(
        str(builtin.urdf_path(name)), build_scene_graph=True, load_meshes=False, load_collision_meshes=False
    )
    arm = br.robots.load(name)
    rng = np.random.default_rng(7)
    worst = -np.inf
    for _ in range(5):
        q = rng.uniform(arm.lower, arm.upper)
        cfg = dict(zip(arm.joint_names, q, strict=False))
        for j in urdf.actuated_joint_names:  # Panda's fingers: fully open (the fit covers both ends)
            cfg.setdefault(j, 0.04 if "finger" in j else 0.0)
        urdf.update_cfg([cfg[j] for j in urdf.actuated_joint_names])
        caps = link_capsules(arm, q)
        for k, ln, P in pairs:
            T = urdf.get_transform(ln, d.base_link)
            W = P @ T[:3, :3].T + T[:3, 3]
            excess = _seg_dist(W, caps.a[k], caps.b[k]) - caps.radius[k]
            worst = max(worst, float(excess.max()))
    assert worst <= 1e-3, f"{name}: a vertex {worst * 1e3:.2f} mm outside its capsule"


def _coal_capsule(a, b, r):
    coal = pytest.importorskip("coal")
    L = float(np.linalg.norm(b - a))
    if L < 1e-12:
        return coal.Sphere(r), coal.Transform3s(np.eye(3), a)
    z = (b - a) / L
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (a + b) / 2)


def _coal_d(g1, T1, g2, T2) -> float:
    coal = pytest.importorskip("coal")
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    res = coal.DistanceResult()
    coal.distance(g1, T1, g2, T2, req, res)
    return float(res.min_distance)


PANDA_SCENE = Scene(
    [
        Obstacle("ball", Sphere([0.45, 0.1, 0.45], 0.08)),
        Obstacle("ball2", Sphere([0.2, -0.35, 0.6], 0.05)),
        Obstacle("box", Box([0.5, -0.1, 0.15], [0.1, 0.15, 0.08])),
    ]
)


def test_panda_distances_equal_coal():
    coal = pytest.importorskip("coal")
    arm = br.robots.load("panda")
    model = ProximityModel(arm, PANDA_SCENE, influence=5.0)
    rng = np.random.default_rng(11)
    ours, theirs = [], []
    for _ in range(40):
        q = rng.uniform(arm.lower, arm.upper)
        prox = model.compute(q)
        caps = link_capsules(arm, q, frame="body")
        for i in range(len(prox.d)):
            k, o, kind = int(prox.link[i]), int(prox.other[i]), int(prox.kind[i])
            g1, T1 = _coal_capsule(caps.a[k], caps.b[k], caps.radius[k])
            if kind == 2:
                g2, T2 = _coal_capsule(caps.a[o], caps.b[o], caps.radius[o])
            else:
                s = PANDA_SCENE.obstacles[o].shape
                if isinstance(s, Box):
                    g2, T2 = (
                        coal.Box(*(2 * np.asarray(s.half_extents))),
                        coal.Transform3s(np.asarray(s.rotation), s.center),
                    )
                else:
                    g2, T2 = coal.Sphere(s.radius), coal.Transform3s(np.eye(3), s.center)
            ours.append(prox.d[i])
            theirs.append(_coal_d(g1, T1, g2, T2))
    ours, theirs = np.array(ours), np.array(theirs)
    assert len(ours) > 1000 and (ours < 0).sum() > 10  # penetrations are covered too
    np.testing.assert_allclose(ours, theirs, atol=1e-6, rtol=0)


def test_panda_gradients_equal_finite_differences():
    arm = br.robots.load("panda")
    model = ProximityModel(arm, PANDA_SCENE, influence=5.0)
    rng = np.random.default_rng(5)
    h = 1e-6
    checked = 0
    for _ in range(10):
        q = rng.uniform(arm.lower + 0.01, arm.upper - 0.01)
        prox = model.compute(q)
        key = list(zip(prox.link, prox.other, prox.kind, strict=False))
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = h
            p1, p0 = model.compute(q + dq), model.compute(q - dq)
            r1 = dict(zip(zip(p1.link, p1.other, p1.kind, strict=False), p1.d, strict=False))
            r0 = dict(zip(zip(p0.link, p0.other, p0.kind, strict=False), p0.d, strict=False))
            for i, kk in enumerate(key):
                if kk in r1 and kk in r0 and prox.d[i] > 1e-3:  # apart: the distance is smooth
                    np.testing.assert_allclose(prox.grad[i, j], (r1[kk] - r0[kk]) / (2 * h), atol=2e-6)
                    checked += 1
        # the sphere distance gradient too
        c = np.array([0.4, 0.0, 0.5])
        _d, g = sphere_distance_gradient(arm, q, c, 0.05)
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = h
            dp, _ = sphere_distance_gradient(arm, q + dq, c, 0.05)
            dm, _ = sphere_distance_gradient(arm, q - dq, c, 0.05)
            np.testing.assert_allclose(g[:, j], (dp - dm) / (2 * h), atol=2e-6)
    assert checked > 500


def test_models_round_trip_and_refusal():
    for name in ARMS:
        arm = br.robots.load(name)
        model = model_of(arm)
        assert isinstance(model, CapsuleModel) and model.K >= 8
        back = br.robots.from_description(arm.describe())
        assert back.capsules.describe() == model.describe()
        # the base capsule is never a driven side
        assert 0 not in model.driven.tolist()
    bare = br.robots.load("panda").with_capsules(None)
    with pytest.raises(InputError, match="no collision capsules"):
        ProximityModel(bare)
    with pytest.raises(InputError, match="no collision capsules"):
        link_capsules(bare, bare.pose("ready"))
    # a recorded 'no model' comes back as none
    assert br.robots.from_description(bare.describe()).capsules is None


def test_shipped_numbers_are_the_fit():
    """tools/fit_capsules.py regenerates the shipped numbers (Sawyer: from the shipped URDF alone)."""
    names = ["sawyer"] + [n for n in ("panda", "iiwa14", "xarm7") if FC.package_root(n) is not None]
    for name in names:
        model, _ = FC.fit(name)
        shipped = builtin_model(name)
        assert shipped.names == model.names and shipped.exclude == model.exclude
        np.testing.assert_allclose(shipped.radius, model.radius, atol=1e-9)
        np.testing.assert_allclose(shipped.a, model.a, atol=1e-9)
        np.testing.assert_allclose(shipped.b, model.b, atol=1e-9)


def builtin_model(name: str) -> CapsuleModel:
    from baxter_redundancy.robots import capsules

    m = capsules.builtin(name)
    assert m is not None
    return m


def test_package_versions_recorded():
    import json
    from importlib import resources

    for name in ("panda", "iiwa14", "xarm7"):
        d = json.loads(
            resources.files("baxter_redundancy.robots").joinpath("data", name, "capsules.json").read_text()
        )
        pkg = d["package"]["name"]
        assert pkg in ("example-robot-data", "rtb-data") and d["package"]["version"]
        assert all(d["meshes"][n] for n in d["names"])


def test_panda_qp_tracks_a_line_past_a_sphere_clear_by_coal():
    """Panda, QP with collision dampers, a 20 cm line past a sphere its uncontrolled run goes through."""
    coal = pytest.importorskip("coal")
    from baxter_redundancy.experiments.runner import run_config

    ball = ([0.127, 0.246, 0.762], 0.05)  # m, {0}: the closed form alone passes 3.4 cm into it
    base = {
        "robot": {"name": "panda"},
        "run": {"q0": "ready", "dt": 0.01},
        "trajectory": {"kind": "line", "axis": "y", "frame": "base", "speed": 0.05, "duration": 4.0},
    }
    free = run_config({**base, "controller": {"resolver": "closed_form", "objective": "none", "k1": 0.0}})
    qp = run_config(
        {
            **base,
            "controller": {"resolver": "qp", "objective": "none", "k1": 0.0, "d_i": 0.3, "d_s": 0.02},
            "obstacle": {"center": ball[0], "frame": "base", "radius": ball[1]},
        }
    )
    arm = br.robots.load("panda")

    def coal_clearance(Q: np.ndarray) -> float:
        caps = link_capsules(arm, Q, check_limits=False)  # (N, K, 3) in {0}
        sphere, T = coal.Sphere(ball[1]), coal.Transform3s(np.eye(3), np.asarray(ball[0]))
        return min(
            _coal_d(*_coal_capsule(caps.a[i, k], caps.b[i, k], caps.radius[k]), sphere, T)
            for i in range(0, len(Q), 5)
            for k in range(arm.capsules.K)
        )

    assert coal_clearance(free.q) < -0.02  # the obstacle is in the way
    assert qp.ok, qp.reason
    assert qp.max_position_error < 1e-3  # m: the line is tracked
    assert coal_clearance(qp.q) > 0.01  # and the arm stays clear (d_s = 2 cm)


@pytest.mark.parametrize(
    "controller",
    [
        {"resolver": "closed_form", "objective": "clearance", "k1": 30.0},  # gradient projection (3.3)
        {"resolver": "mk", "objective": "none", "k1": 0.0, "d_i": 0.3, "d_s": 0.02},  # Maciejewski-Klein
    ],
)
def test_panda_other_avoidance_controllers_run_clear(controller):
    """The closed-form clearance gradient and Maciejewski-Klein take Panda too (same line and sphere)."""
    from baxter_redundancy.experiments.runner import run_config

    ball = ([0.127, 0.246, 0.762], 0.05)
    res = run_config(
        {
            "robot": {"name": "panda"},
            "run": {"q0": "ready", "dt": 0.01},
            "trajectory": {"kind": "line", "axis": "y", "frame": "base", "speed": 0.05, "duration": 4.0},
            "controller": controller,
            "obstacle": {"center": ball[0], "frame": "base", "radius": ball[1]},
        }
    )
    arm = br.robots.load("panda")
    d = sphere_distance_gradient(arm, res.q, ball[0], ball[1], check_limits=False)[0]
    assert res.ok, res.reason
    assert d.min() > 0.01  # m (measured: 5.3 cm and 7.0 cm)
    assert res.max_position_error < 0.02  # m (measured: 0.04 mm and 8.2 mm)
