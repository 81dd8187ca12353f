"""mkdocs hooks: the pages generated at build time, so that each figure and each option has one source.

* ``<!-- generated: cli -->``: the ``--help`` of the program and of every command, rendered by typer
  itself (the text a user sees, at 100 columns).
* ``<!-- generated: avoidance -->``: the table of ``benchmarks/avoidance.json`` (the benchmark's output).
* ``<!-- generated: demo-bench -->``: the table of ``benchmarks/demo.json`` (``benchmarks/bench_demo.py``).
* ``<!-- generated: families -->``: the tables of ``benchmarks/families*.json`` (per stopping distance,
  tuning and held-out seed), ``benchmarks/bench_families.py``'s output.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HELP_WIDTH = 100


def cli_reference() -> str:
    """Markdown of ``baxter-redundancy --help`` and ``<command> --help`` for every command, from typer."""
    import typer
    from typer.testing import CliRunner

    from baxter_redundancy.cli import PROG, app

    env = {"COLUMNS": str(HELP_WIDTH), "NO_COLOR": "1", "TERM": "dumb"}
    runner = CliRunner()

    def help_of(args: list[str]) -> str:
        res = runner.invoke(app, [*args, "--help"], env=env, prog_name=PROG)
        if res.exit_code != 0:
            raise RuntimeError(f"{PROG} {' '.join(args)} --help exited {res.exit_code}: {res.output}")
        return "\n".join(line.rstrip() for line in res.output.rstrip().splitlines())

    group = typer.main.get_command(app)
    out = [f"## `{PROG}`\n", "```text", help_of([]), "```\n"]
    for name in group.commands:  # registration order: the help's order
        out += [f"## `{PROG} {name}`\n", "```text", help_of([name]), "```\n"]
    return "\n".join(out)


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def avoidance_table(path: Path = ROOT / "benchmarks" / "avoidance.json") -> str:
    """The benchmark's summary table, from its JSON (the order of the JSON's methods)."""
    d: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    rows = [
        f"Seed {d['seed']}, {d['scenes']} scenes, dt = {d['dt_s'] * 1e3:g} ms, success = no penetration and "
        f"a path error below {d['success_path_error_m'] * 1e3:g} mm; machine: {d['machine']}.\n",
        "| method | success | min clearance | max path error | step median | step p99 |",
        "|---|---|---|---|---|---|",
    ]
    order = ["k1=0", "taught", "gradient", "mk", "qp", "qp-clearance"]
    keys = sorted(d["methods"], key=lambda k: (order.index(k) if k in order else len(order), k))
    for key in keys:
        m = d["methods"][key]
        if not m.get("available", True):
            continue
        rows.append(
            f"| {m['name']} | {_pct(m['success_rate'])} ({m['success']}/{m['scenes']}) "
            f"| {m['min_clearance_m'] * 1e3:+.1f} mm | {m['max_path_error_m'] * 1e3:.3g} mm "
            f"| {_us(m['step_median_us'])} | {_us(m['step_p99_us'])} |"
        )
    if d.get("solved_by_none"):
        rows.append(f"\nScenes no method solves: {', '.join(map(str, d['solved_by_none']))}.")
    return "\n".join(rows)


def _us(x: float) -> str:
    return f"{x / 1e3:.3g} ms" if x >= 1000 else f"{x:.3g} us"


def demo_bench_table(path: Path = ROOT / "benchmarks" / "demo.json") -> str:
    """The demo benchmark's table, from its JSON (``benchmarks/bench_demo.py --json``)."""
    if not path.exists():
        return "*(not measured yet: run `python benchmarks/bench_demo.py --json benchmarks/demo.json`)*"
    d: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    rows = [
        f"Machine: {d['machine']}; load average {d['load_average']:.1f} at the start, "
        f"{d.get('load_average_end', d['load_average']):.1f} at the end (the machine was shared).\n",
        "| command | cache | wall time (s) | CPU time (s) | load average |",
        "|---|---|---:|---:|---:|",
    ]
    rows += [
        f"| `{r['command']}` | {r['cache']} | {r['seconds']:.1f} | "
        + (f"{r['cpu_seconds']:.1f} | {r['load_average']:.1f} |" if "cpu_seconds" in r else "| |")
        for r in d["runs"]
    ]
    if "figures" in d:
        f = d["figures"]
        rows.append(
            f"\nThe figures of a {f['duration_s']:g} s run at {1 / f['dt_s']:g} Hz ({f['samples']} samples, "
            f"`track`'s {f['count']} PNG files): {f['seconds']:.2f} s wall ({f['cpu_seconds']:.2f} s CPU) from "
            f"the decimated series, {f['seconds_every_sample']:.2f} s wall "
            f"({f['cpu_seconds_every_sample']:.2f} s CPU) from every sample."
        )
    return "\n".join(rows)


FAMILY_METHODS = ("k1=0", "gradient", "mk", "qp", "qp-clearance", "qp-scan")


def _family_table(path: Path) -> str:
    """One seed of ``benchmarks/bench_families.py``: per family the planner's verdict beside each method."""
    if not path.exists():
        return f"*(not measured yet: `{path.name}`)*"
    d: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    fams = d.get("families", {})
    if not fams:
        return f"*(no family measured yet in `{path.name}`)*"
    names = {}
    for fam in fams.values():
        names.update({k: m["name"] for k, m in fam["methods"].items()})
    keys = [k for k in FAMILY_METHODS if k in names]
    c = d["controller"]
    rows = [
        f"Seed {d['seed']} ({d['role']}), {d['robot']}, dt = {d['dt_s'] * 1e3:g} ms, d_i = {c['d_i']:g} m, "
        f"d_s = {c['d_s'] * 1e3:g} mm, xi = {c['xi']:g} m/s; load average {d['load_average_start']:.1f} at the "
        f"start, {d.get('load_average_end', d['load_average_start']):.1f} at the end; {d['machine']}. "
        + "".join(
            f"Re-run at commit {r['commit']}: {r['what']} (load average {r['load_average_start']:.1f}-"
            f"{r['load_average_end']:.1f}). "
            for r in d.get("reruns", [])
        )
        + "Each cell: success of all scenes / of the scenes the planner calls feasible.\n",
        "| family | scenes | planner: feasible | " + " | ".join(names[k] for k in keys) + " | plan + track |",
        "|---|---:|---:|" + "---|" * len(keys) + "---|",
    ]

    def cell(ok: int, n: int) -> str:
        return f"{100 * ok / n:.0f} % ({ok}/{n})" if n else "-"

    tot = {k: [0, 0] for k in [*keys, "plan+track"]}
    n_all = n_feas = 0
    for f, fam in fams.items():
        n, nf = fam["n"], fam["feasible"]
        n_all, n_feas = n_all + n, n_feas + nf
        cells = []
        for k in keys:
            m = fam["methods"].get(k)
            if m is None:
                cells.append("")
                continue
            tot[k][0] += m["success"]
            tot[k][1] += m["success_feasible"]
            cells.append(f"{cell(m['success'], n)} / {cell(m['success_feasible'], nf)}")
        pt = fam["methods"].get("plan+track")
        if pt is not None:
            tot["plan+track"][1] += pt["success_feasible"]
        rows.append(
            f"| {f} | {n} | {nf} | "
            + " | ".join(cells)
            + f" | {cell(pt['success_feasible'], nf) if pt else ''} |"
        )
    rows.append(
        f"| **all** | {n_all} | {n_feas} | "
        + " | ".join(f"{cell(tot[k][0], n_all)} / {cell(tot[k][1], n_feas)}" for k in keys)
        + f" | {cell(tot['plan+track'][1], n_feas)} |"
    )
    rows.append(
        "\nFailures of QP + clearance by category (first thing that went wrong; "
        "'(infeasible)': on a scene the planner calls infeasible):\n"
    )
    for f, fam in fams.items():
        m = fam["methods"].get("qp-clearance")
        if m is not None:
            cats = ", ".join(f"{k} {v}" for k, v in m["categories"].items()) or "none"
            rows.append(
                f"* {f}: {cats}; entered a fixed obstacle or the body after a relaxed QP: "
                f"{m['entered_after_relaxed_qp']}"
            )
    return "\n".join(rows)


# (JSON of benchmarks/bench_families.py, its heading): the shipped stopping distance first, then the others
FAMILY_FILES = (
    ("families_ds5.json", "Shipped defaults (d_s = 5 mm), tuning seed"),
    ("families_ds5_heldout.json", "Shipped defaults (d_s = 5 mm), held-out seed"),
    ("families_panda_ds5_seed1.json", "Panda, shipped defaults (d_s = 5 mm), tuning seed"),
    ("families_panda_ds5_seed2.json", "Panda, shipped defaults (d_s = 5 mm), held-out seed"),
    ("families_ds10.json", "d_s = 1 cm (the planner's d_min), tuning seed"),
    ("families_ds10_heldout.json", "d_s = 1 cm, held-out seed"),
    ("families.json", "d_s = 5 cm (NEO's, the default before 2026-12-22), tuning seed"),
    ("families_heldout.json", "d_s = 5 cm, held-out seed"),
    ("families_panda_ds10_seed1.json", "Panda, d_s = 1 cm, tuning seed"),
    ("families_panda_ds10_seed2.json", "Panda, d_s = 1 cm, held-out seed"),
    ("families_panda_seed1.json", "Panda, d_s = 5 cm, tuning seed"),
    ("families_panda_seed2.json", "Panda, d_s = 5 cm, held-out seed"),
)


def families_tables() -> str:
    """The family benchmark's tables: each of :data:`FAMILY_FILES` that exists."""
    out = []
    for name, title in FAMILY_FILES:
        if (ROOT / "benchmarks" / name).exists():
            out.append(f"### {title}\n\n" + _family_table(ROOT / "benchmarks" / name))
    return "\n\n".join(out) or "*(not measured yet: run `python benchmarks/bench_families.py`)*"


GENERATORS = {
    "<!-- generated: cli -->": cli_reference,
    "<!-- generated: avoidance -->": avoidance_table,
    "<!-- generated: demo-bench -->": demo_bench_table,
    "<!-- generated: families -->": families_tables,
}


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    for marker, make in GENERATORS.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
