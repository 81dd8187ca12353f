"""3D pictures of arm postures and a sphere obstacle (thesis Figures 3.2 and 3.3).

* :func:`draw_arm`: one posture: the links as thick lines along the capsule axes of
  :func:`baxter_redundancy.geometry.link_capsules` (Baxter's as one line through them, any other
  arm's capsules each as its own segment; an arm without capsules through its joint origins), the
  joints as dots, the tool point.
* :func:`draw_sphere`: a sphere obstacle as a shaded surface.
* :func:`draw_path`: a 3D path (e.g. the desired or the actual tool line).
* :func:`figure_postures`: several postures in one 3D axes, with a legend.
* :func:`figure_compare`: two 3D axes side by side (or stacked), uncontrolled vs
  controlled trajectories: faded postures along each run, the last one bold, the tool
  path and the obstacle, with the same limits and view in both.

The functions take joint arrays and return matplotlib objects; they build figures with
:class:`matplotlib.figure.Figure` (no pyplot, no GUI backend, never shown), so they
work headless; save them with ``fig.savefig(path)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 - registers the "3d" projection
from numpy.typing import ArrayLike, NDArray

from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry.capsules import link_capsules
from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.robots import capsules as _capsule_models
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.description import robot as _robot

__all__ = [
    "arm_points",
    "draw_arm",
    "draw_path",
    "draw_sphere",
    "figure_compare",
    "figure_postures",
    "set_equal_aspect",
]

Frame = Literal["base", "body"]


def _obstacle(obstacle: Any) -> tuple[NDArray[np.float64], float] | None:
    """(center, radius) from None, a (center, radius) pair or an object with those attributes."""
    if obstacle is None:
        return None
    if hasattr(obstacle, "center") and hasattr(obstacle, "radius"):
        center, radius = obstacle.center, obstacle.radius
    else:
        try:
            center, radius = obstacle
        except (TypeError, ValueError) as exc:
            raise InputError(
                f"obstacle must be (center, radius) or have .center and .radius, got {obstacle!r}"
            ) from exc
    c = np.asarray(center, dtype=np.float64)
    if c.shape != (3,):
        raise InputError(f"obstacle center must have shape (3,), got {c.shape}")
    return c, float(radius)


def _is_baxter_model(arm: Arm) -> bool:
    return arm.robot == "baxter" and _capsule_models.model_of(arm) is _capsule_models.baxter()


def arm_points(arm: Arm, q: ArrayLike, frame: Frame = "base") -> NDArray[np.float64]:
    """The arm's polyline (m), (..., 9, 3) for Baxter, in {0} (``"base"``) or {B} (``"body"``).

    Baxter: the arm mount on the torso (URDF ``<side>_arm_mount``, 0.0557 m behind and
    0.011 m below o0), then the capsule start points o0..o5 and w2, then the tool point.
    Any other arm: the joint frame origins o0..on, then the tool point, (..., n + 2, 3)
    (:func:`draw_arm` draws its capsules beside them); it is never drawn with Baxter's link shapes.
    """
    if not _is_baxter_model(arm):
        F = arm.frames(q, frame=frame, check_limits=False)  # (..., n + 1, 4, 4)
        tool = (F[..., -1, :, :] @ arm.T_flange_tool)[..., None, :3, 3]
        return np.concatenate([F[..., :3, 3], tool], axis=-2)
    caps = link_capsules(arm, q, frame=frame, check_limits=False)
    # the arm mount on the torso (URDF <side>_arm_mount), in {0}: Baxter's description
    mount = np.asarray(_robot(arm.robot).mount_in_base, dtype=np.float64)
    if frame == "body":
        mount = to_body(arm.T_body_base, mount)
    first = np.broadcast_to(mount, caps.a.shape[:-2] + (1, 3))
    return np.concatenate([first, caps.a, caps.b[..., -1:, :]], axis=-2)


def draw_arm(
    ax: Any,
    arm: Arm,
    q: ArrayLike,
    color: Any = "C0",
    frame: Frame = "body",
    linewidth: float = 7.0,
    alpha: float = 1.0,
    label: str | None = None,
    joints: bool = True,
) -> list[Any]:
    """Draw one posture ``q`` (7,) into a 3D axes.

    Args:
        ax: a matplotlib 3D axes.
        arm: the arm.
        q: joint angles (rad), (7,).
        color: line and dot color.
        frame: ``"body"`` ({B}) or ``"base"`` ({0}).
        linewidth: link line width (points); about a capsule diameter at the usual scale.
        alpha: opacity.
        label: legend label of the links.
        joints: also draw the joint origins as dots and the tool point as a black dot.

    Returns:
        The created artists: the link line, then (with ``joints``) the joint dots and
        the tool dot.
    """
    Q = np.asarray(q, dtype=np.float64)
    if Q.shape != (arm.n,):
        raise InputError(f"draw_arm draws one posture of shape ({arm.n},), got {Q.shape}")
    P = arm_points(arm, Q, frame)  # (9, 3) for Baxter, (n + 2, 3) otherwise
    model = _capsule_models.model_of(arm)
    if model is not None and not _is_baxter_model(arm):  # each capsule its own segment
        caps = link_capsules(arm, Q, frame=frame, check_limits=False)
        artists = []
        for k in range(model.K):
            seg = np.stack([caps.a[k], caps.b[k]])
            artists += ax.plot(
                seg[:, 0], seg[:, 1], seg[:, 2], "-", color=color, alpha=alpha, solid_capstyle="round",
                lw=linewidth * float(caps.radius[k]) / 0.06, label=label if k == 0 else None,
            )  # fmt: skip
    else:
        artists = list(
            ax.plot(
                P[:, 0],
                P[:, 1],
                P[:, 2],
                "-",
                color=color,
                lw=linewidth,
                alpha=alpha,
                label=label,
                solid_capstyle="round",
            )
        )
    if joints:
        artists += ax.plot(
            P[1:-1, 0], P[1:-1, 1], P[1:-1, 2], "o", color="0.15", ms=linewidth * 0.6, alpha=alpha
        )
        artists += ax.plot(
            [P[-1, 0]], [P[-1, 1]], [P[-1, 2]], "o", color="k", ms=linewidth * 0.9, alpha=alpha
        )
    return artists


def draw_sphere(
    ax: Any, center: ArrayLike, radius: float, color: Any = "k", alpha: float = 0.55, resolution: int = 24
) -> Any:
    """Draw a sphere (the thesis's black ball) as a surface; returns the surface artist."""
    c = np.asarray(center, dtype=np.float64)
    u = np.linspace(0.0, 2.0 * np.pi, resolution)
    v = np.linspace(0.0, np.pi, resolution // 2 + 1)
    x = c[0] + radius * np.outer(np.cos(u), np.sin(v))
    y = c[1] + radius * np.outer(np.sin(u), np.sin(v))
    z = c[2] + radius * np.outer(np.ones_like(u), np.cos(v))
    return ax.plot_surface(x, y, z, color=color, alpha=alpha, linewidth=0, shade=True)


def draw_path(ax: Any, points: ArrayLike, color: Any = "C0", linewidth: float = 2.0, **kwargs: Any) -> Any:
    """Draw a 3D path of points (M, 3); returns the line."""
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"path points must have shape (M, 3), got {P.shape}")
    return ax.plot(P[:, 0], P[:, 1], P[:, 2], color=color, lw=linewidth, **kwargs)[0]


def set_equal_aspect(ax: Any, points: ArrayLike, margin: float = 0.05) -> None:
    """Give the 3D axes equal scales on x, y, z around the points (..., 3)."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    lo, hi = P.min(axis=0) - margin, P.max(axis=0) + margin
    mid, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.9)


def _label_axes(ax: Any, frame: Frame) -> None:
    sub = "B" if frame == "body" else "0"
    ax.set_xlabel(f"$x_{sub}$ (m)")
    ax.set_ylabel(f"$y_{sub}$ (m)")
    ax.set_zlabel(f"$z_{sub}$ (m)")


def _sphere_points(obs: tuple[NDArray[np.float64], float] | None) -> NDArray[np.float64]:
    if obs is None:
        return np.empty((0, 3))
    c, r = obs
    return np.array([c - r, c + r])


def figure_postures(
    arm: Arm,
    postures: Sequence[ArrayLike],
    labels: Sequence[str] | None = None,
    obstacle: Any = None,
    frame: Frame = "body",
    title: str | None = None,
    view: tuple[float, float] = (20.0, -60.0),
    figsize: tuple[float, float] = (6.0, 5.5),
) -> Figure:
    """Several postures (each (7,)) in one 3D axes, one color each, with a legend.

    Args:
        obstacle: ``None``, ``(center, radius)`` in ``frame``, or an object with
            ``.center`` and ``.radius`` (e.g. a :class:`~baxter_redundancy.geometry.Scenario`).
        view: (elevation, azimuth) in degrees.
    """
    if len(postures) == 0:
        raise InputError("figure_postures needs at least one posture")
    if labels is not None and len(labels) != len(postures):
        raise InputError(f"got {len(labels)} labels for {len(postures)} postures")
    obs = _obstacle(obstacle)
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot(projection="3d")
    pts = [_sphere_points(obs)]
    for i, q in enumerate(postures):
        label = labels[i] if labels is not None else f"posture {i + 1}"
        draw_arm(ax, arm, q, color=f"C{i % 10}", frame=frame, label=label)
        pts.append(arm_points(arm, q, frame))
    if obs is not None:
        draw_sphere(ax, *obs)
    set_equal_aspect(ax, np.vstack(pts))
    _label_axes(ax, frame)
    ax.view_init(*view)
    ax.legend(loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def _draw_run(
    ax: Any,
    arm: Arm,
    Q: NDArray[np.float64],
    obs: tuple[NDArray[np.float64], float] | None,
    frame: Frame,
    color: Any,
    ghosts: int,
    desired: NDArray[np.float64] | None,
    mark: int | None,
    mark_label: str,
) -> NDArray[np.float64]:
    idx = np.unique(np.linspace(0, len(Q) - 1, max(ghosts, 2)).round().astype(int))
    for i in idx[:-1]:
        draw_arm(ax, arm, Q[i], color=color, frame=frame, alpha=0.25, linewidth=5.0, joints=False)
    if mark is not None:
        if not -len(Q) <= mark < len(Q):
            raise InputError(f"mark index {mark} is outside the trajectory of {len(Q)} samples")
        draw_arm(ax, arm, Q[mark], color="C1", frame=frame, linewidth=5.0, label=mark_label)
    draw_arm(ax, arm, Q[-1], color=color, frame=frame, label="arm (last posture)")
    tool = arm_points(arm, Q, frame)[:, -1, :]  # (M, 3)
    if desired is not None:
        draw_path(ax, desired, color="C0", linewidth=3.0, label="desired path")
    draw_path(ax, tool, color="C3", linewidth=1.5, linestyle="--", label="tool path")
    if obs is not None:
        draw_sphere(ax, *obs)
    return np.vstack([arm_points(arm, Q[idx], frame).reshape(-1, 3), _sphere_points(obs)])


def figure_compare(
    arm: Arm,
    q_uncontrolled: ArrayLike,
    q_controlled: ArrayLike,
    obstacle: Any = None,
    frame: Frame = "body",
    desired_path: ArrayLike | None = None,
    titles: tuple[str, str] = ("uncontrolled ($k_1 = 0$)", "controlled"),
    ghosts: int = 6,
    layout: Literal["row", "column"] = "row",
    view: tuple[float, float] = (20.0, -60.0),
    figsize: tuple[float, float] | None = None,
    mark: tuple[int | None, int | None] = (None, None),
    mark_label: str = "first contact",
) -> Figure:
    """Uncontrolled vs controlled runs side by side (thesis Figures 3.2 and 3.3).

    Args:
        arm: the arm.
        q_uncontrolled: joint trajectory of the uncontrolled run (rad), (M, 7).
        q_controlled: joint trajectory of the controlled run (rad), (M', 7).
        obstacle: ``None``, ``(center, radius)`` in ``frame``, or an object with ``.center``
            and ``.radius``.
        frame: frame of the drawing and of the obstacle: ``"body"`` or ``"base"``.
        desired_path: the desired tool path (m), (P, 3) in ``frame``, drawn in both axes.
        titles: titles of the two axes.
        ghosts: number of postures drawn along each run (faded, the last one bold).
        layout: ``"row"`` (left/right, Figure 3.2) or ``"column"`` (top/bottom, Figure 3.3).
        view: (elevation, azimuth) in degrees, the same for both axes.
        figsize: figure size (inches); by default from ``layout``.
        mark: sample indices (uncontrolled, controlled) of a posture to draw in orange,
            e.g. the first contact with the obstacle (computed by the caller); None: none.
        mark_label: legend label of the marked posture.

    Returns:
        A figure with two 3D axes sharing limits and view.
    """
    Qu = np.asarray(q_uncontrolled, dtype=np.float64)
    Qc = np.asarray(q_controlled, dtype=np.float64)
    for name, Q in (("q_uncontrolled", Qu), ("q_controlled", Qc)):
        if Q.ndim != 2 or Q.shape[1] != arm.n or len(Q) == 0:
            raise InputError(f"{name} must be a joint trajectory of shape (M, {arm.n}), got {Q.shape}")
    obs = _obstacle(obstacle)
    desired = None if desired_path is None else np.asarray(desired_path, dtype=np.float64)
    shape = (1, 2) if layout == "row" else (2, 1)
    if figsize is None:
        figsize = (11.0, 5.5) if layout == "row" else (6.0, 10.0)
    fig = Figure(figsize=figsize, layout="constrained")
    axes = [fig.add_subplot(*shape, i + 1, projection="3d") for i in range(2)]
    pts = []
    runs = zip(axes, (Qu, Qc), ("C7", "C2"), titles, mark, strict=True)
    for ax, Q, color, title, m in runs:
        pts.append(_draw_run(ax, arm, Q, obs, frame, color, ghosts, desired, m, mark_label))
        ax.set_title(title)
    allpts = np.vstack(pts + ([desired] if desired is not None else []))
    for ax in axes:
        set_equal_aspect(ax, allpts)
        _label_axes(ax, frame)
        ax.view_init(*view)
    axes[0].legend(loc="upper left", fontsize="small")
    return fig
