"""Figures of the self-motion of one tool pose (thesis chapter II §2, Figures 2.1-2.3).

* :func:`figure_manifold`: w, the smallest singular value and the joint-limit margin
  along the traced manifold(s), with the best posture marked.
* :func:`figure_postures`: several postures of one pose drawn in 3D (Figure 2.1).
* :func:`figure_same_trajectory`: one tool trajectory run from two postures of one
  manifold, drawn in 3D, and w(t) of both runs (Figures 2.2 and 2.3).

The functions read :mod:`baxter_redundancy.analysis.selfmotion` results and return
matplotlib figures; they never show them. Arms are drawn by the one arm drawer,
:func:`baxter_redundancy.plots.arm3d.draw_arm`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.plots import arm3d
from baxter_redundancy.plots.arm3d import draw_arm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from baxter_redundancy.analysis.selfmotion import Posture, SelfMotion, TrajectoryRun
    from baxter_redundancy.robots.arm import Arm

__all__ = ["figure_manifold", "figure_postures", "figure_same_trajectory"]


def _draw(ax: Any, arm: Arm, q: NDArray[np.float64], color: Any, label: str | None) -> None:
    draw_arm(ax, arm, q, color=color, label=label, frame="body", linewidth=4.0)


def _equal_3d(ax: Any, pts: NDArray[np.float64]) -> None:
    c = 0.5 * (pts.max(axis=0) + pts.min(axis=0))
    r = 0.55 * float(np.max(pts.max(axis=0) - pts.min(axis=0)))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")


def _points(arm: Arm, Q: Sequence[NDArray[np.float64]]) -> NDArray[np.float64]:
    F = arm.frames(np.asarray(Q), frame="body", check_limits=False)
    return np.vstack([F[..., :3, 3].reshape(-1, 3), arm.T_body_base[:3, 3][None]])


def figure_manifold(manifolds: SelfMotion | Sequence[SelfMotion], best: Posture | None = None) -> Figure:
    """w, sigma_min and the joint-limit margin against the arc length along the manifold(s)."""
    import matplotlib.pyplot as plt

    from baxter_redundancy.analysis.selfmotion import SelfMotion

    comps = [manifolds] if isinstance(manifolds, SelfMotion) else list(manifolds)
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.0), sharex=True, layout="constrained")
    for i, sm in enumerate(comps):
        lab = f"component {i + 1}" + (" (closed)" if sm.closed else "") if len(comps) > 1 else None
        axes[0].plot(sm.s, sm.w, color=f"C{i}", label=lab)
        axes[1].plot(sm.s, sm.sigma_min, color=f"C{i}")
        axes[2].plot(sm.s, np.degrees(sm.margin), color=f"C{i}")
        axes[0].plot(sm.s[sm.start_index], sm.w[sm.start_index], "o", mfc="none", color=f"C{i}")
    if best is None and comps:
        cands = [sm.best() for sm in comps]
        k = int(np.argmax([p.w for p in cands]))
        best, where = cands[k], k
    else:
        where = 0
    if best is not None:
        axes[0].plot(best.s, best.w, "*", color="k", ms=12, label=f"best w = {best.w:.4f}")
        axes[0].annotate(f"  component {where + 1}" if len(comps) > 1 else "", (best.s, best.w))
    axes[0].set_ylabel("manipulability w")
    axes[1].set_ylabel(r"$\sigma_{min}$ of J")
    axes[2].set_ylabel("joint-limit margin (deg)")
    axes[2].set_xlabel("joint-space arc length along the self-motion (rad)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    if comps:
        p = comps[0].T_target[:3, 3]
        fig.suptitle(f"Self-motion at the tool position ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m in {{0}}")
    return fig


def figure_postures(arm: Arm, postures: Sequence[Posture], labels: Sequence[str] | None = None) -> Figure:
    """Postures of one tool pose side by side in 3D, in {B} (Figure 2.1: W1 > W2 > ...)."""

    qs = [p.q for p in postures]
    if labels is None:
        labels = [f"W{i + 1} = {p.w:.4f}" for i, p in enumerate(postures)]
    return arm3d.figure_postures(arm, qs, list(labels))


def figure_same_trajectory(arm: Arm, runs: Sequence[TrajectoryRun], snapshots: int = 4) -> Figure:
    """Two (or more) runs of one tool trajectory: arms in 3D at a few instants, and w(t) (Figs 2.2, 2.3)."""
    import matplotlib.pyplot as plt

    n = len(runs)
    fig = plt.figure(figsize=(4.2 * n + 5.0, 4.6), layout="constrained")
    idx = np.unique(np.round(np.linspace(0, len(runs[0].t) - 1, snapshots)).astype(int))
    pts = _points(arm, [r.q[k] for r in runs for k in idx])
    for i, r in enumerate(runs):
        ax = fig.add_subplot(1, n + 1, i + 1, projection="3d")
        for j, k in enumerate(idx):
            shade = plt.get_cmap("Blues" if i == 0 else "Oranges")(0.35 + 0.6 * j / max(len(idx) - 1, 1))
            _draw(ax, arm, r.q[k], shade, None)
        P = to_body(arm.T_body_base, r.p_desired)
        ax.plot(P[:, 0], P[:, 1], P[:, 2], "k--", lw=1.5)
        _equal_3d(ax, pts)
        ax.set_title(f"picture {i + 1}: {r.label}", fontsize=9)
        ax.view_init(elev=20, azim=-60)
    ax = fig.add_subplot(1, n + 1, n + 1)
    for i, r in enumerate(runs):
        ax.plot(r.t, r.w, color=f"C{i}", label=f"picture {i + 1}: {r.label}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("manipulability w")
    ax.yaxis.set_label_position("right")
    ax.yaxis.tick_right()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("w(t) along the same tool trajectory", fontsize=10)
    fig.suptitle(
        f"Same tool line from {n} postures of one pose; controller: {runs[0].controller}", fontsize=10
    )
    return fig
