"""The robot as data (issue 19): Baxter is one description (``robots/baxter/``) and nothing outside
``robots/`` names Baxter's numbers; every consumer reads them from the arm or robot description."""

from __future__ import annotations

import ast
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from baxter_redundancy.robots import baxter, description
from baxter_redundancy.robots.baxter import data

SRC = Path(__file__).resolve().parents[1] / "src" / "baxter_redundancy"
OUTSIDE = sorted(p for p in SRC.rglob("*.py") if "robots" not in p.relative_to(SRC).parts[:1])

# Names spelled BAXTER_* that may appear outside robots/, each for a reason that is not a number of the
# robot's description:
ALLOWED_BAXTER_NAMES = {
    # sim's velocity-mode rules object, built from robots.baxter.ROBOT (command_timeout, timeout_source);
    # exported by sim and used by mujoco/baxter.py, Baxter's MuJoCo subclass.
    "BAXTER_RULES": {"sim/__init__.py", "sim/baxter.py", "mujoco/baxter.py"},
    # the names of baxter_core_msgs' messages and services the ROS backend carries (Baxter's protocol).
    "BAXTER_MSGS": {"ros/msgs.py"},
    "BAXTER_SRVS": {"ros/msgs.py"},
    # environment variables (their names, not numbers)
    "BAXTER_ROS_DIST_PACKAGES": {"ros/_debian.py"},
    "BAXTER_REDUNDANCY_PREWARM": {"experiments/demo.py"},
}
DATA_MODULES = {"baxter_redundancy.robots.baxter_data", "baxter_redundancy.robots.baxter.data"}
# Baxter's numbers: the constants of its data module. robots.baxter's own names (SIDES, TOOLS, the pose
# names POSES, SOURCE, ROBOT) are its description's API.
DATA_NAMES = {n for n in vars(data) if n[:1].isupper()} - {"SIDES", "TOOLS", "POSES", "SOURCE", "ROBOT"}


def _rel(p: Path) -> str:
    return p.relative_to(SRC).as_posix()


def test_the_scan_sees_the_consumers() -> None:
    """The scan covers the modules that used to import Baxter's numbers (a wrong root would pass vacuously)."""
    names = {_rel(p) for p in OUTSIDE}
    assert {
        "control/params.py",
        "geometry/body.py",
        "sim/baxter.py",
        "mujoco/model.py",
        "ros/node.py",
    } <= names
    assert not any(n.startswith("robots/") for n in names)


def test_nothing_outside_robots_imports_baxters_data() -> None:
    bad = []
    for p in OUTSIDE:
        tree = ast.parse(p.read_text("utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                bad += [f"{_rel(p)}: import {a.name}" for a in node.names if a.name in DATA_MODULES]
            elif isinstance(node, ast.ImportFrom) and node.module:
                mod = node.module
                for a in node.names:
                    if mod in DATA_MODULES or f"{mod}.{a.name}" in DATA_MODULES:
                        bad.append(f"{_rel(p)}: from {mod} import {a.name}")
                    elif mod.startswith("baxter_redundancy.robots") and a.name in DATA_NAMES:
                        bad.append(f"{_rel(p)}: from {mod} import {a.name} (a number of Baxter's data)")
                    elif mod.startswith("baxter_redundancy.robots") and a.name.startswith("BAXTER_"):
                        bad.append(f"{_rel(p)}: from {mod} import {a.name}")
        text = p.read_text("utf-8")
        bad += [f"{_rel(p)}: names baxter_data" for _ in re.finditer(r"\bbaxter_data\b", text)]
        # code that reads the data module through robots.baxter (a docstring naming the module is fine)
        reads = re.finditer(r"(?<!robots\.)\b_?baxter\.data\b", text)
        bad += [f"{_rel(p)}: reads baxter.data ({m.group(0)})" for m in reads]
    assert bad == []


def test_baxter_names_outside_robots_are_the_allowed_ones() -> None:
    seen: dict[str, set[str]] = {}
    for p in OUTSIDE:
        for m in re.finditer(r"\bBAXTER_[A-Z][A-Z0-9_]*", p.read_text("utf-8")):
            seen.setdefault(m.group(0), set()).add(_rel(p))
    extra = {n: sorted(f) for n, f in seen.items() if not f <= ALLOWED_BAXTER_NAMES.get(n, set())}
    assert extra == {}
    assert "BAXTER_RULES" in seen  # the scan found what it allows


def test_the_old_import_path_warns_and_re_exports() -> None:
    import importlib
    import sys

    sys.modules.pop("baxter_redundancy.robots.baxter_data", None)
    with pytest.warns(DeprecationWarning, match=r"robots\.baxter\.data"):
        old = importlib.import_module("baxter_redundancy.robots.baxter_data")
    assert old.L0 is data.L0 and old.LINK_INERTIALS is data.LINK_INERTIALS
    assert old.inertia_box is data.inertia_box and "COMMAND_TIMEOUT" in dir(old)
    with pytest.raises(AttributeError, match="nope"):
        _ = old.nope


def test_baxters_description_carries_its_numbers() -> None:
    r = description.robot("baxter")
    assert r is baxter.ROBOT and r.arms == ("left", "right")
    assert r.command_timeout == data.COMMAND_TIMEOUT == 0.2
    assert r.body_names == data.BODY_NAMES
    for s in r.body:
        if s.kind == "box":
            assert (s.center, s.size) == tuple(tuple(map(float, v)) for v in data.BODY_BOXES[s.name])
        else:
            assert (s.center, s.size) == (data.BODY_SPHERES[s.name][0], (data.BODY_SPHERES[s.name][1],))
        assert s.source
    assert r.poses["thesis_start"] == data.POSES["thesis_start"]
    np.testing.assert_array_equal(r.mount_in_base, -np.asarray(data.S0_ORIGIN_XYZ))


def test_consumers_read_the_description() -> None:
    from baxter_redundancy.control import params
    from baxter_redundancy.geometry import BODY_NAMES, body_obstacles, scenarios
    from baxter_redundancy.sim import BAXTER_RULES, COMMAND_TIMEOUT

    assert COMMAND_TIMEOUT == params.COMMAND_TIMEOUT == baxter.ROBOT.command_timeout
    assert BAXTER_RULES.timeout == baxter.ROBOT.command_timeout
    assert BAXTER_RULES.source == baxter.ROBOT.timeout_source
    assert BODY_NAMES == baxter.ROBOT.body_names == tuple(o.name for o in body_obstacles())
    assert scenarios.THESIS_START == data.POSES["thesis_start"]
    assert body_obstacles("panda") == () and body_obstacles("my_urdf_arm") == ()


def test_a_body_shape_is_checked() -> None:
    from baxter_redundancy.errors import InputError

    with pytest.raises(InputError, match="kind"):
        description.BodyShape("x", "cone", (0, 0, 0), (1,))
    with pytest.raises(InputError, match="size"):
        description.BodyShape("x", "box", (0, 0, 0), (1, 1))
    with pytest.raises(InputError, match="> 0"):
        description.BodyShape("x", "sphere", (0, 0, 0), (-1,))
    with pytest.raises(InputError, match="string"):
        description.robot(3)  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert description.BodyShape("x", "sphere", (0, 0, 0), (0.5,)).size == (0.5,)


# ------------------------------------------------------------------------------------------ Sawyer's body
def _coal_capsule(coal, a: np.ndarray, b: np.ndarray, r: float):
    L = float(np.linalg.norm(b - a))
    if L < 1e-9:  # a sphere (Sawyer's l1, l3, l5 are the URDF's spheres)
        return coal.Sphere(r), coal.Transform3s(np.eye(3), (a + b) / 2)
    z = (b - a) / L
    x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (a + b) / 2)


def _coal_distance(coal, g1, T1, g2, T2) -> float:
    req, res = coal.DistanceRequest(), coal.DistanceResult()
    req.enable_signed_distance = True
    coal.distance(g1, T1, g2, T2, req, res)
    return float(res.min_distance)


def test_sawyer_body_distances_equal_coal_on_the_urdf_primitives() -> None:
    """ProximityModel on Sawyer includes its body; each distance equals coal's between the link capsule and
    the URDF's collision primitive placed by yourdfpy (head_pan random too), the pedestal's box contains
    its cylinder (never farther than coal's distance to the cylinder)."""
    coal = pytest.importorskip("coal")
    yourdfpy = pytest.importorskip("yourdfpy")
    import baxter_redundancy as br
    from baxter_redundancy.geometry import link_capsules
    from baxter_redundancy.geometry.proximity import KIND_BODY, ProximityModel
    from baxter_redundancy.robots.builtin import urdf_path

    arm = br.robots.load("sawyer")
    urdf = yourdfpy.URDF.load(
        str(urdf_path("sawyer")),
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )
    model = ProximityModel(arm, None, self_collision=False, influence=10.0)
    assert model.body_names == ("pedestal", "controller_box", "pedestal_feet", "head")
    names = arm.capsules.names
    moved = np.maximum(arm.capsules.a_moved_by, arm.capsules.b_moved_by) > 1
    rng = np.random.default_rng(19)
    checked = {"exact": 0, "pedestal": 0, "inside": 0}
    for _ in range(60):
        q = rng.uniform(arm.lower, arm.upper)
        urdf.update_cfg({**dict(zip(arm.joint_names, q, strict=True)), "head_pan": rng.uniform(-5.0, 0.9)})
        prox = model.compute(q)
        caps = link_capsules(arm, q, frame="body")
        pairs = {(int(prox.link[i]), int(prox.other[i])): float(prox.d[i]) for i in range(len(prox.d))}
        assert set(prox.kind.tolist()) == {KIND_BODY}
        for m, body in enumerate(model.body_names):
            excluded = {"l1", "l1_2", "l2"} if body == "head" else set()
            want = {k for k in range(len(names)) if moved[k] and names[k] not in excluded}
            assert {k for k, mm in pairs if mm == m} == want  # every checked link, no excluded one
            col = urdf.link_map[body].collisions[0]
            T = urdf.get_transform(body, "base") @ col.origin
            place = coal.Transform3s(T[:3, :3], T[:3, 3])
            g = col.geometry
            for k in want:
                cap, Tc = _coal_capsule(coal, caps.a[k], caps.b[k], float(caps.radius[k]))
                ours = pairs[(k, m)]
                if g.box is not None:
                    theirs = _coal_distance(coal, cap, Tc, coal.Box(*g.box.size), place)
                elif g.sphere is not None:
                    theirs = _coal_distance(coal, cap, Tc, coal.Sphere(g.sphere.radius), place)
                else:  # the pedestal's cylinder: our box (its bounding box) is never farther
                    theirs = _coal_distance(
                        coal, cap, Tc, coal.Cylinder(g.cylinder.radius, g.cylinder.length), place
                    )
                    box = _coal_distance(coal, cap, Tc, coal.Box(0.36, 0.36, 0.62), place)
                    np.testing.assert_allclose(ours, box, atol=1e-9)
                    if theirs > 0.0:  # (coal's penetration depth of a cylinder is EPA's, approximate)
                        assert ours <= theirs + 1e-9
                    checked["pedestal"] += 1
                    checked["inside"] += ours < 0
                    continue
                np.testing.assert_allclose(ours, theirs, atol=1e-9)
                checked["exact"] += 1
                checked["inside"] += ours < 0
    assert checked["exact"] > 1000 and checked["pedestal"] > 300 and checked["inside"] > 50  # penetration too


def test_the_excluded_head_links_overlap_it_everywhere_but_l2() -> None:
    """Sawyer's l1 and l1_2 overlap the head at every posture (why they are excluded); l2 crosses its surface."""
    import baxter_redundancy as br
    from baxter_redundancy.geometry import Obstacle, Sphere
    from baxter_redundancy.geometry.proximity import ProximityModel

    arm = br.robots.load("sawyer")
    head = next(s for s in description.robot("sawyer").body if s.name == "head")
    model = ProximityModel(
        arm,
        [Obstacle("head", Sphere(head.center, head.size[0]))],
        body=False,
        self_collision=False,
        influence=10.0,
    )
    rng = np.random.default_rng(7)
    d: dict[str, list[float]] = {}
    for q in rng.uniform(arm.lower, arm.upper, (300, 7)):
        p = model.compute(q)
        for i in range(len(p.d)):
            d.setdefault(arm.capsules.names[int(p.link[i])], []).append(float(p.d[i]))
    assert max(d["l1"]) < -0.01 and max(d["l1_2"]) < -0.08
    assert min(d["l2"]) < -0.02 < 0.02 < max(d["l2"])
    # the named neutral pose: in contact with the head only through l2 besides the excluded ones (and l0,
    # which only joint 1 moves: never checked against the body)
    p = model.compute(arm.pose("neutral"))
    inside = {arm.capsules.names[int(p.link[i])] for i in range(len(p.d)) if p.d[i] < 0}
    assert inside == {"l0", "l1", "l1_2", "l2"}


def test_capsule_box_outside_a_face_the_segment_is_parallel_to_equals_coal() -> None:
    """The defect Sawyer's body found: a point capsule (Sawyer's sphere links) or a segment parallel to a face
    plane, outside that face, was taken as inside the box (wrong distance, witness and gradient)."""
    coal = pytest.importorskip("coal")
    from baxter_redundancy.geometry.distance import capsule_box

    rng = np.random.default_rng(5)
    h = np.array([0.18, 0.18, 0.31])
    A, B, r = [], [], []
    for _ in range(400):
        a = rng.uniform(-0.8, 0.8, 3)
        u = rng.uniform(-0.3, 0.3, 3)
        u[rng.integers(3)] = 0.0  # parallel to a pair of faces
        if rng.random() < 0.3:
            u[:] = 0.0  # a sphere
        A.append(a), B.append(a + u), r.append(rng.uniform(0.01, 0.1))
    A, B, r = np.array(A), np.array(B), np.array(r)
    ours = capsule_box(A, B, r, np.zeros(3), h)
    theirs = []
    for k in range(len(r)):
        cap, Tc = _coal_capsule(coal, A[k], B[k], float(r[k]))
        theirs.append(
            _coal_distance(coal, cap, Tc, coal.Box(*(2 * h)), coal.Transform3s(np.eye(3), np.zeros(3)))
        )
    theirs = np.array(theirs)
    np.testing.assert_allclose(ours.d, theirs, atol=1e-9)
    assert (theirs > 0).sum() > 200 and (theirs < 0).sum() > 10


# ------------------------------------------------------------------------------------------ xArm7's start
def test_xarm7_default_start_is_clear_of_its_links_limits_and_singularity() -> None:
    import baxter_redundancy as br
    from baxter_redundancy.geometry.proximity import ProximityModel
    from baxter_redundancy.sim.robot import start_pose

    arm = br.robots.load("xarm7")
    q = start_pose(arm)
    np.testing.assert_array_equal(q, arm.pose("ready"))
    np.testing.assert_allclose(np.degrees(q), [0, -20, 0, 70, 0, 90, 0], atol=1e-12)
    model = ProximityModel(arm, None, self_collision=True, influence=10.0)
    p = model.compute(q)
    assert p.d.min() > 0.045  # every checked own-link pair (the old 'hold-up': 2.6 mm, link5 / link2)
    assert min(d for d, k in zip(p.d, p.link, strict=True) if int(k) != 2) > 0.074  # all but link2-base
    assert np.min(np.minimum(q - arm.lower, arm.upper - q)) > 1.4  # rad inside every limit
    assert arm.manipulability(q) > 8 * arm.manipulability(arm.pose("hold-up"))
    assert np.linalg.svd(arm.jacobian(q), compute_uv=False).min() > 0.17
    # link2-base, excluded from self-collision: within the QP's default d_s (5 cm) + 0.4 mm at every j2
    assert (0, 2) in arm.capsules.exclude
    full = ProximityModel(arm.with_capsules(type(arm.capsules)(**{**_fields(arm.capsules), "exclude": ()})),
                          None, self_collision=True, influence=10.0)  # fmt: skip
    worst = []
    for j2 in np.linspace(arm.lower[1], arm.upper[1], 41):
        qq = q.copy()
        qq[1] = j2
        pp = full.compute(qq)
        worst.append(
            max(
                float(d)
                for d, a, b in zip(pp.d, pp.link, pp.other, strict=True)
                if {int(a), int(b)} == {0, 2}
            )
        )
    assert max(worst) < 0.0504


def _fields(m) -> dict:
    return {
        k: getattr(m, k)
        for k in ("names", "a_frame", "a", "b_frame", "b", "radius", "n", "exclude", "source")
    }


def test_track_xarm7_with_the_qp_exits_0(tmp_path: Path) -> None:
    """``track --robot xarm7`` with the QP resolver (default d_s) tracks from the default start (it missed, exit 3,
    from 'hold-up')."""
    from tests._cli import cli

    cfg = tmp_path / "x.toml"
    cfg.write_text('[robot]\nname = "xarm7"\n[controller]\nresolver = "qp"\n', encoding="utf-8")
    r = cli("track", "--config", str(cfg), "--out", str(tmp_path / "run"), "--no-figures")
    assert r.exit_code == 0, r.output
    assert '"q0": "ready"' in (tmp_path / "run" / "experiment.json").read_text("utf-8")
