"""The figures of the two thesis experiments, for Baxter's demo and the demo re-posed for another arm.

:func:`experiment_figures` draws, into one folder: w(t) per k1, the tool paths and the joints of the
singularity runs, and per obstacle pair (:class:`ObstaclePair`) the link-ball distance, the tool path,
optionally the controlled run's joints, and both runs in 3D. Only the titles and file names differ
between the two demos. The figures are drawn by :func:`~baxter_redundancy.plots.save.save_pngs`
(two processes where a second core is free).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from baxter_redundancy.experiments.runner import first_contact
from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.loop.result import Result
from baxter_redundancy.robots.arm import Arm

__all__ = ["ObstaclePair", "experiment_figures"]


@dataclass(frozen=True)
class ObstaclePair:
    """An obstacle experiment's uncontrolled and controlled (taught) runs, and how to label them.

    Attributes:
        prefix: the figures' file names, ``<prefix>_distance.png``, ``_path``, ``_joints``, ``_3d``.
        title: the start of the distance and path figures' titles, e.g. ``"Obstacle avoidance (body_y)"``.
        arm: the arm of both runs.
        plain: the uncontrolled run (k1 = 0).
        ctl: the controlled run.
        obstacle: the ``[obstacle]`` table (``center`` (m), ``radius`` (m), ``frame``).
        distance: what the distance figure shows (after the title).
        joints: also draw the controlled run's joints.
        layout: the 3D figure's two panels side by side (``"row"``) or stacked.
    """

    prefix: str
    title: str
    arm: Arm
    plain: Result
    ctl: Result
    obstacle: dict[str, Any]
    distance: str = "minimum link-ball distance"
    joints: bool = False
    layout: Literal["row", "column"] = "row"


_Job = tuple[str, Callable[[], Any], float, float]


def experiment_figures(
    d: Path, sing: Sequence[Result], w_title: str, path_title: str, pairs: Sequence[ObstaclePair]
) -> list[Path]:
    """Draw the experiments' figures into ``d``; returns their paths.

    ``sing``: the singularity runs in order of k1 (the first is k1 = 0), drawn as
    ``singularity_w.png`` (titled ``w_title``), ``singularity_path.png`` (``path_title``) and the
    joints of the first and last run. Then each of ``pairs`` (:class:`ObstaclePair`).
    """
    from baxter_redundancy.plots.arm3d import figure_compare
    from baxter_redundancy.plots.control import (
        figure_joints,
        figure_manipulability,
        figure_obstacle_distance,
        figure_path,
    )
    from baxter_redundancy.plots.save import save_pngs

    runs = list(sing)
    last = runs[-1].name.removeprefix("singularity_")
    jobs: list[_Job] = [  # (name, draw, dpi, relative cost: a 3D figure about twice a 2D one)
        ("singularity_w.png", lambda: figure_manipulability(runs, w_title), 110, 1.0),
        ("singularity_path.png", lambda: figure_path(runs, path_title), 110, 1.2),
        ("singularity_joints_k1_0.png", lambda: figure_joints(runs[0]), 110, 1.0),
        (f"singularity_joints_{last}.png", lambda: figure_joints(runs[-1]), 110, 1.0),
    ]
    for p in pairs:
        jobs.append(
            (
                f"{p.prefix}_distance.png",
                lambda p=p: figure_obstacle_distance([p.plain, p.ctl], f"{p.title}: {p.distance}"),
                110,
                1.0,
            )
        )
        jobs.append(
            (
                f"{p.prefix}_path.png",
                lambda p=p: figure_path([p.plain, p.ctl], f"{p.title}: tool path"),
                110,
                1.2,
            )
        )
        if p.joints:
            jobs.append((f"{p.prefix}_joints.png", lambda p=p: figure_joints(p.ctl), 110, 1.0))
        jobs.append((f"{p.prefix}_3d.png", lambda p=p: _compare(figure_compare, p), 110, 2.0))
    return save_pngs(d, jobs)


def _compare(figure_compare: Callable[..., Any], p: ObstaclePair) -> Any:
    """Both runs of ``p`` in 3D, the desired path and the ball, the uncontrolled run's first contact marked."""
    ob = p.obstacle
    path = p.ctl.T_des[:, :3, 3]
    if ob["frame"] != "base":
        path = to_body(p.arm.T_body_base, path)
    return figure_compare(
        p.arm,
        p.plain.q,
        p.ctl.q,
        obstacle=(np.asarray(ob["center"]), ob["radius"]),
        frame=ob["frame"],
        desired_path=path,
        titles=(
            f"uncontrolled ($k_1 = 0$): min distance {p.plain.min_obstacle_distance * 1e3:.0f} mm",
            f"controlled ($k_1 = {p.ctl.meta['controller']['k1']:g}$): min distance "
            f"{p.ctl.min_obstacle_distance * 1e3:.0f} mm",
        ),
        layout=p.layout,
        mark=(first_contact(p.plain), None),
    )
