"""Certified extrema of w (analysis.certify): the polynomial, the bounds, the singularity certificate."""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.analysis import certify as C

SEARCH_MAX_W = 0.1401353  # `search`'s refined max w on Baxter (README), to its 7 digits


@pytest.fixture(scope="module")
def left() -> br.Arm:
    return br.baxter.left_arm()


@pytest.fixture(scope="module")
def poly(left: br.Arm) -> C.ManipulabilityPolynomial:
    return C.manipulability_polynomial(left)


@pytest.fixture(scope="module")
def cmax(left: br.Arm) -> C.CertifiedExtreme:
    return C.certify_max(left, rel_tol=1e-6)


# --------------------------------------------------------------------------- the polynomial
def test_degree_bounds() -> None:
    assert C.degree_bounds(7) == (0, 2, 4, 6, 4, 2, 0)
    assert C.degree_bounds(6) == (0, 2, 4, 4, 2, 0)
    with pytest.raises(br.InputError, match="n >= 6"):
        C.degree_bounds(5)


def test_polynomial_equals_manipulability(left: br.Arm, poly: C.ManipulabilityPolynomial) -> None:
    rng = np.random.default_rng(22)
    q = rng.uniform(left.lower, left.upper, size=(2000, 7))
    w = np.asarray(left.manipulability(q))
    np.testing.assert_allclose(poly(q), w**2, rtol=0, atol=1e-12)
    assert np.abs(poly(q) - w**2).max() <= poly.eps  # the certificate's own error bound holds
    # joints 1 and 7 are dropped (the module's facts 1-2); Baxter's degrees come out below the bounds
    assert sorted(poly.joints) == [1, 2, 3, 4, 5]
    assert poly.degree == (0, 2, 4, 4, 4, 2, 0)
    assert poly.terms == 5 * 9 * 9 * 9 * 3  # joint 6 has only frequencies 0 and 2
    assert poly.eps < 1e-9 * float(w.max() ** 2)


def test_w_does_not_depend_on_the_tool_nor_on_joints_1_and_7(
    left: br.Arm, poly: C.ManipulabilityPolynomial
) -> None:
    # a tool far off the last axis: w (6 rows) is the same function, so the same polynomial applies
    T = np.eye(4)
    T[:3, 3] = [0.05, -0.08, 0.2]
    arm = left.with_tool(T)
    rng = np.random.default_rng(7)
    q = rng.uniform(left.lower, left.upper, size=(500, 7))
    w = np.asarray(arm.manipulability(q))
    np.testing.assert_allclose(poly(q), w**2, rtol=0, atol=1e-12)
    q2 = q.copy()
    q2[:, [0, 6]] = rng.uniform(left.lower[[0, 6]], left.upper[[0, 6]], size=(500, 2))
    np.testing.assert_allclose(np.asarray(arm.manipulability(q2)), w, rtol=1e-12)
    p2 = C.manipulability_polynomial(arm)
    assert p2.joints == poly.joints and p2.degree == poly.degree


def test_taylor_derivatives_match_finite_differences(poly: C.ManipulabilityPolynomial, left: br.Arm) -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(left.lower, left.upper)
    f, g, H = poly.taylor(q)
    assert f == pytest.approx(float(left.manipulability(q)) ** 2, abs=1e-13)
    e = 1e-6
    for a, j in enumerate(poly.joints):
        dq = np.zeros(7)
        dq[j] = e
        fp, gp, _ = poly.taylor(q + dq)
        fm, gm, _ = poly.taylor(q - dq)
        assert g[a] == pytest.approx((fp - fm) / (2 * e), abs=1e-9)
        np.testing.assert_allclose(H[a], (gp - gm) / (2 * e), atol=1e-8)


# --------------------------------------------------------------------------- the maximum
def test_certified_max_contains_search_value(cmax: C.CertifiedExtreme, left: br.Arm) -> None:
    assert cmax.kind == "max"
    assert cmax.lower <= cmax.upper <= cmax.lower * (1 + 1e-6)
    # search's refined 0.1401353 (7 digits) lies in the interval
    assert cmax.lower <= SEARCH_MAX_W + 5e-8 and SEARCH_MAX_W - 5e-8 <= cmax.upper
    # the maximiser is inside the limits and attains the lower bound
    assert np.all(cmax.q >= left.lower) and np.all(cmax.q <= left.upper)
    assert cmax.w >= cmax.lower
    # a local optimiser on the real kinematics started there cannot exceed the certified upper bound
    from baxter_redundancy.analysis.refine import refine_max

    rng = np.random.default_rng(5)
    starts = np.vstack([cmax.q, rng.uniform(left.lower, left.upper, size=(4, 7))])
    ref = refine_max(left, starts)
    assert cmax.lower - 1e-12 <= ref.best.w <= cmax.upper
    c = cmax.certificate
    assert c.boxes > 0 and c.pruned > 0 and c.evaluations == 2 * c.boxes + 1 and c.depth > 10
    assert c.rounding["eps_polynomial_w2"] < 1e-10
    d = cmax.to_json()
    assert d["lower"] == cmax.lower and d["certificate"]["polynomial"]["terms"] == 10935


def test_right_arm_is_the_mirror_image(poly: C.ManipulabilityPolynomial) -> None:
    """The right arm is the left chain on a mirrored mount; w ignores the mount, so the certificate is the same."""
    right = br.baxter.right_arm()
    pr = C.manipulability_polynomial(right)
    assert pr.joints == poly.joints
    np.testing.assert_allclose(pr.coef, poly.coef, rtol=0, atol=1e-16)
    rng = np.random.default_rng(4)
    q = rng.uniform(right.lower, right.upper, size=(200, 7))
    np.testing.assert_allclose(pr(q), np.asarray(right.manipulability(q)) ** 2, rtol=0, atol=1e-12)


def test_user_box_and_fixed_joint(left: br.Arm, cmax: C.CertifiedExtreme) -> None:
    box = np.array([left.lower, left.upper])
    box[:, 3] = [0.5, 1.0]  # the elbow e1 restricted away from the maximiser (e1 = 1.40)
    r = C.certify_max(left, rel_tol=1e-6, box=box)
    assert r.upper < cmax.lower  # strictly worse than the global maximum
    assert 0.5 <= r.q[3] <= 1.0 and r.w >= r.lower
    rng = np.random.default_rng(11)
    q = rng.uniform(box[0], box[1], size=(3000, 7))
    assert np.asarray(left.manipulability(q)).max() <= r.upper


@pytest.mark.slow  # about 30 s (mpmath intervals on a few thousand boxes)
def test_bounds_hold_against_interval_arithmetic(left: br.Arm, poly: C.ManipulabilityPolynomial) -> None:
    """Independent check: mpmath interval arithmetic on the DH chain (not the polynomial, not the kernels).

    On 2000 random boxes, the certified bound of w^2 must be at least the interval enclosure's upper
    end of the exact w^2 at a point of the box (the centre of even boxes, a random point of odd ones).
    """
    mp = pytest.importorskip("mpmath")
    iv = mp.iv
    iv.prec = 64
    ch = left.chain
    rng = np.random.default_rng(2022)
    nbox = 2000
    c = rng.uniform(left.lower, left.upper, size=(nbox, 7))
    h = np.exp(rng.uniform(np.log(1e-6), np.log(0.3), size=(nbox, 1))) * rng.uniform(0.2, 1.0, size=(nbox, 7))
    lo = np.maximum(c - h, left.lower)
    hi = np.minimum(c + h, left.upper)
    _, ub = poly.box_bounds(lo, hi)
    pts = lo + rng.uniform(size=lo.shape) * (hi - lo)
    pts[::2] = 0.5 * (lo[::2] + hi[::2])
    P = poly(pts)
    margin = poly.eps + poly.gamma * poly.S0  # the claimed |computed P - w^2| at a point

    def w2_enclosure(q: np.ndarray) -> tuple[float, float]:
        R = iv.matrix(np.eye(3).tolist())
        o = iv.matrix([[0], [0], [0]])
        zs, os_ = [], []
        for i in range(7):
            ca, sa = iv.cos(iv.mpf(ch.alpha[i])), iv.sin(iv.mpf(ch.alpha[i]))
            th = iv.mpf(q[i]) + iv.mpf(ch.offset[i])
            ct, st = iv.cos(th), iv.sin(th)
            Rx = iv.matrix([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
            Rz = iv.matrix([[ct, -st, 0], [st, ct, 0], [0, 0, 1]])
            o = o + R * iv.matrix([[iv.mpf(ch.a[i])], [0], [0]])
            R = R * Rx * Rz
            o = o + R * iv.matrix([[0], [0], [iv.mpf(ch.d[i])]])
            zs.append([R[0, 2], R[1, 2], R[2, 2]])
            os_.append([o[0], o[1], o[2]])
        p = os_[-1]  # w does not depend on the reference point: the flange origin
        J = [[None] * 7 for _ in range(6)]
        for k in range(7):
            z, r = zs[k], [p[m] - os_[k][m] for m in range(3)]
            v = [z[1] * r[2] - z[2] * r[1], z[2] * r[0] - z[0] * r[2], z[0] * r[1] - z[1] * r[0]]
            for m in range(3):
                J[m][k], J[3 + m][k] = v[m], z[m]
        M = [[sum((J[a][k] * J[b][k] for k in range(7)), iv.mpf(0)) for b in range(6)] for a in range(6)]
        det = iv.mpf(1)
        for k in range(6):  # Gaussian elimination (M is symmetric positive semi-definite)
            det *= M[k][k]
            for a in range(k + 1, 6):
                f = M[a][k] / M[k][k]
                for b in range(k, 6):
                    M[a][b] = M[a][b] - f * M[k][b]
        return float(det.a), float(det.b)

    checked = 0
    for b in range(nbox):
        elo, ehi = w2_enclosure(pts[b])
        if not ehi - elo < 1e-12:  # a wide enclosure (near-singular pivot) proves nothing
            continue
        assert ub[b] >= ehi, (b, ub[b], ehi)
        # the rounding margin claim, checked independently: the float polynomial is within it
        assert elo - margin <= P[b] <= ehi + margin, (b, P[b], elo, ehi, margin)
        checked += 1
    assert checked > 1900


# --------------------------------------------------------------------------- the minimum
def test_minimum_is_a_verified_singularity(left: br.Arm) -> None:
    r = C.certify_min(left)
    assert r.lower == 0.0 and r.upper == 0.0
    s = r.singularity
    assert s is not None and 0.0 < s.contraction < 1.0
    J = left.jacobian(s.q)
    assert np.linalg.svd(J, compute_uv=False)[-1] < 1e-12
    assert np.linalg.norm(J.T @ s.u) < 1e-12 and np.linalg.norm(s.u) == pytest.approx(1.0)
    lo, hi = left.lower[list(s.joints)], left.upper[list(s.joints)]
    assert np.all(s.q_box[:, 0] >= lo) and np.all(s.q_box[:, 1] <= hi)
    assert np.all(s.q_box[:, 0] <= s.q[list(s.joints)]) and np.all(s.q[list(s.joints)] <= s.q_box[:, 1])


def test_verify_singularity_refuses_a_regular_posture(left: br.Arm, cmax: C.CertifiedExtreme) -> None:
    with pytest.raises(br.ConfigError, match="no verified singular"):
        C.verify_singularity(left, cmax.q)


def test_minimum_over_a_regular_box(left: br.Arm, cmax: C.CertifiedExtreme) -> None:
    box = np.clip(np.array([cmax.q - 0.2, cmax.q + 0.2]), left.lower, left.upper)
    r = C.certify_min(left, box=box)
    assert r.singularity is None
    assert 0 < r.lower <= r.upper <= r.lower * (1 + 1e-6)
    assert r.w <= r.upper * (1 + 1e-12)
    rng = np.random.default_rng(9)
    q = rng.uniform(box[0], box[1], size=(3000, 7))
    assert np.asarray(left.manipulability(q)).min() >= r.lower


def test_joint_map(left: br.Arm) -> None:
    m = C.certified_joint_map(left, 3, [0.0, 1.0], rel_tol=1e-5)
    assert np.all(m.best_lower <= m.best_upper)
    # e1 = 0: the straight elbow is singular whatever the others: the worst is a verified 0
    assert m.worst_upper[0] == 0.0 and m.worst[0].singularity is not None
    for b in m.best:
        assert b.q[3] in (0.0, 1.0) and b.w >= b.lower


# --------------------------------------------------------------------------- inputs
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rel_tol": 0.0}, "rel_tol"),
        ({"rel_tol": float("nan")}, "rel_tol"),
        ({"box": [[0.0] * 7]}, "shape"),
        ({"box": [[0.0] * 7, [-0.1] * 7]}, "exceeds"),
        ({"box": [[-9.0] * 7, [0.0] * 7]}, "leaves its limits"),
        ({"workers": 0}, "workers"),
    ],
)
def test_bad_arguments(left: br.Arm, kwargs: dict, match: str) -> None:
    with pytest.raises(br.InputError, match=match):
        C.certify_max(left, **kwargs)


# --------------------------------------------------------------------------- CLI
@pytest.mark.slow  # about 45 s under load (a whole `search` run, then the certificate)
def test_cli_search_certify(tmp_path) -> None:
    import json

    from typer.testing import CliRunner

    from baxter_redundancy.cli import app

    runner = CliRunner()
    bad = runner.invoke(app, ["search", "--certify", "--certify-tol", "0", "--out", str(tmp_path / "bad")])
    assert bad.exit_code == 2 and "--certify-tol" in bad.output and not (tmp_path / "bad").exists()
    out = tmp_path / "out"
    args = ["search", "--step", "40", "--offsets", "0", "--top", "3", "--no-figures", "--certify"]
    r = runner.invoke(app, [*args, "--certify-tol", "1e-5", "--out", str(out)])
    assert r.exit_code == 0, r.output
    text = " ".join(r.output.split())  # the console wraps lines at its width
    assert "certified max w in [" in text and "refined max inside the interval" in text
    d = json.loads((out / "search.json").read_text())
    cm = d["certified_max"]
    assert cm["lower"] <= d["refined_max"]["w"] <= cm["upper"] <= cm["lower"] * (1 + 1e-5)
    assert cm["certificate"]["boxes_split"] > 0 and len(cm["q"]) == 7


# --------------------------------------------------------------------------- any arm
def test_a_generic_arm() -> None:
    """A random modified-DH chain (no special geometry): the polynomial is exact and the bounds hold."""
    from baxter_redundancy.kinematics.chain import DHChain

    rng = np.random.default_rng(1)
    ch = DHChain(
        tuple(f"j{i}" for i in range(7)),
        rng.uniform(-np.pi, np.pi, 7),
        rng.uniform(-0.3, 0.3, 7),
        rng.uniform(-0.3, 0.3, 7),
        rng.uniform(-1, 1, 7),
        -2.5 * np.ones(7),
        2.5 * np.ones(7),
    )
    arm = br.Arm("generic", ch, np.ones(7), np.ones(7))
    p = C.manipulability_polynomial(arm)
    assert sorted(p.joints) == [1, 2, 3, 4, 5]  # joints 1 and 7 drop out here too
    assert all(d <= b for d, b in zip(p.degree, p.degree_bound, strict=True))
    q = rng.uniform(arm.lower, arm.upper, size=(1000, 7))
    w = np.asarray(arm.manipulability(q))
    np.testing.assert_allclose(p(q), w**2, rtol=0, atol=1e-12)
    # random boxes: the certified bound is above every sampled w^2 in the box
    c = rng.uniform(arm.lower, arm.upper, size=(300, 7))
    h = rng.uniform(0.001, 0.5, size=(300, 7))
    lo, hi = np.maximum(c - h, arm.lower), np.minimum(c + h, arm.upper)
    _, ub = p.box_bounds(lo, hi)
    for b in range(300):
        pts = lo[b] + rng.uniform(size=(50, 7)) * (hi[b] - lo[b])
        assert (np.asarray(arm.manipulability(pts)) ** 2).max() <= ub[b]


def test_dask_pieces_give_the_same_interval(cmax: C.CertifiedExtreme, left: br.Arm) -> None:
    pytest.importorskip("distributed")
    r = C.certify_max(left, rel_tol=1e-4, dask_workers=2, pieces=4)
    assert r.lower <= cmax.upper and cmax.lower <= r.upper  # the same maximum
    assert r.upper <= r.lower * (1 + 1e-4) and r.w >= r.lower
    with pytest.raises(br.InputError, match="pieces"):
        C.certify_max(left, dask_workers=1, pieces=0)


# --------------------------------------------------------------------------- the URDF arms
def _urdf_arm_check(name: str, rel_tol: float) -> None:
    """certify_max on a URDF arm: the interval holds the best of a dense sample and of a local refinement."""
    from baxter_redundancy.analysis.refine import refine_max

    arm = br.robots.load(name)
    p = C.manipulability_polynomial(arm)
    assert all(d <= b for d, b in zip(p.degree, p.degree_bound, strict=True))
    assert 0 not in p.joints and arm.n - 1 not in p.joints  # joints 1 and n drop out (placement chains too)
    r = C.certify_max(arm, rel_tol=rel_tol)
    assert r.lower <= r.upper <= r.lower * (1 + rel_tol) + 1e-15
    assert np.all(r.q >= arm.lower) and np.all(r.q <= arm.upper) and r.w >= r.lower
    rng = np.random.default_rng(22)
    q = rng.uniform(arm.lower, arm.upper, size=(20000, arm.n))
    w = np.asarray(arm.manipulability(q))
    assert w.max() <= r.upper  # the dense sample never beats the certified upper bound
    np.testing.assert_allclose(p(q[:2000]), w[:2000] ** 2, rtol=0, atol=max(1e-12, 100 * p.eps))
    starts = np.vstack([r.q, q[np.argsort(-w)[:3]]])
    ref = refine_max(arm, starts)  # on the real kinematics, not the polynomial
    assert r.lower - 1e-12 <= ref.best.w <= r.upper


@pytest.mark.parametrize("name", ["panda", "iiwa14"])
def test_urdf_arm_certified_max(name: str) -> None:
    _urdf_arm_check(name, 1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["xarm7", "sawyer"])
def test_urdf_arm_certified_max_slow(name: str) -> None:
    """xArm7 and Sawyer: 4,573 and 16,838 boxes even at 1e-2 (no exact symmetry halves their box)."""
    _urdf_arm_check(name, 1e-2)


def test_box_reduction_is_exact(left: br.Arm, poly: C.ManipulabilityPolynomial) -> None:
    """The period cut and the symmetry halving: P is invariant under the maps used, the box only shrinks."""
    idx = list(poly.joints)
    lo0, hi0 = left.lower[idx].astype(float), left.upper[idx].astype(float)
    lo, hi, delta, notes = C._reduce_box(poly, lo0, hi0)
    assert np.all(lo >= lo0) and np.all(hi <= hi0) and np.prod(hi - lo) < 0.5 * np.prod(hi0 - lo0)
    assert 0 <= delta < 1e-14 and len(notes) == 2
    assert "joint 6: period 2 pi / 2" in notes[0] and "q3 -> -q3, q5 -> -q5" in notes[1]
    rng = np.random.default_rng(9)
    q = rng.uniform(left.lower, left.upper, size=(500, 7))
    q2 = q.copy()
    q2[:, [2, 4]] *= -1.0  # the symmetry found: w(q3, q5) = w(-q3, -q5)
    q2[:, 5] += np.pi  # and joint 6's period pi
    np.testing.assert_allclose(
        np.asarray(left.manipulability(q2, check_limits=False)),
        np.asarray(left.manipulability(q)),
        atol=1e-13,
    )
    # a generic chain has no such symmetry: only the period cut could apply (its limits are +-2.5 < pi)
    from baxter_redundancy.kinematics.chain import DHChain

    g = np.random.default_rng(1)
    ch = DHChain(
        tuple(f"j{i}" for i in range(7)), g.uniform(-np.pi, np.pi, 7), g.uniform(-0.3, 0.3, 7),
        g.uniform(-0.3, 0.3, 7), g.uniform(-1, 1, 7), -2.5 * np.ones(7), 2.5 * np.ones(7),
    )  # fmt: skip
    arm = br.Arm("generic", ch, np.ones(7), np.ones(7))
    pg = C.manipulability_polynomial(arm)
    ig = list(pg.joints)
    _, _, dg, ng = C._reduce_box(pg, arm.lower[ig].astype(float), arm.upper[ig].astype(float))
    assert ng == [] and dg == 0.0
