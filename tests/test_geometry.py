"""Link capsules, sphere distances and their gradient, taught postures, obstacle scenarios."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import baxter_redundancy as br
from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import (
    CAPSULE_NAMES,
    Scenario,
    TeachResult,
    link_capsules,
    min_sphere_distance,
    obstacle_scenarios,
    segment_point_distance,
    soft_min_sphere_distance,
    sphere_distance,
    sphere_distance_gradient,
    teach_posture,
)
from baxter_redundancy.kinematics import pose_error
from baxter_redundancy.robots.baxter import data as baxter_data
from baxter_redundancy.testing import numjac

ARM = br.baxter.left_arm()
RNG_SEED = 20261212


def _random_q(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random configurations well inside the joint limits, (n, 7)."""
    mid, half = (ARM.lower + ARM.upper) / 2, (ARM.upper - ARM.lower) / 2
    return mid + 0.9 * half * rng.uniform(-1.0, 1.0, size=(n, 7))


def _brute_segment_distance(a: np.ndarray, b: np.ndarray, p: np.ndarray, samples: int = 20001) -> float:
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return float(np.min(np.linalg.norm(a + t * (b - a) - p, axis=1)))


# ---- capsules --------------------------------------------------------------------
def test_capsules_run_between_the_frame_origins_and_end_at_the_tool() -> None:
    q = ARM.pose("thesis_start")
    caps = link_capsules(ARM, q, frame="body")
    O = ARM.frames(q, frame="body")[:, :3, 3]
    assert caps.names == CAPSULE_NAMES and len(caps.names) == 7
    assert caps.a.shape == caps.b.shape == (7, 3)
    np.testing.assert_allclose(caps.a[:6], O[:6], atol=1e-15)
    np.testing.assert_allclose(caps.b[:5], O[1:6], atol=1e-15)
    np.testing.assert_allclose(caps.b[6], ARM.fk(q, frame="body")[:3, 3], atol=1e-15)
    # the w2 joint splits the hand axis: 0.115975 m from w1 (URDF left_w2 origin x)
    np.testing.assert_allclose(np.linalg.norm(caps.b[5] - O[6]), baxter_data.W1_TO_W2, atol=1e-12)
    np.testing.assert_allclose(caps.a[6], caps.b[5])
    # link lengths are the DH lengths (L0, L1, L2, L3, L4)
    lengths = np.linalg.norm(caps.b - caps.a, axis=-1)
    np.testing.assert_allclose(
        lengths[:5], [baxter_data.L0, baxter_data.L1, baxter_data.L2, baxter_data.L3, 0.37429]
    )
    # radii from the URDF collision cylinders
    np.testing.assert_array_equal(caps.radius, [baxter_data.CAPSULE_RADIUS[n] for n in CAPSULE_NAMES])
    assert np.all((caps.radius > 0.03) & (caps.radius < 0.1))


def test_capsules_with_a_tool_offset_reach_the_tool_point() -> None:
    arm = br.baxter.left_arm(tool="electric_gripper")
    q = arm.pose("neutral")
    caps = link_capsules(arm, q)
    np.testing.assert_allclose(caps.b[6], arm.fk(q)[:3, 3], atol=1e-15)
    assert (
        np.linalg.norm(caps.b[6] - caps.a[6]) > np.linalg.norm(link_capsules(ARM, q).b[6] - caps.a[6]) + 0.1
    )


def test_capsules_in_body_and_base_frames_agree() -> None:
    q = _random_q(np.random.default_rng(RNG_SEED), 4)
    base, body = link_capsules(ARM, q), link_capsules(ARM, q, frame="body")
    T = ARM.T_body_base
    np.testing.assert_allclose(body.a, base.a @ T[:3, :3].T + T[:3, 3], atol=1e-14)
    np.testing.assert_allclose(body.b, base.b @ T[:3, :3].T + T[:3, 3], atol=1e-14)


# ---- distances ---------------------------------------------------------------------
def test_segment_point_distance_matches_brute_force_sampling() -> None:
    rng = np.random.default_rng(RNG_SEED)
    a, b, p = rng.normal(size=(3, 50, 3))
    d, t, c = segment_point_distance(a, b, p)
    for i in range(50):
        brute = _brute_segment_distance(a[i], b[i], p[i])
        assert d[i] <= brute + 1e-12
        assert d[i] == pytest.approx(brute, abs=1e-6)
    assert np.all((t >= 0) & (t <= 1))
    np.testing.assert_allclose(np.linalg.norm(c - p, axis=-1), d)
    # beyond the end points the closest point is the end point
    assert segment_point_distance([0, 0, 0], [1, 0, 0], [2, 1, 0])[0] == pytest.approx(np.sqrt(2))
    assert segment_point_distance([0, 0, 0], [1, 0, 0], [-3, 0, 4])[0] == pytest.approx(5.0)
    # a zero-length segment is a point
    assert segment_point_distance([1, 1, 1], [1, 1, 1], [1, 1, 3])[0] == pytest.approx(2.0)


def test_sphere_distance_matches_brute_force_sampling_of_the_links() -> None:
    rng = np.random.default_rng(RNG_SEED + 1)
    for q in _random_q(rng, 6):
        caps = link_capsules(ARM, q)
        for _ in range(4):
            center = caps.a[rng.integers(7)] + rng.normal(scale=0.15, size=3)
            radius = float(rng.uniform(0.0, 0.1))
            d = sphere_distance(ARM, q, center, radius)
            assert d.shape == (7,)
            for k in range(7):
                brute = _brute_segment_distance(caps.a[k], caps.b[k], center) - caps.radius[k] - radius
                assert d[k] == pytest.approx(brute, abs=1e-6)


def test_sign_negative_inside_zero_at_contact_positive_outside() -> None:
    q = ARM.pose("thesis_start")
    caps = link_capsules(ARM, q, frame="body")
    k = CAPSULE_NAMES.index("upper_arm")
    mid = 0.5 * (caps.a[k] + caps.b[k])
    axis = (caps.b[k] - caps.a[k]) / np.linalg.norm(caps.b[k] - caps.a[k])
    normal = np.cross(axis, [0.0, 1.0, 0.0])  # perpendicular to the upper arm
    r_link, R = caps.radius[k], 0.05
    # center on the link axis: penetration depth r_link + R
    assert sphere_distance(ARM, q, mid, R, frame="body")[k] == pytest.approx(-(r_link + R))
    for gap in (-0.03, 0.0, 0.02, 0.3):
        center = mid + (r_link + R + gap) * normal
        assert sphere_distance(ARM, q, center, R, frame="body")[k] == pytest.approx(gap, abs=1e-12)
    md = min_sphere_distance(ARM, q, mid + (r_link + R - 0.01) * normal, R, frame="body")
    assert md.distance < 0 and CAPSULE_NAMES[int(md.index)] in ("upper_arm", "elbow")
    far = min_sphere_distance(ARM, q, [3.0, 3.0, 3.0], R, frame="body")
    assert far.distance > 3.0


def test_frames_agree_and_batches_match_single_calls() -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    Q = _random_q(rng, 12).reshape(3, 4, 7)
    center_base = np.array([0.4, 0.3, 0.2])
    T = ARM.T_body_base
    center_body = T[:3, :3] @ center_base + T[:3, 3]
    D = sphere_distance(ARM, Q, center_base, 0.07)
    assert D.shape == (3, 4, 7)
    np.testing.assert_allclose(sphere_distance(ARM, Q, center_body, 0.07, frame="body"), D, atol=1e-13)
    for i in range(3):
        for j in range(4):
            np.testing.assert_allclose(D[i, j], sphere_distance(ARM, Q[i, j], center_base, 0.07), atol=0)
    md = min_sphere_distance(ARM, Q, center_base, 0.07, gradient=True)
    assert md.distance.shape == md.index.shape == (3, 4) and md.gradient is not None
    assert md.gradient.shape == (3, 4, 7)
    np.testing.assert_allclose(md.distance, D.min(axis=-1))
    # per-configuration centers broadcast against the batch
    centers = rng.normal(scale=0.3, size=(3, 4, 3))
    Dc = sphere_distance(ARM, Q, centers, 0.07)
    np.testing.assert_allclose(Dc[1, 2], sphere_distance(ARM, Q[1, 2], centers[1, 2], 0.07))


@pytest.mark.parametrize("frame", ["base", "body"])
def test_distance_gradient_matches_finite_differences(frame: str) -> None:
    rng = np.random.default_rng(RNG_SEED + 3)
    arm = br.baxter.left_arm(offset=(0.02, -0.01, 0.05))  # a tool point off the z7 axis
    h = 1e-6
    for q in _random_q(rng, 8):
        caps = link_capsules(arm, q, frame=frame)
        center = caps.b[rng.integers(1, 7)] + rng.normal(scale=0.2, size=3)
        _, g = sphere_distance_gradient(arm, q, center, 0.05, frame=frame, check_limits=False)
        fd = numjac(
            lambda x, c=center: sphere_distance(arm, x, c, 0.05, frame=frame, check_limits=False), q, eps=h
        )
        np.testing.assert_allclose(g, fd, atol=1e-7)
        md = min_sphere_distance(arm, q, center, 0.05, frame=frame, gradient=True, check_limits=False)
        np.testing.assert_allclose(md.gradient, g[md.index])
    # the s0 column never moves, and a link is not moved by the joints after it
    assert np.all(g[0] == 0.0)
    assert np.all(g[CAPSULE_NAMES.index("upper_arm"), 3:] == 0.0)


def test_compiled_kernel_matches_the_numpy_reference() -> None:
    from baxter_redundancy.geometry import capsules

    rng = np.random.default_rng(RNG_SEED + 4)
    arm = br.baxter.left_arm(tool="gripper", offset=(0.01, 0.02, 0.03))
    Q = _random_q(rng, 60).reshape(6, 10, 7)
    centers = rng.normal(scale=0.4, size=(6, 10, 3))
    for frame in ("base", "body"):
        d1, g1 = capsules._distances(arm, Q, centers, 0.05, frame, True, True)
        d2, g2 = capsules._distances_numpy(arm, Q, centers, 0.05, frame, True, True)
        assert d1.shape == d2.shape == (6, 10, 7) and g1.shape == g2.shape == (6, 10, 7, 7)
        np.testing.assert_allclose(d1, d2, atol=1e-14)
        np.testing.assert_allclose(g1, g2, atol=1e-13)
    # a center exactly on a link axis: distance -(r_link + R), gradient zero, no NaN
    caps = link_capsules(arm, Q[0, 0])
    on_axis = 0.5 * (caps.a[2] + caps.b[2])
    d, g = sphere_distance_gradient(arm, Q[0, 0], on_axis, 0.05)
    assert d[2] == pytest.approx(-(caps.radius[2] + 0.05)) and np.all(g[2] == 0.0) and np.isfinite(g).all()


@settings(max_examples=60, deadline=None)
@given(
    u=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7),
    center=st.lists(st.floats(-1.2, 1.2), min_size=3, max_size=3),
    radius=st.floats(0.0, 0.3),
    straight=st.sampled_from([None, 3, 5]),
)
def test_property_distance_is_the_sampled_one_and_finite_everywhere(
    u: list[float], center: list[float], radius: float, straight: int | None
) -> None:
    q = np.clip(ARM.lower + np.asarray(u) * (ARM.upper - ARM.lower), ARM.lower, ARM.upper)
    if straight is not None:  # exact singularities: straight elbow (theta_4 = 0), wrist (theta_6 = 0)
        q[straight] = 0.0
    d, g = sphere_distance_gradient(ARM, q, center, radius)
    assert np.isfinite(d).all() and np.isfinite(g).all()
    caps = link_capsules(ARM, q)
    for k in range(7):
        brute = _brute_segment_distance(caps.a[k], caps.b[k], np.asarray(center), samples=4001)
        brute -= caps.radius[k] + radius
        # the exact distance is at most the sampled one, and less by at most a sample spacing
        spacing = np.linalg.norm(caps.b[k] - caps.a[k]) / 4000
        assert brute - spacing - 1e-12 <= d[k] <= brute + 1e-12
        assert d[k] >= -(caps.radius[k] + radius) - 1e-12
        # each gradient entry is bounded by the lever arm of the joint: |z_i x (p - o_i)| <= 1.2 m
        assert np.all(np.abs(g[k]) <= 1.2)
    assert abs(d.min() - min_sphere_distance(ARM, q, center, radius).distance) == 0.0


def test_soft_min_distance_bounds_and_gradient() -> None:
    rng = np.random.default_rng(RNG_SEED + 5)
    Q = _random_q(rng, 5)
    center = np.array([0.45, 0.35, 0.25])
    for beta in (30.0, 100.0):
        s, g = soft_min_sphere_distance(ARM, Q, center, 0.05, beta=beta)
        d = sphere_distance(ARM, Q, center, 0.05)
        assert s.shape == (5,) and g.shape == (5, 7)
        assert np.all(s <= d.min(axis=-1) + 1e-15)
        assert np.all(s >= d.min(axis=-1) - np.log(7) / beta - 1e-15)
        fd = numjac(
            lambda x, b=beta: soft_min_sphere_distance(ARM, x, center, 0.05, beta=b, check_limits=False)[0],
            Q,
            eps=1e-6,
        )
        np.testing.assert_allclose(g, fd, atol=1e-7)
    with pytest.raises(InputError, match="beta"):
        soft_min_sphere_distance(ARM, Q, center, 0.05, beta=0.0)


def test_bad_sphere_arguments_raise_input_error() -> None:
    q = ARM.pose("neutral")
    with pytest.raises(InputError, match="center"):
        sphere_distance(ARM, q, [0.0, 1.0], 0.1)
    with pytest.raises(InputError, match="center"):
        sphere_distance(ARM, q, [0.0, np.nan, 1.0], 0.1)
    with pytest.raises(InputError, match="radius"):
        sphere_distance(ARM, q, [0.0, 0.0, 1.0], -0.1)


# ---- teach_posture -----------------------------------------------------------------
def _assert_null_space_path(result: TeachResult, T_target: np.ndarray, tol: float = 1e-6) -> None:
    T = ARM.fk(result.path)
    assert np.max(np.linalg.norm(T[:, :3, 3] - T_target[:3, 3], axis=-1)) < tol
    for Ti in T[:: max(1, len(T) // 20)]:
        assert np.linalg.norm(pose_error(T_target, Ti)[3:]) < tol
    assert np.all(result.path >= ARM.lower) and np.all(result.path <= ARM.upper)


def test_teach_posture_keeps_the_tool_fixed_and_ends_clear() -> None:
    q = ARM.pose("thesis_start")
    caps = link_capsules(ARM, q, frame="body")
    k = CAPSULE_NAMES.index("elbow")
    center = caps.b[k] + np.array([0.0, 0.05, 0.05])  # touching the elbow, beside and above
    assert min_sphere_distance(ARM, q, center, 0.05, frame="body").distance < 0
    res = teach_posture(ARM, q, center, 0.05, clearance=0.08, frame="body")
    assert res.success, res.message
    assert res.method == "gradient"
    assert res.distance[0] < 0 <= 0.08 <= res.distance[-1]
    assert min_sphere_distance(ARM, res.theta_r, center, 0.05, frame="body").distance >= 0.08
    assert res.position_error < 1e-6 and res.orientation_error < 1e-6
    T0 = ARM.fk(q)
    _assert_null_space_path(res, T0)
    assert np.max(np.abs(res.theta_r - q)) > 0.1  # it really moved
    # gradient ascent: the distance grows along the path
    assert np.all(np.diff(res.distance) > 0)


def test_teach_posture_reports_failure_when_no_self_motion_clears_the_sphere() -> None:
    q = ARM.pose("thesis_start")
    wrist = link_capsules(ARM, q).b[CAPSULE_NAMES.index("wrist")]  # fixed while the hand is
    res = teach_posture(ARM, q, wrist, 0.05, clearance=0.02, max_steps=400)
    assert not res.success
    assert res.distance[-1] < 0.02
    assert res.position_error < 1e-6 and res.orientation_error < 1e-6


def test_teach_posture_sweeps_at_a_stationary_point_and_mirrors_with_the_sphere() -> None:
    q = ARM.pose("thesis_start")  # the arm lies in the plane y_B = 0.259
    above_elbow = link_capsules(ARM, q, frame="body").b[2] + np.array([0.0, 0.0, 0.08])
    res = teach_posture(ARM, q, above_elbow, 0.05, clearance=0.05, frame="body")
    # in the plane of the center the distance is stationary along the self-motion
    assert res.method == "sweep" and res.success, res.message
    assert res.distance[0] == pytest.approx(-0.03)
    assert res.distance[-1] >= 0.05
    _assert_null_space_path(res, ARM.fk(q))
    # moved 1 cm off the plane to either side: gradient ascent, and mirrored answers
    # (s0 mirrors about -pi/4, e0, w0 and w2 change sign)
    off = [
        teach_posture(ARM, q, above_elbow + [0.0, dy, 0.0], 0.05, clearance=0.05, frame="body")
        for dy in (0.01, -0.01)
    ]
    assert [r.method for r in off] == ["gradient", "gradient"] and all(r.success for r in off)
    a, b = off[0].theta_r, off[1].theta_r
    assert a[0] + np.pi / 4 == pytest.approx(-(b[0] + np.pi / 4), abs=1e-6)
    np.testing.assert_allclose(a[[1, 3, 5]], b[[1, 3, 5]], atol=1e-6)
    np.testing.assert_allclose(a[[2, 4, 6]], -b[[2, 4, 6]], atol=1e-6)
    assert abs(a[2]) > 0.3  # the elbow really swung


def test_teach_posture_fails_cleanly_at_a_local_maximum_below_the_clearance() -> None:
    s = replace(obstacle_scenarios()["body_z"], sign=-1.0, center=(0.337, 0.259, 0.409), radius=0.04)
    Q, _ = _line_run(s)
    d = min_sphere_distance(ARM, Q, s.center, s.radius, frame="body").distance
    hit = int(np.argmax(d < 0))
    assert d.min() < 0 and hit > 0
    ok = teach_posture(ARM, Q[hit], s.center, s.radius, clearance=0.08, frame="body")
    assert ok.success
    res = teach_posture(ARM, Q[hit], s.center, s.radius, clearance=0.12, frame="body")
    assert not res.success
    assert "local maximum" in res.message and "sweep found no clear posture" in res.message
    assert 0.08 < res.distance.max() < 0.12
    assert res.position_error < 1e-6 and res.orientation_error < 1e-6


# ---- the obstacle scenarios (thesis Figures 3.2 and 3.3) -------------------------
def _line_run(
    scenario: Scenario, theta_r: np.ndarray | None = None, k1: float = 0.0, dt: float = 0.01
) -> tuple[np.ndarray, np.ndarray]:
    """qdot = J+ (rdot* + H1 e) + k1 (I - J+ J) (theta_r - q), Euler at 1/dt Hz, in {B}."""
    q = scenario.start_array
    T0 = ARM.fk(q, frame="body")
    u = scenario.direction * scenario.speed
    Q, errors = [q], []
    for k in range(round(scenario.duration / dt)):
        T_des = T0.copy()
        T_des[:3, 3] += u * k * dt
        e = pose_error(T_des, ARM.fk(q, frame="body"))
        J = ARM.jacobian(q, frame="body")
        qd = np.linalg.lstsq(J, np.r_[u, 0.0, 0.0, 0.0] + 5.0 * e, rcond=None)[0]
        if theta_r is not None:
            xi = theta_r - q  # (4.2) with H2 = I
            qd = qd + k1 * (xi - np.linalg.lstsq(J, J @ xi, rcond=None)[0])
        q = q + dt * qd
        Q.append(q)
        errors.append(np.linalg.norm(e[:3]))
    return np.array(Q), np.array(errors)


def test_scenarios_are_the_thesis_experiments() -> None:
    sc = obstacle_scenarios()
    assert set(sc) == {"body_y", "body_z"}
    for s in sc.values():
        assert s.frame == "body" and s.side == "left" and s.tool == "hand"
        np.testing.assert_allclose(s.start_array, ARM.pose("thesis_start"))
        assert s.speed * s.duration == pytest.approx(0.2)
        np.testing.assert_allclose(np.linalg.norm(s.direction), 1.0)
    assert sc["body_y"].axis == "y" and sc["body_z"].axis == "z"


@pytest.mark.parametrize("name", ["body_y", "body_z"])
def test_scenario_uncontrolled_collides_taught_posture_and_controlled_run_are_clear(name: str) -> None:
    s = obstacle_scenarios()[name]
    Q, err = _line_run(s)
    # the line is reachable and tracked
    assert np.all((Q >= ARM.lower) & (Q <= ARM.upper))
    assert err.max() < 1e-4
    # the hand's line stays far from the ball: only the links hit it
    p0 = ARM.fk(Q[0], frame="body")[:3, 3]
    line_gap = segment_point_distance(p0, p0 + s.direction * s.speed * s.duration, s.center_array)[0]
    assert line_gap > s.radius + 0.2
    md = min_sphere_distance(ARM, Q, s.center, s.radius, frame="body")
    assert md.distance[0] > 0.05  # clear at the start
    assert md.distance.min() < -0.04  # uncontrolled: collides
    hit = int(np.argmax(md.distance < 0))
    assert CAPSULE_NAMES[int(md.index[hit])] in ("upper_arm", "elbow", "forearm")
    assert 1.0 < hit * 0.01 < 3.0
    # teach theta_r at the hit pose
    res = teach_posture(ARM, Q[hit], s.center, s.radius, clearance=s.teach_clearance, frame="body")
    assert res.success, res.message
    assert (
        min_sphere_distance(ARM, res.theta_r, s.center, s.radius, frame="body").distance >= s.teach_clearance
    )
    _assert_null_space_path(res, ARM.fk(Q[hit]))
    # controlled: stays clear and on the line
    Qc, err_c = _line_run(s, res.theta_r, k1=s.k1)
    assert np.all((Qc >= ARM.lower) & (Qc <= ARM.upper))
    assert err_c.max() < 1e-3
    mdc = min_sphere_distance(ARM, Qc, s.center, s.radius, frame="body")
    assert mdc.distance.min() > 0.04


# ---- 3D pictures -------------------------------------------------------------------
def test_figure_compare_and_postures_draw_and_save(tmp_path: Path) -> None:
    import matplotlib.image as mpimg
    from mpl_toolkits.mplot3d import Axes3D

    from baxter_redundancy.plots.arm3d import arm_points, draw_arm, figure_compare, figure_postures

    s = obstacle_scenarios()["body_y"]
    Q, _ = _line_run(s)
    hit = int(np.argmax(min_sphere_distance(ARM, Q, s.center, s.radius, frame="body").distance < 0))
    res = teach_posture(ARM, Q[hit], s.center, s.radius, clearance=s.teach_clearance, frame="body")
    Qc, _ = _line_run(s, res.theta_r, k1=s.k1)
    p0 = ARM.fk(Q[0], frame="body")[:3, 3]
    line = np.array([p0, p0 + s.direction * s.speed * s.duration])

    fig = figure_compare(ARM, Q, Qc, s, desired_path=line, ghosts=4, mark=(hit, None))
    axes = fig.get_axes()
    assert len(axes) == 2 and all(isinstance(ax, Axes3D) for ax in axes)
    # 3 faded postures (links only), the last posture (links, joints, tool), the marked
    # posture (3 lines, uncontrolled side only), the desired and the tool paths
    assert [len(ax.lines) for ax in axes] == [3 + 3 + 3 + 2, 3 + 3 + 2]
    assert [len(ax.collections) for ax in axes] == [1, 1]  # the sphere
    assert axes[0].get_title().startswith("uncontrolled") and axes[1].get_title() == "controlled"
    assert axes[0].get_xlim() == axes[1].get_xlim() and axes[0].get_zlim() == axes[1].get_zlim()
    # the last tool point of the drawing is the tool position of the last configuration
    tool_dots = axes[1].lines[5]  # the last posture's tool dot (no mark on this side)
    x, y, z = axes[0].lines[-3].get_data_3d()  # the uncontrolled last posture's tool dot
    np.testing.assert_allclose([x[0], y[0], z[0]], ARM.fk(Q[-1], frame="body")[:3, 3])
    x, y, z = tool_dots.get_data_3d()
    np.testing.assert_allclose([x[0], y[0], z[0]], ARM.fk(Qc[-1], frame="body")[:3, 3])
    out = tmp_path / "compare.png"
    fig.savefig(out, dpi=60)
    img = mpimg.imread(out)
    assert img.shape[0] > 200 and img.shape[1] > 2 * img.shape[0] * 0.8  # side by side
    assert img[..., :3].std() > 0.05  # not blank

    fig2 = figure_postures(
        ARM, [Q[0], Q[hit], res.theta_r], ["start", "hit", "taught"], obstacle=(s.center, s.radius)
    )
    (ax,) = fig2.get_axes()
    assert len(ax.lines) == 9 and len(ax.collections) == 1
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["start", "hit", "taught"]
    fig2.savefig(tmp_path / "postures.png", dpi=60)
    assert (tmp_path / "postures.png").stat().st_size > 10_000

    # the base-frame polyline is the body-frame one moved by T_body_base
    T = ARM.T_body_base
    np.testing.assert_allclose(
        arm_points(ARM, Q[0], "body"), arm_points(ARM, Q[0], "base") @ T[:3, :3].T + T[:3, 3], atol=1e-14
    )
    with pytest.raises(InputError):
        draw_arm(axes[0], ARM, Q[:2])
    with pytest.raises(InputError):
        figure_compare(ARM, Q[:, :6], Qc)
