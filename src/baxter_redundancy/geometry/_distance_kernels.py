"""Numba kernels of the signed distances between capsules, spheres and oriented boxes, and the fused
proximity kernel of :class:`~baxter_redundancy.geometry.proximity.ProximityModel`.

Conventions: a capsule is a segment ``a -> b`` swept by a ball of radius r (a sphere: ``a == b``). The
signed distance of two convex shapes is their distance when apart and minus the penetration depth (the
shortest translation that separates them) when they overlap. Sweeping by a ball adds its radius to
every support function, so ``sd(capsule, X) = sd(segment, X) - r`` exactly, in both cases; the kernels
work on segments and subtract the radii.

* segment-segment: the closest points of Ericson, *Real-Time Collision Detection* (2005), 5.1.9.
* segment-box: in the box frame the squared distance of ``p(t) = a + t u`` to the box is convex and
  piecewise quadratic in t, with breakpoints where ``p(t)`` crosses a face plane; each piece is minimised
  in closed form (exact). When the segment meets the box, the penetration depth is the distance from the
  origin to the boundary of the Minkowski difference box - segment, a zonotope whose face normals are
  the box axes ``e_i`` and ``e_i x u``: the least of its support function over these 12 unit normals.

Every kernel returns (or writes) the closest points and the unit ``normal`` with
``p_1 - p_2 = d * normal`` (surface points): the direction in which moving shape 1 increases d.
Compiled lazily on first call and cached on disk (``cache=True``), with numpy's error model (every
division is guarded, so no division-by-zero checks are compiled in).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from baxter_redundancy import _numba_cache
from baxter_redundancy.kinematics import _kernels as _kin
from baxter_redundancy.robots import capsules as _models

_numba_cache.drop_stale(__file__, _kin, _models)

N_JOINTS = 7  # the proximity rows' joint count (a run's arm has 7 joints)
ARM_FIXED = 16 + 16  # packed arm after its chain table: T_body_base (4, 4), T_flange_tool (4, 4)
CAP_COLS = _models.PACK_COLUMNS  # a packed capsule row (robots.capsules.pack)
HEAD = 8  # static's head: M, W, Po, K, K_o, table columns, table columns of the other arm, E
# Columns of a packed shape row (geo); the mask (K columns: test against capsule k) ends it.
G_CODE, G_RADIUS, G_P, G_E, G_R, G_VEL, G_REF = 0, 1, 2, 5, 8, 17, 20
G_MKIND, G_WP_START, G_WP_COUNT, G_GROUP, G_INDEX, G_MASK = 23, 24, 25, 26, 27, 28

CAPSULE = 0  # geo[:, 0] shape codes of the proximity kernel
BOX = 1
FIXED = 0  # motion codes
VELOCITY = 1
WAYPOINTS = 2
KIND_OBSTACLE = 0  # Proximity.kind
KIND_BODY = 1
KIND_SELF = 2
KIND_OTHER_ARM = 3
NCOL = 18  # float columns of a proximity row: d, grad (7), ddt, normal (3), p_link (3), p_other (3)
GEO_COLS = G_MASK + 7  # Baxter's shape rows (7 capsules); a model of K capsules has G_MASK + K
# The state key of :func:`proximity_cached`: valid flag, t, q (7), q_o (7), qd_o (7), have_other, count.
KEY_VALID, KEY_T, KEY_Q, KEY_QO, KEY_QDO, KEY_HAVE, KEY_COUNT = 0, 1, 2, 9, 16, 23, 24
KEY_SIZE = 25


@njit(cache=True, inline="always", error_model="numpy")
def _clamp01(x):  # pragma: no cover - compiled
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@njit(cache=True, inline="always", error_model="numpy")
def seg_seg(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):  # pragma: no cover - compiled
    """Closest points of segments p -> q and r -> s: (t on the first, u on the second, distance)."""
    d10 = q0 - p0
    d11 = q1 - p1
    d12 = q2 - p2
    d20 = s0 - r0
    d21 = s1 - r1
    d22 = s2 - r2
    w0 = p0 - r0
    w1 = p1 - r1
    w2 = p2 - r2
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    tiny = 1e-24
    if a <= tiny and e <= tiny:
        t = 0.0
        u = 0.0
    elif a <= tiny:
        t = 0.0
        u = _clamp01(f / e)
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= tiny:
            u = 0.0
            t = _clamp01(-c / a)
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            den = a * e - b * b
            t = _clamp01((b * f - c * e) / den) if den > 1e-14 * a * e else 0.0
            u = (b * t + f) / e
            if u < 0.0:
                u = 0.0
                t = _clamp01(-c / a)
            elif u > 1.0:
                u = 1.0
                t = _clamp01((b - c) / a)
    x0 = p0 + t * d10 - r0 - u * d20
    x1 = p1 + t * d11 - r1 - u * d21
    x2 = p2 + t * d12 - r2 - u * d22
    return t, u, math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@njit(cache=True, error_model="numpy")
def seg_box_local(a0, a1, a2, u0, u1, u2, h0, h1, h2, bp):  # pragma: no cover - compiled
    """Segment ``a + t u`` (t in [0, 1]) against the box |x_i| <= h_i, all in the box frame.

    Args:
        bp: scratch (17,).

    Returns:
        (sd, t, q0, q1, q2, n0, n1, n2): signed distance of the segment (minus depth when it meets the
        box), its witness parameter t, the witness point q on the box and the unit normal n with
        ``a + t u - q = sd n`` (n: the direction moving the segment increases sd).
    """
    # ---- breakpoints where p(t) crosses a face plane, sorted (the vectors in scratch: indexable)
    bp[8] = a0
    bp[9] = a1
    bp[10] = a2
    bp[11] = u0
    bp[12] = u1
    bp[13] = u2
    bp[14] = h0
    bp[15] = h1
    bp[16] = h2
    nb = 1
    bp[0] = 0.0
    for i in range(3):
        ui = bp[11 + i]
        if ui != 0.0:
            ai = bp[8 + i]
            hi = bp[14 + i]
            tb = (-hi - ai) / ui
            if 0.0 < tb < 1.0:
                bp[nb] = tb
                nb += 1
            tb = (hi - ai) / ui
            if 0.0 < tb < 1.0:
                bp[nb] = tb
                nb += 1
    bp[nb] = 1.0
    nb += 1
    for i in range(1, nb):  # insertion sort
        x = bp[i]
        j = i - 1
        while j >= 0 and bp[j] > x:
            bp[j + 1] = bp[j]
            j -= 1
        bp[j + 1] = x
    best = np.inf
    tbest = 0.0
    inside = False
    tin = 0.0
    for k in range(nb - 1):
        t0 = bp[k]
        t1 = bp[k + 1]
        tm = 0.5 * (t0 + t1)
        A = 0.0
        B = 0.0
        out = False  # the piece is outside some face (A alone cannot tell: u_i = 0 there adds nothing)
        for i in range(3):
            ai = bp[8 + i]
            ui = bp[11 + i]
            hi = bp[14 + i]
            x = ai + tm * ui
            if x > hi:
                A += ui * ui
                B += (ai - hi) * ui
                out = True
            elif x < -hi:
                A += ui * ui
                B += (ai + hi) * ui
                out = True
        if not out and t1 > t0:  # the piece lies inside the box (or on a face): they meet
            inside = True
            tin = tm
            break
        ts = t0 if A == 0.0 else min(t1, max(t0, -B / A))
        f = 0.0
        for i in range(3):
            x = bp[8 + i] + ts * bp[11 + i]
            hi = bp[14 + i]
            e = x - min(hi, max(-hi, x))
            f += e * e
        if f < best:
            best = f
            tbest = ts
        elif f > best:  # convex: past the minimum
            break
    if not inside and best > 1e-30:
        t = tbest
        p0 = a0 + t * u0
        p1 = a1 + t * u1
        p2 = a2 + t * u2
        q0 = min(h0, max(-h0, p0))
        q1 = min(h1, max(-h1, p1))
        q2 = min(h2, max(-h2, p2))
        dist = math.sqrt(best)
        return dist, t, q0, q1, q2, (p0 - q0) / dist, (p1 - q1) / dist, (p2 - q2) / dist
    if not inside:
        tin = tbest
    # ---- penetration: least support of the zonotope box - segment over its 12 face normals
    b0 = a0 + u0
    b1 = a1 + u1
    b2 = a2 + u2
    un = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    depth = np.inf
    m0 = 0.0
    m1 = 0.0
    m2 = 1.0
    best_c = 0
    for c in range(6):
        if c < 3:
            n0 = 1.0 if c == 0 else 0.0
            n1 = 1.0 if c == 1 else 0.0
            n2 = 1.0 if c == 2 else 0.0
        else:  # e_i x u
            i = c - 3
            if i == 0:
                n0, n1, n2 = 0.0, -u2, u1
            elif i == 1:
                n0, n1, n2 = u2, 0.0, -u0
            else:
                n0, n1, n2 = -u1, u0, 0.0
            nn = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if nn <= 1e-9 * un or nn == 0.0:
                continue
            n0 /= nn
            n1 /= nn
            n2 /= nn
        for sgn in (1.0, -1.0):
            s0 = sgn * n0
            s1 = sgn * n1
            s2 = sgn * n2
            hb = h0 * abs(s0) + h1 * abs(s1) + h2 * abs(s2)
            na = s0 * a0 + s1 * a1 + s2 * a2
            nb_ = s0 * b0 + s1 * b1 + s2 * b2
            dep = hb - min(na, nb_)
            if dep < depth:
                depth = dep
                m0 = s0
                m1 = s1
                m2 = s2
                best_c = c
    na = m0 * a0 + m1 * a1 + m2 * a2
    nbv = m0 * b0 + m1 * b1 + m2 * b2
    tie = 1e-12 * (1.0 + abs(na))
    if best_c >= 3:
        # a facet e_i x u: the witness pair is the closest pair of the box edge along e_i that supports
        # the direction m, and the segment (unique unless m also lies along a box axis)
        i = best_c - 3
        mj = m1 if i == 0 else m0
        mk = m2 if i != 2 else m1
        t = tin
        if abs(mj) > 1e-12 and abs(mk) > 1e-12:
            e0 = -h0 if i == 0 else (h0 if m0 > 0.0 else -h0)
            e1 = -h1 if i == 1 else (h1 if m1 > 0.0 else -h1)
            e2 = -h2 if i == 2 else (h2 if m2 > 0.0 else -h2)
            f0 = -e0 if i == 0 else e0
            f1 = -e1 if i == 1 else e1
            f2 = -e2 if i == 2 else e2
            t, _, _ = seg_seg(a0, a1, a2, b0, b1, b2, e0, e1, e2, f0, f1, f2)
    elif abs(nbv - na) <= tie:
        t = tin  # the segment is parallel to the face: its point inside the box
    else:
        t = 0.0 if na < nbv else 1.0
    p0 = a0 + t * u0
    p1 = a1 + t * u1
    p2 = a2 + t * u2
    return -depth, t, p0 + depth * m0, p1 + depth * m1, p2 + depth * m2, m0, m1, m2


@njit(cache=True, error_model="numpy")
def capsule_capsule_many(A1, B1, r1, A2, B2, r2, out):  # pragma: no cover - compiled
    """Signed distances of N capsule pairs: out (N, 11) = d, p1 (3), p2 (3), normal (3), t1.

    Args:
        A1, B1, A2, B2: segment end points (N, 3); r1, r2: radii (N,).
        out: (N, 11): d, surface points p1, p2 with ``p1 - p2 = d n``, the normal n, t on segment 1.
    """
    for k in range(A1.shape[0]):
        t, u, dist = seg_seg(
            A1[k, 0], A1[k, 1], A1[k, 2], B1[k, 0], B1[k, 1], B1[k, 2],
            A2[k, 0], A2[k, 1], A2[k, 2], B2[k, 0], B2[k, 1], B2[k, 2],
        )  # fmt: skip
        _finish_capsule(A1[k], B1[k], r1[k], A2[k], B2[k], r2[k], t, u, dist, out[k])


@njit(cache=True, inline="always", error_model="numpy")
def _finish_capsule(a, b, r, c, e, rr, t, u, dist, row):  # pragma: no cover - compiled
    """Row d, p1, p2, n, t of two capsules from their segments' closest parameters."""
    x0 = a[0] + t * (b[0] - a[0])
    x1 = a[1] + t * (b[1] - a[1])
    x2 = a[2] + t * (b[2] - a[2])
    y0 = c[0] + u * (e[0] - c[0])
    y1 = c[1] + u * (e[1] - c[1])
    y2 = c[2] + u * (e[2] - c[2])
    if dist > 0.0:
        n0 = (x0 - y0) / dist
        n1 = (x1 - y1) / dist
        n2 = (x2 - y2) / dist
    else:  # the axes meet: any direction normal to both
        n0, n1, n2 = _perpendicular(
            b[0] - a[0], b[1] - a[1], b[2] - a[2], e[0] - c[0], e[1] - c[1], e[2] - c[2]
        )
    row[0] = dist - r - rr
    row[1] = x0 - r * n0
    row[2] = x1 - r * n1
    row[3] = x2 - r * n2
    row[4] = y0 + rr * n0
    row[5] = y1 + rr * n1
    row[6] = y2 + rr * n2
    row[7] = n0
    row[8] = n1
    row[9] = n2
    row[10] = t


@njit(cache=True, inline="always", error_model="numpy")
def _perpendicular(x0, x1, x2, y0, y1, y2):  # pragma: no cover - compiled
    """A unit vector normal to x and y (to x alone when they are parallel; z when x = 0)."""
    c0 = x1 * y2 - x2 * y1
    c1 = x2 * y0 - x0 * y2
    c2 = x0 * y1 - x1 * y0
    nc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    nx = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if nc > 1e-12 * (1.0 + nx):
        return c0 / nc, c1 / nc, c2 / nc
    if nx == 0.0:
        return 0.0, 0.0, 1.0
    # x times the axis it is least aligned with
    if abs(x0) <= abs(x1) and abs(x0) <= abs(x2):
        c0, c1, c2 = 0.0, x2, -x1
    elif abs(x1) <= abs(x2):
        c0, c1, c2 = -x2, 0.0, x0
    else:
        c0, c1, c2 = x1, -x0, 0.0
    nc = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    return c0 / nc, c1 / nc, c2 / nc


@njit(cache=True, error_model="numpy")
def _capsule_box(a0, a1, a2, b0, b1, b2, r, c, R, h, bp, row):  # pragma: no cover - compiled
    """Row d, p1, p2, n, t of capsule (a, b, r) against the box (centre c, rotation R (3, 3), half h)."""
    # into the box frame: x_local = R^T (x - c)
    d0 = a0 - c[0]
    d1 = a1 - c[1]
    d2 = a2 - c[2]
    w0 = b0 - a0
    w1 = b1 - a1
    w2 = b2 - a2
    la0 = R[0, 0] * d0 + R[1, 0] * d1 + R[2, 0] * d2
    la1 = R[0, 1] * d0 + R[1, 1] * d1 + R[2, 1] * d2
    la2 = R[0, 2] * d0 + R[1, 2] * d1 + R[2, 2] * d2
    lu0 = R[0, 0] * w0 + R[1, 0] * w1 + R[2, 0] * w2
    lu1 = R[0, 1] * w0 + R[1, 1] * w1 + R[2, 1] * w2
    lu2 = R[0, 2] * w0 + R[1, 2] * w1 + R[2, 2] * w2
    sd, t, q0, q1, q2, n0, n1, n2 = seg_box_local(la0, la1, la2, lu0, lu1, lu2, h[0], h[1], h[2], bp)
    d = sd - r
    for i in range(3):
        n = R[i, 0] * n0 + R[i, 1] * n1 + R[i, 2] * n2
        q = c[i] + R[i, 0] * q0 + R[i, 1] * q1 + R[i, 2] * q2
        ai = a0 if i == 0 else (a1 if i == 1 else a2)
        bi = b0 if i == 0 else (b1 if i == 1 else b2)
        row[1 + i] = ai + t * (bi - ai) - r * n
        row[4 + i] = q
        row[7 + i] = n
    row[0] = d
    row[10] = t


@njit(cache=True, error_model="numpy")
def capsule_box_many(A, B, r, C, R, H, out):  # pragma: no cover - compiled
    """Signed distances of N capsule-box pairs: out (N, 11) as :func:`capsule_capsule_many`.

    Args:
        A, B: capsule segments (N, 3); r: radii (N,); C: box centres (N, 3); R: rotations (N, 3, 3);
        H: half extents (N, 3).
    """
    bp = np.empty(17)
    for k in range(A.shape[0]):
        _capsule_box(A[k, 0], A[k, 1], A[k, 2], B[k, 0], B[k, 1], B[k, 2], r[k], C[k], R[k], H[k], bp, out[k])


# ------------------------------------------------------------------------------ the fused kernel
@njit(cache=True, error_model="numpy")
def arm_geometry(q, table, T, tool, caps, F, Fb, A, B):  # pragma: no cover - compiled
    """The frames of joints 0..n in {B} and the capsule ends A, B (K, 3) in {B}.

    Args:
        q: (n,); table: the chain's kernel table; T: T_body_base (4, 4); tool: T_flange_tool (4, 4);
        caps: the packed capsule model (K, CAP_COLS); F: scratch (n+1, 4, 4) (frames in {0}).
        Fb: (4, n+1, 3) receives the origins, x, y and z axes of frames {0}..{n} in {B}.

    A point p fixed in frame f <= n is ``o_f + x_f p_0 + y_f p_1 + z_f p_2`` in {B}, added in this
    order; in the tool frame (f = n + 1) it is ``o_n + T_R (R_n (tool p))``.
    """
    _kin.frames_one(q, table, F)
    n = table.shape[0]
    for i in range(n + 1):
        for r in range(3):
            pr = T[r, 3]
            for c in range(3):
                pr += T[r, c] * F[i, c, 3]
            Fb[0, i, r] = pr
            for ax in range(3):
                zr = 0.0
                for c in range(3):
                    zr += T[r, c] * F[i, c, ax]
                Fb[1 + ax, i, r] = zr
    for k in range(caps.shape[0]):
        for side in range(2):
            f = int(caps[k, side])
            p0 = caps[k, 2 + 3 * side]
            p1 = caps[k, 3 + 3 * side]
            p2 = caps[k, 4 + 3 * side]
            for r in range(3):
                if f <= n:
                    v = Fb[0, f, r] + Fb[1, f, r] * p0 + Fb[2, f, r] * p1 + Fb[3, f, r] * p2
                else:
                    tp = 0.0
                    for c in range(3):
                        w = 0.0
                        for j in range(3):
                            w += F[n, c, j] * (
                                tool[j, 3] + tool[j, 0] * p0 + tool[j, 1] * p1 + tool[j, 2] * p2
                            )
                        tp += T[r, c] * w
                    v = Fb[0, n, r] + tp
                if side == 0:
                    A[k, r] = v
                else:
                    B[k, r] = v


@njit(cache=True, inline="always", error_model="numpy")
def point_gradient(Z, O, A, B, caps, k, t, n0, n1, n2, sign, g):  # pragma: no cover - compiled
    """g_i += sign * n . (z_i x v_i): the derivative along n of the point (1 - t) A_k + t B_k.

    Z, O: joint axes and origins of joints 1..n (n, 3); caps: the packed model (its moved-by counts)."""
    ma = int(caps[k, 9])
    mb = int(caps[k, 10])
    for i in range(max(ma, mb)):
        v0 = 0.0
        v1 = 0.0
        v2 = 0.0
        if i < ma:
            v0 += (1.0 - t) * (A[k, 0] - O[i, 0])
            v1 += (1.0 - t) * (A[k, 1] - O[i, 1])
            v2 += (1.0 - t) * (A[k, 2] - O[i, 2])
        if i < mb:
            v0 += t * (B[k, 0] - O[i, 0])
            v1 += t * (B[k, 1] - O[i, 1])
            v2 += t * (B[k, 2] - O[i, 2])
        z0 = Z[i, 0]
        z1 = Z[i, 1]
        z2 = Z[i, 2]
        g[i] += sign * (n0 * (z1 * v2 - z2 * v1) + n1 * (z2 * v0 - z0 * v2) + n2 * (z0 * v1 - z1 * v0))


@njit(cache=True, inline="always", error_model="numpy")
def motion_offset(g, t, wp, off):  # pragma: no cover - compiled
    """off[0:3] = translation of the shape of packed row ``g`` at time t, off[3:6] = its velocity."""
    for i in range(6):
        off[i] = 0.0
    mk = int(g[G_MKIND])
    if mk == VELOCITY:
        for i in range(3):
            off[i] = g[G_VEL + i] * t
            off[3 + i] = g[G_VEL + i]
    elif mk == WAYPOINTS:
        s = int(g[G_WP_START])
        c = int(g[G_WP_COUNT])
        if t <= wp[s, 0]:
            for i in range(3):
                off[i] = wp[s, 1 + i] - g[G_REF + i]
        elif t >= wp[s + c - 1, 0]:
            for i in range(3):
                off[i] = wp[s + c - 1, 1 + i] - g[G_REF + i]
        else:
            k = s
            while wp[k + 1, 0] <= t:
                k += 1
            dt = wp[k + 1, 0] - wp[k, 0]
            for i in range(3):
                v = (wp[k + 1, 1 + i] - wp[k, 1 + i]) / dt
                off[i] = wp[k, 1 + i] + (t - wp[k, 0]) * v - g[G_REF + i]
                off[3 + i] = v


@njit(cache=True, inline="always", error_model="numpy")
def _finite(x):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


def pack_static(arm, arm_o, caps, caps_o, env_links, geo, wp, own_pairs):
    """The model's constant arrays as the one 1-D array :func:`proximity` reads (see there).

    Args:
        arm, arm_o: the two chains packed: the kernel table (7, c) row-major, T_body_base, T_flange_tool.
        caps, caps_o: the two capsule models packed (K, CAP_COLS), (K_o, CAP_COLS).
        env_links: the driven arm's capsules tested against the other arm (E,).
        geo: (M, G_MASK + K) shape rows; wp: (W, 4) waypoints; own_pairs: (Po, 2).
    """
    tc = (arm.shape[0] - ARM_FIXED) // N_JOINTS
    tco = (arm_o.shape[0] - ARM_FIXED) // N_JOINTS
    head = np.array(
        [
            geo.shape[0],
            wp.shape[0],
            own_pairs.shape[0],
            caps.shape[0],
            caps_o.shape[0],
            tc,
            tco,
            len(env_links),
        ],
        dtype=np.float64,
    )
    parts = [
        head, arm, arm_o, caps.ravel(), caps_o.ravel(), np.asarray(env_links, dtype=np.float64),
        geo.ravel(), wp.ravel(), own_pairs.astype(np.float64).ravel(),
    ]  # fmt: skip
    return np.ascontiguousarray(np.concatenate(parts))


@njit(cache=True, inline="always", error_model="numpy")
def _store(row, out_f, out_i, count, link, other, kind, ddt):  # pragma: no cover - compiled
    """Copy d, p_link, p_other, n of ``row`` (capsule layout) into proximity row ``count``."""
    out_f[count, 0] = row[0]
    out_f[count, 8] = ddt
    for i in range(3):
        out_f[count, 9 + i] = row[7 + i]
        out_f[count, 12 + i] = row[1 + i]
        out_f[count, 15 + i] = row[4 + i]
    for i in range(N_JOINTS):
        out_f[count, 1 + i] = 0.0
    out_i[count, NCOL] = link
    out_i[count, NCOL + 1] = other
    out_i[count, NCOL + 2] = kind


@njit(cache=True, error_model="numpy")
def proximity(q, static, t, have_other, q_o, qd_o, influence, out):  # pragma: no cover - compiled
    """Every pair of the driven arm's capsules closer than ``influence``: rows of ``out`` (P, NCOL + 3).

    Args:
        q: the driven arm's joints (7,).
        static: the model packed by :func:`pack_static` (1-D): the head (HEAD: M, W, Po, K, K_o, the
            two chain tables' column counts, E), the two arms' chains (table (7, c), T_body_base,
            T_flange_tool (4, 4), row-major), the two capsule models (K, CAP_COLS) and (K_o, CAP_COLS),
            the E capsules tested against the other arm, the shapes geo (M, G_MASK + K): code, radius,
            p (3), e (3), R (9) (capsule: a, b; box: centre, half extents, rotation), velocity (3),
            reference point (3), motion code, waypoint start and count, group (KIND_OBSTACLE or
            KIND_BODY), index in the group, mask (K: test against capsule k); the waypoints (W, 4) rows
            (t, x, y, z); the own pairs (Po, 2) (link, other).
        t: the time (s).
        have_other: the other arm is given: q_o, qd_o (7,).
        influence: keep the pairs with d < influence (m).
        out: rows d, grad (7), ddt, normal (3), p_link (3), p_other (3), then link, other, kind as int64
            bit patterns (read them through ``out.view(np.int64)``).

    Returns:
        The number of rows written; -1, -2, -3: q, q_o, qd_o is not finite.
    """
    if not _finite(q):
        return -1
    if have_other and not _finite(q_o):
        return -2
    if have_other and not _finite(qd_o):
        return -3
    n = N_JOINTS
    M = int(static[0])
    W = int(static[1])
    Po = int(static[2])
    K = int(static[3])
    Ko = int(static[4])
    tc = int(static[5])
    tco = int(static[6])
    E = int(static[7])
    o = HEAD
    table = static[o : o + n * tc].reshape((n, tc))
    o += n * tc
    T = static[o : o + 16].reshape((4, 4))
    tool = static[o + 16 : o + 32].reshape((4, 4))
    o += ARM_FIXED
    table_o = static[o : o + n * tco].reshape((n, tco))
    o += n * tco
    T_o = static[o : o + 16].reshape((4, 4))
    tool_o = static[o + 16 : o + 32].reshape((4, 4))
    o += ARM_FIXED
    caps = static[o : o + K * CAP_COLS].reshape((K, CAP_COLS))
    o += K * CAP_COLS
    caps_o = static[o : o + Ko * CAP_COLS].reshape((Ko, CAP_COLS))
    o += Ko * CAP_COLS
    env_links = static[o : o + E]
    o += E
    gc = G_MASK + K
    geo = static[o : o + M * gc].reshape((M, gc))
    o += M * gc
    wp = static[o : o + W * 4].reshape((W, 4))
    o += W * 4
    own_pairs = static[o : o + Po * 2].reshape((Po, 2))
    out_f = out
    out_i = out.view(np.int64)
    # scratch: frames, frame axes in {B} and capsule ends of both arms, and small buffers
    F = np.empty((n + 1, 4, 4))
    Fb = np.empty((4, n + 1, 3))
    A = np.empty((K, 3))
    B = np.empty((K, 3))
    S = np.empty(8 + 11 + 17 + 6 + 3 + 3 + 9)
    go = S[0:7]
    row = S[8:19]
    bp = S[19:36]
    off = S[36:42]
    c = S[42:45]
    e = S[45:48]
    R = S[48:57].reshape((3, 3))
    arm_geometry(q, table, T, tool, caps, F, Fb, A, B)
    O = Fb[0, 1:]  # (n, 3) joint origins o_1..o_n in {B}
    Z = Fb[3, 1:]  # (n, 3) joint axes z_1..z_n
    count = 0
    for m in range(M):
        g = geo[m]
        motion_offset(g, t, wp, off)
        for i in range(3):
            c[i] = geo[m, 2 + i] + off[i]
            e[i] = geo[m, 5 + i] + (off[i] if geo[m, 0] == CAPSULE else 0.0)
        if geo[m, 0] == BOX:
            for i in range(3):
                for j in range(3):
                    R[i, j] = geo[m, 8 + 3 * i + j]
        for k in range(K):
            if g[G_MASK + k] == 0.0:
                continue
            rk = caps[k, 8]
            if geo[m, 0] == CAPSULE:
                tt, u, dist = seg_seg(
                    A[k, 0], A[k, 1], A[k, 2], B[k, 0], B[k, 1], B[k, 2], c[0], c[1], c[2], e[0], e[1], e[2]
                )
                if dist - rk - geo[m, 1] >= influence:
                    continue
                _finish_capsule(A[k], B[k], rk, c, e, geo[m, 1], tt, u, dist, row)
            else:  # a cheap bound first: the box inside its circumscribed sphere
                tt, u, dist = seg_seg(
                    A[k, 0], A[k, 1], A[k, 2], B[k, 0], B[k, 1], B[k, 2], c[0], c[1], c[2], c[0], c[1], c[2]
                )
                if dist - rk - math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) >= influence:
                    continue
                _capsule_box(A[k, 0], A[k, 1], A[k, 2], B[k, 0], B[k, 1], B[k, 2], rk, c, R, e, bp, row)
                if row[0] >= influence:
                    continue
            ddt = -(row[7] * off[3] + row[8] * off[4] + row[9] * off[5])
            _store(row, out_f, out_i, count, k, int(g[G_INDEX]), int(g[G_GROUP]), ddt)
            point_gradient(Z, O, A, B, caps, k, row[10], row[7], row[8], row[9], 1.0, out_f[count, 1:8])
            count += 1
    for p in range(own_pairs.shape[0]):
        k = int(own_pairs[p, 0])
        j = int(own_pairs[p, 1])
        tt, u, dist = seg_seg(
            A[k, 0],
            A[k, 1],
            A[k, 2],
            B[k, 0],
            B[k, 1],
            B[k, 2],
            A[j, 0],
            A[j, 1],
            A[j, 2],
            B[j, 0],
            B[j, 1],
            B[j, 2],
        )
        if dist - caps[k, 8] - caps[j, 8] >= influence:
            continue
        _finish_capsule(A[k], B[k], caps[k, 8], A[j], B[j], caps[j, 8], tt, u, dist, row)
        _store(row, out_f, out_i, count, k, j, KIND_SELF, 0.0)
        g = out_f[count, 1:8]
        point_gradient(Z, O, A, B, caps, k, tt, row[7], row[8], row[9], 1.0, g)
        point_gradient(Z, O, A, B, caps, j, u, row[7], row[8], row[9], -1.0, g)
        count += 1
    if have_other:
        Fo = np.empty((n + 1, 4, 4))
        Fbo = np.empty((4, n + 1, 3))
        Ao = np.empty((Ko, 3))
        Bo = np.empty((Ko, 3))
        arm_geometry(q_o, table_o, T_o, tool_o, caps_o, Fo, Fbo, Ao, Bo)
        Oo = Fbo[0, 1:]
        Zo = Fbo[3, 1:]
        for kk in range(E):
            k = int(env_links[kk])
            for j in range(Ko):
                tt, u, dist = seg_seg(
                    A[k, 0], A[k, 1], A[k, 2], B[k, 0], B[k, 1], B[k, 2],
                    Ao[j, 0], Ao[j, 1], Ao[j, 2], Bo[j, 0], Bo[j, 1], Bo[j, 2],
                )  # fmt: skip
                if dist - caps[k, 8] - caps_o[j, 8] >= influence:
                    continue
                _finish_capsule(A[k], B[k], caps[k, 8], Ao[j], Bo[j], caps_o[j, 8], tt, u, dist, row)
                for i in range(n):
                    go[i] = 0.0
                point_gradient(Zo, Oo, Ao, Bo, caps_o, j, u, row[7], row[8], row[9], 1.0, go)
                ddt = 0.0
                for i in range(n):
                    ddt -= go[i] * qd_o[i]
                _store(row, out_f, out_i, count, k, j, KIND_OTHER_ARM, ddt)
                point_gradient(Z, O, A, B, caps, k, tt, row[7], row[8], row[9], 1.0, out_f[count, 1:8])
                count += 1
    return count


@njit(cache=True, error_model="numpy")
def proximity_cached(q, static, t, have_other, q_o, qd_o, influence, out, key):  # pragma: no cover - compiled
    """:func:`proximity` into ``out``, skipped when ``key`` (KEY_SIZE,) holds the same state.

    ``key`` records the state (t, q, and q_o, qd_o with ``have_other``) of the rows in ``out`` and their
    count; every compiled user of one model (the clearance objective, the dampers, the Maciejewski-Klein
    step) reads the rows of the same state from there: one geometry call per step. A state with a
    non-finite value is never recorded (it is computed again, and gives the same negative code).

    Returns:
        The number of rows in ``out``, or the negative code of :func:`proximity`.
    """
    if key[KEY_VALID] == 1.0 and key[KEY_T] == t and key[KEY_HAVE] == (1.0 if have_other else 0.0):
        same = True
        for i in range(7):
            if key[KEY_Q + i] != q[i]:
                same = False
        if same and have_other:
            for i in range(7):
                if key[KEY_QO + i] != q_o[i] or key[KEY_QDO + i] != qd_o[i]:
                    same = False
        if same:
            return int(key[KEY_COUNT])
    key[KEY_VALID] = 0.0
    c = proximity(q, static, t, have_other, q_o, qd_o, influence, out)
    if c >= 0:
        key[KEY_T] = t
        key[KEY_HAVE] = 1.0 if have_other else 0.0
        for i in range(7):
            key[KEY_Q + i] = q[i]
            key[KEY_QO + i] = q_o[i]
            key[KEY_QDO + i] = qd_o[i]
        key[KEY_COUNT] = c
        key[KEY_VALID] = 1.0
    return c
