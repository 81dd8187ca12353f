"""The report's experiments: the demo, the global search and an IK self-motion, run or read.

:func:`demo_report` turns the demo's Results into the page's data; :func:`full_report`
runs (or, given folders, reads) all three parts and gives the data of the whole page,
for :func:`baxter_redundancy.report.write_report`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from baxter_redundancy.loop.result import Result
from baxter_redundancy.report import (
    build_report,
    comparison,
    read_demo_folder,
    read_ik_folder,
    read_search_folder,
    run_data,
    search_data,
    selfmotion_data,
)
from baxter_redundancy.robots import baxter

__all__ = ["IK_POSE", "demo_report", "full_report"]

IK_POSE = (
    "thesis_start"  # the self-motion shown: the tool pose of this posture (README, "Inverse kinematics")
)
Step = Callable[[str], None]


def demo_report(
    results: Sequence[Result], search: dict[str, Any] | None = None, **parts: Any
) -> dict[str, Any]:
    """The page's data for the demo's runs (and, when given, a search dict and a ``selfmotion``)."""
    return build_report(
        runs=[run_data(r, other=_partner(r, results)) for r in results],
        search=None if search is None else search_data(search),
        selfmotion=parts.get("selfmotion"),
        thesis_rows=comparison(search, results),
        title=parts.get("title", "baxter-redundancy report: the thesis experiments on the simulated Baxter"),
        notes=parts.get("notes", ()),
    )


def _partner(res: Result, results: Sequence[Result]) -> Result | None:
    """The other arm's Result of the same two-arm run (``<name>_left`` / ``<name>_right``), or None."""
    for mine, theirs in (("_left", "_right"), ("_right", "_left")):
        if res.name.endswith(mine) and "second_arm" in res.meta.get("config", {}):
            name = res.name.removesuffix(mine) + theirs
            return next((r for r in results if r.name == name), None)
    return None


def full_report(
    demo: str | Path | None = None,
    search: str | Path | None = None,
    ik: str | Path | None = None,
    quick: bool = False,
    step: Step | None = None,
) -> dict[str, Any]:
    """Run (or read, where a folder is given) the demo, the search and an IK self-motion.

    Args:
        demo: a ``demo`` run folder to read, or None to run the demo (``quick``: 3 values of k1).
        search: a ``search`` folder to read (its ``search.json``), or None to run the default
            search (20-degree grid, 8 offsets, left arm, hand; about a second).
        ik: an ``ik --all-postures`` folder to read (``manifold.csv``), or None to trace the
            self-motion of the left hand's pose at :data:`IK_POSE`.
        step: called with the name of each part as it starts (progress).
    """
    say = step or (lambda _s: None)
    notes = []
    say("demo")
    if demo is not None:
        results, _ = read_demo_folder(demo)
        notes.append(f"runs read from the demo folder {Path(demo).name}")
    else:  # the demo's own run folder, in a temporary place, read back
        import tempfile

        from baxter_redundancy.experiments.demo import run_demo

        with tempfile.TemporaryDirectory(prefix="baxter-redundancy-report-") as d:
            run_demo(Path(d) / "demo", quick=quick, figures=False)
            results, _ = read_demo_folder(Path(d) / "demo")
    say("search")
    if search is not None:
        sj = read_search_folder(search)
        notes.append(f"search read from {Path(search).name}/search.json")
    else:
        from baxter_redundancy.analysis import search as S

        arm = baxter.left_arm()
        sj = S.run_search(arm, S.make_grid(arm, S.DEFAULT_STEP_DEG, None)).to_json()
    say("self-motion")
    if ik is not None:
        comps, ik_arm = read_ik_folder(ik)
        notes.append(f"self-motion read from {Path(ik).name}/manifold.csv")
    else:
        from baxter_redundancy.analysis.selfmotion import self_motion_family

        ik_arm = baxter.left_arm()
        comps = self_motion_family(ik_arm, ik_arm.fk(ik_arm.pose(IK_POSE)), rng=0)
        notes.append(
            f"self-motion: the left hand's pose at the {IK_POSE} posture, every posture that holds it"
        )
    say("page")
    return demo_report(
        results,
        sj,
        selfmotion=selfmotion_data(comps, ik_arm),
        title="baxter-redundancy report: thesis experiments, global search, IK self-motion",
        notes=notes,
    )
