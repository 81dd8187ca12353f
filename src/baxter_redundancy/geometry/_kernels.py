"""Numba kernel of the capsule-sphere distances and their gradients.

The same maths as the numpy reference in :mod:`.capsules` (``_distances_numpy``),
one configuration at a time, without temporaries: a control step calls it once.
Compiled lazily on first call and cached on disk (``cache=True``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def capsule_sphere_many(
    F, tool, w2_back, centers, radius, radii, moved_a, moved_b, want_grad, D, G
):  # pragma: no cover - compiled
    """Signed distances D (N, K) and gradients G (N, K, n) of the K = 7 capsules.

    Args:
        F: frames {0}..{n} in {0}, (N, n+1, 4, 4).
        tool: T_flange_tool, (4, 4).
        w2_back: distance of the w2 point back from o_n along z_n (m).
        centers: sphere centers in {0}, (N, 3).
        radius: sphere radius (m).
        radii: capsule radii, (K,).
        moved_a, moved_b: number of joints that move each start / end point, (K,).
        want_grad: fill G too.
    """
    N = F.shape[0]
    n = F.shape[1] - 1
    K = radii.shape[0]
    A = np.empty((K, 3))
    B = np.empty((K, 3))
    p = np.empty(3)
    for s in range(N):
        Fs = F[s]
        # end points: o0..o5, w2 ; o1..o5, w2, tool
        for k in range(K - 1):
            for r in range(3):
                A[k, r] = Fs[k, r, 3]
        for k in range(K - 2):
            for r in range(3):
                B[k, r] = Fs[k + 1, r, 3]
        for r in range(3):
            w2 = Fs[n, r, 3] - w2_back * Fs[n, r, 2]
            A[K - 1, r] = w2
            B[K - 2, r] = w2
            tp = Fs[n, r, 3]
            for c in range(3):
                tp += Fs[n, r, c] * tool[c, 3]
            B[K - 1, r] = tp
        c0 = centers[s, 0]
        c1 = centers[s, 1]
        c2 = centers[s, 2]
        for k in range(K):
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
            D[s, k] = dist - radii[k] - radius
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
            for i in range(max(moved_a[k], moved_b[k])):
                z0 = Fs[i + 1, 0, 2]
                z1 = Fs[i + 1, 1, 2]
                z2 = Fs[i + 1, 2, 2]
                o0 = Fs[i + 1, 0, 3]
                o1 = Fs[i + 1, 1, 3]
                o2 = Fs[i + 1, 2, 3]
                v0 = 0.0
                v1 = 0.0
                v2 = 0.0
                if i < moved_a[k]:
                    v0 += (1.0 - t) * (A[k, 0] - o0)
                    v1 += (1.0 - t) * (A[k, 1] - o1)
                    v2 += (1.0 - t) * (A[k, 2] - o2)
                if i < moved_b[k]:
                    v0 += t * (B[k, 0] - o0)
                    v1 += t * (B[k, 1] - o1)
                    v2 += t * (B[k, 2] - o2)
                # n . (z x v)
                G[s, k, i] = n0 * (z1 * v2 - z2 * v1) + n1 * (z2 * v0 - z0 * v2) + n2 * (z0 * v1 - z1 * v0)
