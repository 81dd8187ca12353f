"""The thesis's published results beside ours, with the reason for each difference.

The thesis numbers are quoted from its chapter II section 2 (the global search) and the
captions and text of Figures 3.1-3.3 (the experiments); the reference text is
``reference/000_3cd9c5e5136b385c.txt`` of this project. Our numbers come from the search and
the runs the report is given; the reasons restate the README ("Global manipulability
search", "Cartesian velocity control and the thesis experiments").
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

from baxter_redundancy.loop.result import Result

__all__ = ["THESIS", "Row", "comparison"]

THESIS = {
    "max_W": 0.8199,  # ch. II s. 2: "Maximum W is 0.8199" (W = volume = d(6) w)
    "min_W": 1.7855e-6,  # ch. II s. 2: "almost zero (1.7855 x 10^-6)"
    "grid_deg": 20.0,  # ch. II s. 2: the 20-degree grid with offsets
    "cases": 410_572_800,  # ch. II s. 2: "An estimate of 410,572,800 cases"
}


class Row(NamedTuple):
    """One line of the table: what, the thesis's value, ours, and why they differ (or agree)."""

    quantity: str
    thesis: str
    ours: str
    reason: str


def _by_prefix(runs: Sequence[Result], prefix: str) -> list[Result]:
    return [r for r in runs if r.name.startswith(prefix)]


def _robot_of_search(search: dict[str, Any]) -> str | None:
    """The robot of a non-Baxter search (its ``arm_description`` names it), or None for Baxter's."""
    desc = search.get("arm_description")
    robot = desc.get("robot", "baxter") if isinstance(desc, dict) else "baxter"
    return None if robot == "baxter" else str(robot)


def _robot_of_run(res: Result) -> str:
    arm = res.meta.get("arm")
    return str(arm.get("robot", "baxter")) if isinstance(arm, dict) else "baxter"


def _below(volume: float) -> str:
    """How our maximum W compares with the thesis's, in per cent (``12% below``)."""
    r = (float(volume) / THESIS["max_W"] - 1.0) * 100.0
    return f"{abs(r):.0f}% {'below' if r < 0 else 'above'}"


def comparison(search: dict[str, Any] | None, runs: Sequence[Result] = ()) -> list[Row]:
    """The rows of the thesis table for a search (``search.json`` dict) and the demo's runs.

    No search gives a row saying so, and so does another arm's search (nothing of it is compared);
    the figures' rows come from Baxter's runs among ``runs`` (another arm's are not compared), each
    row once its runs are there. The maximum's difference is computed from the search given.
    """
    rows: list[Row] = []
    other = None if search is None else _robot_of_search(search)
    if other is not None:  # another arm's search: nothing of it is the thesis's Baxter
        rows.append(
            Row(
                "global search",
                "ch. II s. 2 (Baxter's arm)",
                f"a search of the {other} arm: not compared",
                "the thesis searched Baxter's arm; another arm's manipulability is not its result",
            )
        )
    elif search is not None:
        best = search.get("refined_max") or search["max"]
        worst = search.get("refined_min") or search["min"]
        rows += [
            Row(
                "configurations of the grid (thesis: 20 degrees, offsets)",
                f"{THESIS['cases']:,} (an estimate)",
                f"{int(search['cases']):,} exact (step {search['step_deg']:g} deg, "
                f"{len(search['offsets_deg'])} offsets)",
                "the thesis multiplied the offset-0 grid by the number of offsets; a larger offset leaves "
                "less room below each upper limit, so the joints lose grid values one after another",
            ),
            Row(
                "maximum W = d(6) w",
                f"{THESIS['max_W']:.4f}",
                f"grid {search['max']['volume']:.6g}; refined {best['volume']:.8g} (w = {best['w']:.6g})",
                f"{_below(best['volume'])} the thesis; ours is certified (independent starts agree, projected gradient "
                "zero, above every grid value); the thesis gives no maximising configuration, and its "
                "MATLAB model may differ (its printed DH table misprints row 2: theta_1 + 90 deg for "
                "theta_2 + 90 deg)",
            ),
            Row(
                "minimum W on the grid",
                f"{THESIS['min_W']:.5g} (almost zero)",
                f"grid {search['min']['volume']:.3g} (w = {search['min']['w']:.3g}); refined w = {worst['w']:.2g}",
                "both are 'almost zero': the grid minimum is set by how near a grid point falls to the "
                "singular set, which depends on the offsets and the model; refined, it is an exact "
                "singularity (the arm stretched), W = 0 to rounding",
            ),
        ]
    else:
        rows.append(Row("global search", "ch. II s. 2", "not in this report", "no search was given"))
    runs = [r for r in runs if _robot_of_run(r) == "baxter"]  # the thesis's figures are Baxter's runs
    sing = sorted(_by_prefix(runs, "singularity"), key=lambda r: r.meta.get("controller", {}).get("k1", 0.0))
    if len(sing) >= 2:
        lo, hi = sing[0], sing[-1]
        k = lambda r: r.meta.get("controller", {}).get("k1", math.nan)  # noqa: E731
        grows = all(b.min_w >= a.min_w for a, b in itertools.pairwise(sing))
        rows.append(
            Row(
                "Figure 3.1: singularity avoidance",
                "w stays higher with the null-space term (k1 > 0) than without",
                f"min w {lo.min_w:.4f} (k1 = {k(lo):g}) -> {hi.min_w:.4f} (k1 = {k(hi):g}); "
                f"{'grows' if grows else 'does not grow'} with k1; path error <= "
                f"{max(r.max_position_error for r in sing) * 1e3:.2f} mm",
                ("same result" if grows else "differs here: min w does not grow with k1 in these runs")
                + "; our line (0.44 m along Y of the body frame {B}) was chosen by measurement: "
                "along Y of the arm frame {0} the start posture sits on the maximum of w over its "
                "self-motion and k1 changes nothing",
            )
        )
    for key, fig in (("body_y", "3.2"), ("body_z", "3.3")):
        pair = _by_prefix(runs, f"obstacle_{key}")
        plain = [r for r in pair if r.meta.get("controller", {}).get("k1", 0.0) == 0.0]
        ctl = [r for r in pair if r.meta.get("controller", {}).get("k1", 0.0) > 0.0]

        def dist(rs: list[Result]) -> float | None:
            return rs[0].min_obstacle_distance if rs else None

        def clear(rs: list[Result]) -> str:
            d = dist(rs)
            return "not run" if d is None else f"{d * 1e3:+.1f} mm"

        dp, dc = dist(plain), dist(ctl)
        if dp is not None and dc is not None:
            verdict = (
                "same result" if dp < 0 <= dc else "differs here: not (uncontrolled hits, controlled clear)"
            )
        else:
            verdict = "half of the pair ran"

        if plain or ctl:
            rows.append(
                Row(
                    f"Figure {fig}: obstacle avoidance ({key.replace('_', ' ')})",
                    "the uncontrolled arm hits the obstacle; with the taught posture (4.1)-(4.2) it passes",
                    f"min link-sphere distance: uncontrolled {clear(plain)}, controlled {clear(ctl)}",
                    f"{verdict}; the thesis gives no numbers for the ball, so ours are our scenarios "
                    "(geometry/scenarios.py) and theta_r is taught at the first contact by null-space motion",
                )
            )
    return rows
