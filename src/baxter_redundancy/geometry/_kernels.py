"""Numba kernel of the capsule-sphere distances and their gradients.

The same maths as the numpy reference in :mod:`.capsules` (``_distances_numpy``),
one configuration at a time, without temporaries: a control step calls it once.
Compiled lazily on first call and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def end_point(Fs, tool, f, p0, p1, p2, r):  # pragma: no cover - compiled
    """Coordinate r in {0} of the point p fixed in frame f of ``Fs`` (n+1, 4, 4); f = n + 1: the tool frame.

    ``o_f + x_f p_0 + y_f p_1 + z_f p_2`` in this order (a frame origin is the origin to the bit); in the
    tool frame the point in the flange frame ``tool p`` first, then ``o_n + R_n (tool p)``.
    """
    n = Fs.shape[0] - 1
    if f <= n:
        return Fs[f, r, 3] + Fs[f, r, 0] * p0 + Fs[f, r, 1] * p1 + Fs[f, r, 2] * p2
    tp = Fs[n, r, 3]
    for c in range(3):
        v = tool[c, 3] + tool[c, 0] * p0 + tool[c, 1] * p1 + tool[c, 2] * p2
        tp += Fs[n, r, c] * v
    return tp


@njit(cache=True)
def capsule_sphere_many(F, tool, caps, centers, radius, want_grad, D, G):  # pragma: no cover - compiled
    """Signed distances D (N, K) and gradients G (N, K, n) of the K capsules of a packed model.

    Args:
        F: frames {0}..{n} in {0}, (N, n+1, 4, 4).
        tool: T_flange_tool, (4, 4).
        caps: the capsule model (K, 11) of :func:`baxter_redundancy.robots.capsules.pack`: a_frame,
            b_frame, a (3), b (3), radius, a_moved_by, b_moved_by.
        centers: sphere centers in {0}, (N, 3).
        radius: sphere radius (m).
        want_grad: fill G too.
    """
    N = F.shape[0]
    n = F.shape[1] - 1
    K = caps.shape[0]
    A = np.empty((K, 3))
    B = np.empty((K, 3))
    p = np.empty(3)
    for s in range(N):
        Fs = F[s]
        for k in range(K):
            fa = int(caps[k, 0])
            fb = int(caps[k, 1])
            for r in range(3):
                A[k, r] = end_point(Fs, tool, fa, caps[k, 2], caps[k, 3], caps[k, 4], r)
                B[k, r] = end_point(Fs, tool, fb, caps[k, 5], caps[k, 6], caps[k, 7], r)
        c0 = centers[s, 0]
        c1 = centers[s, 1]
        c2 = centers[s, 2]
        for k in range(K):
            ma = int(caps[k, 9])
            mb = int(caps[k, 10])
            ab0 = B[k, 0] - A[k, 0]
            ab1 = B[k, 1] - A[k, 1]
            ab2 = B[k, 2] - A[k, 2]
            den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
            t = 0.0
            if den > 0.0:
                t = ((c0 - A[k, 0]) * ab0 + (c1 - A[k, 1]) * ab1 + (c2 - A[k, 2]) * ab2) / den
                t = min(1.0, max(0.0, t))
            p[0] = A[k, 0] + t * ab0
            p[1] = A[k, 1] + t * ab1
            p[2] = A[k, 2] + t * ab2
            e0 = p[0] - c0
            e1 = p[1] - c1
            e2 = p[2] - c2
            dist = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            D[s, k] = dist - caps[k, 8] - radius
            if not want_grad:
                continue
            for i in range(n):
                G[s, k, i] = 0.0
            if dist <= 0.0:
                continue
            n0 = e0 / dist
            n1 = e1 / dist
            n2 = e2 / dist
            # d/dq_i = n . ((1 - t) z_i x (a - o_i) [i < moved_a] + t z_i x (b - o_i) [i < moved_b])
            #        = (z_i x n) . ((1 - t)(a - o_i)[..] + t (b - o_i)[..])  (scalar triple product)
            for i in range(max(ma, mb)):
                z0 = Fs[i + 1, 0, 2]
                z1 = Fs[i + 1, 1, 2]
                z2 = Fs[i + 1, 2, 2]
                o0 = Fs[i + 1, 0, 3]
                o1 = Fs[i + 1, 1, 3]
                o2 = Fs[i + 1, 2, 3]
                v0 = 0.0
                v1 = 0.0
                v2 = 0.0
                if i < ma:
                    v0 += (1.0 - t) * (A[k, 0] - o0)
                    v1 += (1.0 - t) * (A[k, 1] - o1)
                    v2 += (1.0 - t) * (A[k, 2] - o2)
                if i < mb:
                    v0 += t * (B[k, 0] - o0)
                    v1 += t * (B[k, 1] - o1)
                    v2 += t * (B[k, 2] - o2)
                # n . (z x v)
                G[s, k, i] = n0 * (z1 * v2 - z2 * v1) + n1 * (z2 * v0 - z0 * v2) + n2 * (z0 * v1 - z1 * v0)
