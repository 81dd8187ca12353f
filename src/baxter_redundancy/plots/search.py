"""Figures of the global manipulability search (thesis chapter II section 2, Figure 2.4).

All functions read a :class:`~baxter_redundancy.analysis.search.SearchResult` and
return a matplotlib Figure; :func:`save_figures` writes them atomically.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from baxter_redundancy._io import atomic_open

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from baxter_redundancy.analysis.search import SearchResult
    from baxter_redundancy.robots.arm import Arm

__all__ = ["figure_histogram", "figure_joint_maps", "figure_postures", "save_figures"]


def _mpl() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _rebin(counts: np.ndarray, edges: np.ndarray, w_hi: float, nbins: int) -> tuple[np.ndarray, np.ndarray]:
    """Sum fine bins into about ``nbins`` bins covering [0, w_hi] (exact counts)."""
    last = int(np.searchsorted(edges, w_hi, side="right"))
    last = max(1, min(len(counts), last))
    group = max(1, math.ceil(last / nbins))
    n = math.ceil(last / group)
    c = np.zeros(n * group, dtype=np.int64)
    c[:last] = counts[:last]
    tail = counts[last:].sum()
    c[last - 1] += tail
    return c.reshape(n, group).sum(axis=1), edges[: n * group + 1 : group]


def figure_histogram(result: SearchResult, bins: int = 120) -> Figure:
    """Distribution of w over every grid configuration (counts and cumulative share)."""
    plt = _mpl()
    c, e = _rebin(result.hist_counts, result.hist_edges, result.max.w, bins)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    a1.stairs(c, e, fill=True, color="tab:blue")
    a1.set_yscale("log")
    a1.set_xlabel("manipulability w")
    a1.set_ylabel("configurations")
    a1.axvline(result.max.w, color="tab:green", lw=1, label=f"grid max {result.max.w:.4g}")
    a1.axvline(result.mean_w, color="tab:orange", lw=1, label=f"mean {result.mean_w:.4g}")
    a1.legend()
    cum = np.cumsum(c) / max(1, c.sum())
    a2.plot(e, np.concatenate([[0.0], cum]), color="tab:blue")
    a2.set_xlabel("manipulability w")
    a2.set_ylabel("share of configurations with w below")
    a2.grid(alpha=0.3)
    mode = (
        "brute force, all 7 joints" if result.spec.brute_force else "joints 2-6 enumerated, weighted by n1*n7"
    )
    fig.suptitle(f"w over {result.cases:,} grid configurations ({mode})")
    return fig


def figure_joint_maps(result: SearchResult) -> Figure:
    """Best and worst w reachable with each joint fixed at each grid value."""
    plt = _mpl()
    fig, axes = plt.subplots(2, 4, figsize=(14, 6.5), sharey=True)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.09, top=0.9, hspace=0.4, wspace=0.08)
    for ax, m in zip(axes.ravel(), result.joint_maps, strict=False):
        x = np.degrees(m.values)
        ax.plot(x, m.best, ".-", color="tab:green", ms=3, lw=0.8, label="best w")
        ax.plot(x, m.worst, ".-", color="tab:red", ms=3, lw=0.8, label="worst w")
        ax.set_title(m.joint)
        ax.set_xlabel("joint value (deg)")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("w")
    axes[1, 0].set_ylabel("w")
    axes[0, 0].legend()
    ax = axes[1, 3]
    ax.axis("off")
    txt = [f"grid max w = {result.max.w:.6g}", f"grid min w = {result.min.w:.3g}"]
    if result.refined_max is not None:
        txt.append(f"refined max w = {result.refined_max.best.w:.6g}")
    if result.refined_min is not None:
        txt.append(f"refined min w = {result.refined_min.best.w:.3g}")
    ax.text(0.0, 0.5, "\n".join(txt), va="center", family="monospace")
    fig.suptitle("Per-joint maps: extremes of w with one joint fixed")
    return fig


def _posture_panel(ax: Any, arm: Arm, q: np.ndarray, title: str, color: str) -> None:
    from baxter_redundancy.plots import arm3d

    arm3d.draw_arm(ax, arm, q, color=color, frame="body")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    if arm.robot == "baxter":  # the thesis figure's view of one side of the torso
        ax.set_xlim(-0.4, 1.4)
        ax.set_ylim(-0.9, 0.9 + 0.25 * np.sign(arm.T_body_base[1, 3]))
        ax.set_zlim(-0.8, 1.0)
    else:  # a cube around the base, one reach (the sum of the chain's link offsets) each way
        T = arm.frames(arm.pose(next(iter(arm.poses))) if arm.poses else np.zeros(arm.n), frame="body")
        reach = float(np.sum(np.linalg.norm(np.diff(T[:, :3, 3], axis=0), axis=1))) or 1.0
        c = arm.T_body_base[:3, 3]
        ax.set_xlim(c[0] - reach, c[0] + reach)
        ax.set_ylim(c[1] - reach, c[1] + reach)
        ax.set_zlim(c[2] - reach * 0.5, c[2] + reach * 1.5)


def figure_postures(result: SearchResult, arm: Arm) -> Figure:
    """The best and worst postures, as in the thesis's Figure 2.4 (body frame {B})."""
    plt = _mpl()
    best = result.refined_max.best if result.refined_max else result.max
    worst = result.refined_min.best if result.refined_min else result.min
    fig = plt.figure(figsize=(12, 6))
    a1 = fig.add_subplot(1, 2, 1, projection="3d")
    a2 = fig.add_subplot(1, 2, 2, projection="3d")
    qd = lambda q: ", ".join(f"{x:.1f}" for x in np.degrees(q))  # noqa: E731
    _posture_panel(
        a1,
        arm,
        best.q,
        f"maximum: w = {best.w:.5g}, volume = {best.volume:.5g}\nq (deg) = [{qd(best.q)}]",
        "tab:green",
    )
    _posture_panel(a2, arm, worst.q, f"minimum: w = {worst.w:.3g}\nq (deg) = [{qd(worst.q)}]", "tab:red")
    if arm.robot == "baxter":
        title = f"Baxter {result.spec.arm_name} arm: best and worst manipulability (cf. thesis Figure 2.4)"
    else:
        who = arm.robot if arm.name in (arm.robot, "arm") else f"{arm.robot} ({arm.name})"
        title = f"{who}: best and worst manipulability"
    fig.suptitle(title)
    fig.subplots_adjust(left=0.02, right=0.96, bottom=0.04, top=0.86, wspace=0.1)
    return fig


def _atomic_savefig(fig: Figure, path: Path, dpi: int) -> None:
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, dpi=dpi, format=path.suffix.lstrip(".") or "png")


def save_figures(
    result: SearchResult, arm: Arm, out_dir: str | os.PathLike[str], dpi: int = 120
) -> list[Path]:
    """Write histogram.png, joint_maps.png and postures.png into ``out_dir`` (atomically)."""
    plt = _mpl()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in (
        ("histogram.png", lambda: figure_histogram(result)),
        ("joint_maps.png", lambda: figure_joint_maps(result)),
        ("postures.png", lambda: figure_postures(result, arm)),
    ):
        fig = make()
        try:
            _atomic_savefig(fig, out / name, dpi)
        finally:
            plt.close(fig)
        paths.append(out / name)
    return paths
