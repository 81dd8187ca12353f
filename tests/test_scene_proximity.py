"""Scenes (shapes, obstacles, TOML), Baxter's body shapes and the ProximityModel (distances, Jacobians)."""

from __future__ import annotations

import re
from pathlib import Path

import coal
import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.errors import ConfigError, InputError
from baxter_redundancy.geometry import (
    BODY_NAMES,
    CAPSULE_NAMES,
    EXCLUDED_OWN_PAIRS,
    KIND_BODY,
    KIND_OBSTACLE,
    KIND_OTHER_ARM,
    KIND_SELF,
    OWN_PAIRS,
    Box,
    Capsule,
    Obstacle,
    ProximityModel,
    Scene,
    Sphere,
    body_obstacles,
    capsule_capsule,
    link_capsules,
    shape_distance,
)
from baxter_redundancy.geometry.scene import scene_keys_markdown
from baxter_redundancy.robots.baxter import data as baxter_data
from baxter_redundancy.testing import numjac, sample_configurations

LEFT, RIGHT = br.baxter.left_arm(), br.baxter.right_arm()
SEED = 20261214


# ---- shapes and scenes ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Sphere((0, 0, 0), -0.1), "Sphere radius must be a finite number > 0"),
        (lambda: Sphere((0, np.nan, 0), 0.1), "Sphere center must be 3 finite numbers"),
        (lambda: Capsule((0, 0, 0), (0, 0), 0.1), "Capsule b must be 3 finite numbers"),
        (lambda: Box((0, 0, 0), (0.1, 0.0, 0.1)), "Box half_extents must all be > 0"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), rpy=(0, 0, 0), quaternion=(1, 0, 0, 0)), "one of rotation"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), quaternion=(0, 0, 0, 0)), "quaternion must be"),
        (lambda: Box((0, 0, 0), (0.1, 0.1, 0.1), rotation=np.diag([1.0, 1.0, -1.0])), "rotation matrix"),
        (lambda: Obstacle("", Sphere((0, 0, 0), 0.1)), "name must be a non-empty string"),
        (
            lambda: Obstacle("x", Sphere((0, 0, 0), 0.1), velocity=(0, 0, 0), waypoints=[[0, 0, 0, 0]]),
            "not both",
        ),
        (lambda: Obstacle("x", Sphere((0, 0, 0), 0.1), waypoints=[[1, 0, 0, 0], [1, 0, 0, 1]]), "increase"),
        (lambda: Scene([Obstacle("x", Sphere((0, 0, 0), 0.1))] * 2), "used twice"),
    ],
)
def test_shape_and_obstacle_constructors_refuse_bad_input(make, message: str) -> None:
    with pytest.raises(InputError, match=message):
        make()


def test_box_orientation_from_rpy_and_quaternion_agree() -> None:
    rpy = (0.3, -0.7, 1.2)
    R1 = Box((0, 0, 0), (0.1, 0.2, 0.3), rpy=rpy).rotation
    # the same rotation as a quaternion (w, x, y, z) of Rz Ry Rx
    cr, sr, cp, sp, cy, sy = (f(a / 2) for a in rpy for f in (np.cos, np.sin))
    quat = (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
    R2 = Box((0, 0, 0), (0.1, 0.2, 0.3), quaternion=quat).rotation
    np.testing.assert_allclose(R1, R2, atol=1e-12)
    np.testing.assert_allclose(R1.T @ R1, np.eye(3), atol=1e-12)


def test_scene_places_fixed_velocity_and_waypoint_obstacles_in_time() -> None:
    scene = Scene(
        [
            Obstacle("still", Box((0.5, 0.0, 0.0), (0.1, 0.1, 0.1))),
            Obstacle("drift", Sphere((0.0, 0.0, 0.0), 0.1), velocity=(0.1, -0.2, 0.0)),
            Obstacle("path", Capsule((0, 0, 0), (0, 0, 0.2), 0.05), waypoints=[[1, 0, 0, 0], [3, 2, 0, 0]]),
        ]
    )
    assert scene.names == ("still", "drift", "path") and scene.moving
    s = scene.at(2.0)
    np.testing.assert_allclose(s.position, [[0.5, 0, 0], [0.2, -0.4, 0], [1.0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(s.velocity, [[0, 0, 0], [0.1, -0.2, 0], [1.0, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(s.shapes[2].a, [1.0, 0, -0.1], atol=1e-15)  # the mid-point follows the path
    # held at the first waypoint before it and at the last after it, at rest
    np.testing.assert_allclose(scene.at(0.0).position[2], [0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(scene.at(9.0).position[2], [2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(scene.at(9.0).velocity[2], [0, 0, 0])


TOML = """
[[obstacle]]
name = "ball"
shape = "sphere"
center = [0.5, 0.45, 0.52]
radius = 0.05
velocity = [0.0, -0.1, 0.0]

[[obstacle]]
name = "table"
shape = "box"
center = [0.8, 0.0, -0.25]
half_extents = [0.4, 0.6, 0.02]
rpy_deg = [0.0, 0.0, 90.0]

[[obstacle]]
name = "pole"
shape = "capsule"
a = [0.7, -0.3, -0.2]
b = [0.7, -0.3, 0.6]
radius = 0.03
waypoints = [[0.0, 0.7, -0.3, 0.2], [2.0, 0.7, 0.1, 0.2]]
"""


def test_scene_from_toml(tmp_path: Path) -> None:
    p = tmp_path / "scene.toml"
    p.write_text(TOML, encoding="utf-8")
    scene = Scene.from_toml(p)
    assert scene.names == ("ball", "table", "pole")
    box = scene[1].shape
    assert isinstance(box, Box)
    np.testing.assert_allclose(box.rotation @ [1, 0, 0], [0, 1, 0], atol=1e-12)  # 90 deg of yaw
    np.testing.assert_allclose(scene.at(1.0).position[2], [0.7, -0.1, 0.2], atol=1e-15)


BASE = {"name": "ball", "shape": "sphere", "center": [0.5, 0.0, 0.2], "radius": 0.05}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"radius": -0.1}, "radius must be in (0.0, 10.0], got -0.1"),
        ({"center": [0.5, float("nan"), 0.2]}, "center entry 1 must be finite, got nan"),
        ({"shape": "cone"}, "shape must be one of 'sphere', 'capsule', 'box', got 'cone'"),
        ({"raduis": 0.1}, "unknown key raduis; expected one of name, shape"),
        ({"half_extents": [0.1, 0.1, 0.1]}, "half_extents does not apply to a sphere"),
        ({"radius": None}, "radius is required for a sphere"),
        ({"radius": "0.1"}, "radius must be a real number, got str '0.1'"),
        ({"velocity": [0, 0, 0], "waypoints": [[0, 0, 0, 0], [1, 0, 0, 0]]}, "velocity and waypoints"),
        ({"waypoints": [[0, 0, 0, 0], [0, 1, 0, 0]]}, "waypoints times must increase strictly: row 1"),
        ({"waypoints": [[0, 0, 0, 0]]}, "waypoints needs at least 2 rows"),
        ({"velocity": [0, 0, 99]}, "velocity entry 2 must be in [-10.0, 10.0]"),
        (
            {"shape": "box", "radius": None, "half_extents": [0.1, 0.0, 0.1]},
            "half_extents entry 1 must be in (0.0",
        ),
        ({"shape": "box", "half_extents": [0.1, 0.1, 0.1]}, "radius does not apply to a box"),
        ({"shape": "box", "radius": None}, "half_extents is required for a box"),
        ({"shape": "capsule", "center": None, "a": [0, 0, 0]}, "b is required for a capsule"),
        ({"shape": None}, "shape is required: one of sphere, capsule, box"),
    ],
)
def test_bad_scene_input_names_the_obstacle_and_the_key(change: dict, message: str) -> None:
    good = {"name": "wall", "shape": "box", "center": [1, 0, 0], "half_extents": [0.1, 1, 1]}
    table = {k: v for k, v in {**BASE, **change}.items() if v is not None}
    with pytest.raises(ConfigError) as err:
        Scene.from_mappings([good, table], source="lab.toml")
    text = str(err.value)
    assert text.startswith('lab.toml: [[obstacle]] 1 ("ball"): '), text
    assert message in text, text


def test_docs_list_the_obstacle_keys() -> None:
    page = (Path(__file__).parents[1] / "docs" / "reference" / "config.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- scene-keys:start -->\n(.*?)\n<!-- scene-keys:end -->", page, re.S)
    assert m is not None, "docs/reference/config.md has no generated [[obstacle]] key table"
    assert m.group(1) == scene_keys_markdown(), "docs table drifted: paste scene_keys_markdown()"


def test_bad_scene_files_and_names(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('[[obstacle]]\nshape = "sphere"\ncenter = [0, 0, nan]\nradius = 0.1\n', encoding="utf-8")
    with pytest.raises(
        ConfigError, match=r'\[\[obstacle\]\] 0 \("obstacle0"\): center entry 2 must be finite'
    ):
        Scene.from_toml(p)
    p.write_text('[obstacle]\nshape = "sphere"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="an array of tables"):
        Scene.from_toml(p)
    with pytest.raises(ConfigError, match=r'\[\[obstacle\]\] 1 \("ball"\): name \'ball\' is already used'):
        Scene.from_mappings([BASE, BASE])
    with pytest.raises(ConfigError, match="not found"):
        Scene.from_toml(tmp_path / "missing.toml")


# ---- Baxter's body ---------------------------------------------------------------------------
def test_body_shapes_follow_the_urdf_numbers() -> None:
    body = {o.name: o.shape for o in body_obstacles()}
    assert tuple(body) == BODY_NAMES
    # URDF collision_head_1: base -> (0.11, 0, 0.75), collision origin (-0.07, -0.04, 0), sphere r 0.22
    assert isinstance(body["head_1"], Sphere) and body["head_1"].radius == 0.22
    np.testing.assert_allclose(body["head_1"].center, [0.04, -0.04, 0.75])
    torso = body["torso"]
    assert isinstance(torso, Box)
    # the equivalent box reproduces the URDF inertia: I_xx = m (b^2 + c^2) / 12 of the full sides
    m, ixx, iyy, izz = baxter_data.TORSO_INERTIA
    a, b, c = 2 * torso.half_extents
    np.testing.assert_allclose(
        [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12], [ixx, iyy, izz]
    )
    assert torso.center[2] + torso.half_extents[2] == pytest.approx(
        baxter_data.ARM_MOUNT_Z
    )  # top at the mounts
    upper = body["upper_torso"]
    assert upper.half_extents[1] == pytest.approx(0.15593)  # the navigators' side faces


@pytest.mark.parametrize("pose", ["thesis_start", "neutral"])
def test_named_poses_of_both_arms_are_clear_of_the_body_of_each_other_and_of_themselves(pose: str) -> None:
    for arm, other in ((LEFT, RIGHT), (RIGHT, LEFT)):
        model = ProximityModel(arm, other_arm=other, influence=10.0)
        prox = model.compute(arm.pose(pose), q_other=other.pose(pose))
        assert set(np.unique(prox.kind)) == {KIND_BODY, KIND_SELF, KIND_OTHER_ARM}
        assert prox.d.min() > 0.05, model.pair_name(prox, int(np.argmin(prox.d)))


def test_excluded_own_pairs_are_the_adjacent_ones_and_those_overlapping_at_a_named_pose() -> None:
    overlapping = set()
    for pose in ("neutral", "thesis_start"):
        c = link_capsules(LEFT, LEFT.pose(pose), frame="body")
        for i in range(7):
            for j in range(i + 1, 7):
                d = capsule_capsule(c.a[i], c.b[i], c.radius[i], c.a[j], c.b[j], c.radius[j]).d
                if d < 0:
                    overlapping.add((i, j))
    adjacent = {(k, k + 1) for k in range(6)}
    assert set(EXCLUDED_OWN_PAIRS) == adjacent | overlapping
    assert set(OWN_PAIRS) | set(EXCLUDED_OWN_PAIRS) == {(i, j) for i in range(7) for j in range(i + 1, 7)}
    # shoulder-upper_arm and upper_arm-forearm overlap at every posture (through the 0.069 m offsets)
    Q = sample_configurations(LEFT, 200, rng=SEED)
    c = link_capsules(LEFT, Q, frame="body")
    for i, j in ((0, 2), (2, 4)):
        assert capsule_capsule(c.a[:, i], c.b[:, i], 0.06, c.a[:, j], c.b[:, j], 0.06).d.max() < 0


def test_the_shoulder_offset_stays_clear_of_the_body_over_the_whole_s0_range() -> None:
    q = np.tile(LEFT.pose("neutral"), (400, 1))
    q[:, 0] = np.linspace(LEFT.lower[0], LEFT.upper[0], 400)
    c = link_capsules(LEFT, q, frame="body")
    for o in body_obstacles():
        d = [float(shape_distance(Capsule(c.a[s, 1], c.b[s, 1], 0.06), o.shape).d) for s in range(400)]
        assert min(d) > 0.005, o.name


# ---- ProximityModel --------------------------------------------------------------------------
def _random_scene(rng: np.random.Generator, arm, q: np.ndarray, k: int = 6) -> Scene:
    """Spheres, capsules and boxes near the links of ``arm`` at ``q``, some moving."""
    caps = link_capsules(arm, q, frame="body")
    obs = []
    for i in range(k):
        link = rng.integers(1, 7)
        p = caps.a[link] + rng.uniform() * (caps.b[link] - caps.a[link]) + rng.normal(scale=0.12, size=3)
        kind = i % 3
        if kind == 0:
            shape = Sphere(p, rng.uniform(0.02, 0.1))
        elif kind == 1:
            shape = Capsule(p, p + rng.normal(scale=0.15, size=3), rng.uniform(0.02, 0.08))
        else:
            shape = Box(p, rng.uniform(0.02, 0.12, 3), quaternion=rng.normal(size=4))
        motion = {"velocity": rng.normal(scale=0.2, size=3)} if i % 2 else {}
        if i == 4:
            motion = {"waypoints": [[0.0, *p], [1.0, *(p + 0.1)], [3.0, *(p - 0.2)]]}
        obs.append(Obstacle(f"o{i}", shape, **motion))
    return Scene(obs)


def test_proximity_distances_and_points_agree_with_the_shapes_and_coal() -> None:
    rng = np.random.default_rng(SEED)
    Q = sample_configurations(LEFT, 20, rng=SEED)
    checked = 0
    for q in Q:
        scene = _random_scene(rng, LEFT, q)
        t = float(rng.uniform(0.0, 3.0))
        model = ProximityModel(LEFT, scene, other_arm=RIGHT, influence=10.0)
        qo = RIGHT.pose("neutral")
        prox = model.compute(q, t, q_other=qo)
        caps = link_capsules(LEFT, q, frame="body", check_limits=False)
        caps_o = link_capsules(RIGHT, qo, frame="body")
        placed = scene.at(t).shapes
        body = [o.shape for o in body_obstacles()]
        for i in range(len(prox.d)):
            k, o, kind = int(prox.link[i]), int(prox.other[i]), int(prox.kind[i])
            link = Capsule(caps.a[k], caps.b[k], caps.radius[k])
            if kind == KIND_OBSTACLE:
                other = placed[o]
            elif kind == KIND_BODY:
                other = body[o]
            else:
                c = caps if kind == KIND_SELF else caps_o
                other = Capsule(c.a[o], c.b[o], c.radius[o])
            ref = shape_distance(link, other)
            assert prox.d[i] == pytest.approx(float(ref.d), abs=1e-12)
            np.testing.assert_allclose(
                prox.p_link[i] - prox.p_other[i], prox.d[i] * prox.normal[i], atol=1e-12
            )
            checked += 1
        # the obstacles once more through coal
        for i in np.where(prox.kind == KIND_OBSTACLE)[0]:
            k, o = int(prox.link[i]), int(prox.other[i])
            shape = placed[o]
            g2, T2 = _coal_shape(shape)
            g1, T1 = _coal_capsule(caps.a[k], caps.b[k], caps.radius[k])
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            req.enable_signed_distance = True
            coal.distance(g1, T1, g2, T2, req, res)
            assert prox.d[i] == pytest.approx(res.min_distance, abs=1e-9)
    assert checked > 20 * 40


def _coal_capsule(a, b, r):
    """A coal capsule (axis along its local z, centred) and its placement."""
    L = float(np.linalg.norm(b - a))
    z = (b - a) / L
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, L), coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), (a + b) / 2)


def _coal_shape(shape):
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), coal.Transform3s(np.eye(3), shape.center)
    if isinstance(shape, Capsule):
        return _coal_capsule(shape.a, shape.b, shape.radius)
    return coal.Box(*(2 * shape.half_extents)), coal.Transform3s(shape.rotation, shape.center)


def test_proximity_grad_and_ddt_match_finite_differences() -> None:
    rng = np.random.default_rng(SEED + 1)
    Q = sample_configurations(LEFT, 25, rng=SEED + 1)
    qo = sample_configurations(RIGHT, 25, rng=SEED + 2)
    worst = worst_t = worst_o = 0.0
    pairs = deep = 0
    for q, q_o in zip(Q, qo, strict=True):
        scene = _random_scene(rng, LEFT, q)
        t = float(rng.uniform(0.05, 2.9))
        qd_o = rng.normal(size=7)
        model = ProximityModel(LEFT, scene, other_arm=RIGHT, influence=10.0)
        prox = model.compute(q, t, q_other=q_o, qdot_other=qd_o)
        # pairs whose closest points are not unique (d not differentiable) are rare; skip the touching ones
        keep = np.abs(prox.d) > 1e-4
        G = numjac(lambda x, m=model, t=t, q_o=q_o: m.compute(x, t, q_other=q_o).d, q)
        err = np.abs(G - prox.grad)[keep]
        worst = max(worst, float(err.max()))
        h = 1e-6
        dt = (model.compute(q, t + h, q_other=q_o).d - model.compute(q, t - h, q_other=q_o).d) / (2 * h)
        moving = keep & (prox.kind == KIND_OBSTACLE)
        worst_t = max(worst_t, float(np.abs(dt - prox.ddt)[moving].max()))
        do = (
            model.compute(q, t, q_other=q_o + h * qd_o).d - model.compute(q, t, q_other=q_o - h * qd_o).d
        ) / (2 * h)
        arm = keep & (prox.kind == KIND_OTHER_ARM)
        worst_o = max(worst_o, float(np.abs(do - prox.ddt)[arm].max()))
        assert np.all(prox.ddt[(prox.kind == KIND_BODY) | (prox.kind == KIND_SELF)] == 0.0)
        pairs += int(keep.sum())
        deep += int((keep & (prox.d < -0.02)).sum())
    assert deep > 25, deep  # penetrating pairs (the box's zonotope depth) are differentiated too
    assert worst < 1e-6 and worst_t < 1e-6 and worst_o < 1e-6, (worst, worst_t, worst_o)
    assert pairs > 25 * 60


def test_proximity_keeps_only_the_pairs_within_the_influence_distance() -> None:
    q = LEFT.pose("thesis_start")
    full = ProximityModel(LEFT, other_arm=RIGHT, influence=10.0).compute(q, q_other=RIGHT.pose("neutral"))
    near = ProximityModel(LEFT, other_arm=RIGHT, influence=0.15).compute(q, q_other=RIGHT.pose("neutral"))
    assert len(near.d) == int((full.d < 0.15).sum()) > 0
    assert set(full.link.tolist()) == set(range(1, 7))  # the s0 column is never the driven side
    none = ProximityModel(LEFT, body=False, self_collision=False).compute(q)
    assert none.d.shape == (0,) and none.grad.shape == (0, 7)


def test_proximity_sees_penetration_and_the_other_arm() -> None:
    q = LEFT.pose("thesis_start")
    elbow = link_capsules(LEFT, q, frame="body").b[2]
    model = ProximityModel(LEFT, [Obstacle("ball", Sphere(elbow, 0.1))], body=False, self_collision=False)
    prox = model.compute(q)
    assert prox.d.min() == pytest.approx(-0.16, abs=1e-9)  # the ball's centre on the axis point
    assert model.pair_name(prox, int(np.argmin(prox.d))) in (
        "upper_arm / obstacle ball",
        "elbow / obstacle ball",
    )
    with pytest.raises(InputError, match="q_other is required"):
        ProximityModel(LEFT, other_arm=RIGHT).compute(q)
    with pytest.raises(InputError, match="q must be finite"):
        model.compute([0, 0, np.nan, 0, 0, 0, 0])
    with pytest.raises(InputError, match="influence must be in"):
        ProximityModel(LEFT, influence=0.0)
    assert CAPSULE_NAMES[int(prox.link[0])] in CAPSULE_NAMES


def test_a_mounted_gripper_is_inside_the_hand_capsule() -> None:
    arm = br.baxter.left_arm(tool="electric_gripper")
    q = arm.pose("thesis_start")
    tip = arm.fk(q, frame="body")[:3, 3]  # the finger tips, 0.158 m past the hand frame
    np.testing.assert_allclose(link_capsules(arm, q, frame="body").b[6], tip, atol=1e-12)
    model = ProximityModel(arm, [Obstacle("ball", Sphere(tip + [0.03, 0.02, -0.1], 0.02))], body=False)
    prox = model.compute(q)
    hand = np.where(prox.kind == KIND_OBSTACLE)[0]
    i = hand[np.argmin(prox.d[hand])]
    assert CAPSULE_NAMES[int(prox.link[i])] == "hand"
    # without the gripper the ball is 0.158 m further from the hand capsule's end
    bare = ProximityModel(LEFT, [Obstacle("ball", Sphere(tip + [0.03, 0.02, -0.1], 0.02))], body=False)
    assert bare.compute(q).d.min() > prox.d[i] + 0.05
    G = numjac(lambda x: model.compute(x).d, q)
    np.testing.assert_allclose(G[hand], prox.grad[hand], atol=1e-7)
