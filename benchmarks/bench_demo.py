"""The main job's time as a new user meets it: `baxter-redundancy demo` cold and warm, and figure time.

Cold means nothing compiled is cached: each cold run uses a fresh copy of the package's source (no
``__pycache__``, so no numba cache beside it) and a fresh, empty ``NUMBA_CACHE_DIR``; the warm run
that follows uses the same copy and cache folder, now filled. Every command runs in its own process
(``python -m baxter_redundancy.cli demo ...``), timed from the outside (wall clock, so it includes
Python's start-up and the imports).

The figures: a 30 s line at 1 kHz (30,001 samples) through `track`'s four figures (w, path, joints,
obstacle distance), drawn from the decimated series (:mod:`baxter_redundancy.plots.decimate`) and,
for comparison, from every sample.

    python benchmarks/bench_demo.py                               # demo and demo --quick, cold and warm
    python benchmarks/bench_demo.py --commands "demo --all"       # any demo options, ';'-separated
    python benchmarks/bench_demo.py --json benchmarks/demo.json   # the docs' table (docs/benchmarks/demo.md)
    python benchmarks/bench_demo.py --commands demo --repeat 3    # three cold starts (a loaded machine varies)
    python benchmarks/bench_demo.py --commands demo --compare REV # alternately git revision REV and this tree

Wall time on a shared machine follows its load; the CPU time (the demo's and its child processes')
and the load average before each run are reported beside it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def machine() -> str:
    """CPU model, CPUs and Python version (from lscpu)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        info = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        return (
            f"{info['Model name'].strip()}, {info['CPU(s)'].strip()} CPUs, Python {platform.python_version()}"
        )
    except Exception:  # pragma: no cover - no lscpu
        return f"{platform.processor()}, Python {platform.python_version()}"


def fresh_copy(into: Path, rev: str | None = None) -> Path:
    """A copy of the package's source without any ``__pycache__`` (so without numba's cache files).

    ``rev``: the source of that git revision instead of the working tree's (``git archive``).
    """
    dest = into / "src"
    if rev is None:
        shutil.copytree(
            SRC, dest, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.egg-info")
        )
        return dest
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar.stdout, check=True)
    return dest


def time_demo(args: list[str], src: Path, cache: Path, out: Path) -> tuple[float, float, int]:
    """Wall time (s), CPU time (s) and exit status of one ``demo`` process on ``src`` with ``cache``.

    The CPU time is the process's and its children's (the cold start's compiling worker, the
    reactive pool), user plus system.
    """
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache), "COLUMNS": "80"}
    cmd = [sys.executable, "-m", "baxter_redundancy.cli", *args, "--no-show", "--out", str(out)]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if res.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(args)} exited {res.returncode}:\n{res.stderr[-2000:]}")
    return dt, cpu, res.returncode


def _cpu() -> float:
    """CPU seconds of this process and its ended children (a figure's forked copy), user plus system."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def figure_time(duration: float = 30.0, dt: float = 0.001, repeat: int = 3) -> dict[str, Any]:
    """Seconds to draw and save `track`'s figures of a ``duration`` s run at ``1 / dt`` Hz (best of ``repeat``)."""
    sys.path.insert(0, str(SRC))
    import baxter_redundancy.plots.decimate as D
    from baxter_redundancy.cli.demo import _track_figures
    from baxter_redundancy.experiments.config import validate
    from baxter_redundancy.experiments.runner import run_config

    cfg = validate(
        {
            "run": {"name": "long", "dt": dt, "record_every": 1},
            "trajectory": {"kind": "circle", "radius": 0.05, "speed": 0.05, "duration": duration},
            "controller": {"k1": 5.0},
            "obstacle": {"center": [0.3, 0.9, 0.9], "radius": 0.05},
        },
        "bench",
    )
    res = run_config(cfg)
    out: dict[str, Any] = {"duration_s": duration, "dt_s": dt, "samples": len(res.t), "count": 4}
    orig = D.MAX_POINTS
    out["max_points"] = orig
    with tempfile.TemporaryDirectory() as d:
        for label, cap in (("seconds", orig), ("seconds_every_sample", 10**12)):
            D.MAX_POINTS = cap
            best, cpu = float("inf"), float("inf")
            for _ in range(repeat):
                t0, c0 = time.perf_counter(), _cpu()
                _track_figures(Path(d) / label, res)
                best, cpu = min(best, time.perf_counter() - t0), min(cpu, _cpu() - c0)
            out[label], out[label.replace("seconds", "cpu_seconds")] = best, cpu
        D.MAX_POINTS = orig
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--commands", default="demo;demo --quick", help="';'-separated demo command lines")
    ap.add_argument(
        "--repeat", type=int, default=1, help="cold (and warm) runs per command, each from scratch"
    )
    ap.add_argument(
        "--compare",
        metavar="REV",
        help="also time git revision REV's source, alternating with the working tree's (REV first)",
    )
    ap.add_argument("--no-figures-bench", action="store_true", help="skip the figure timing")
    ap.add_argument("--json", type=Path, help="write the results here")
    a = ap.parse_args()
    load = os.getloadavg()[0]
    report: dict[str, Any] = {"machine": machine(), "load_average": load, "runs": []}
    print(f"{report['machine']}, load average {load:.1f}")
    for line in [c.strip() for c in a.commands.split(";") if c.strip()]:
        args = line.split()
        for _ in range(max(1, a.repeat)):
            for rev in [a.compare, None] if a.compare else [None]:
                label = line if rev is None else f"{line} (at {rev})"
                with tempfile.TemporaryDirectory(prefix="bench-demo-") as d:
                    tmp = Path(d)
                    src, cache = fresh_copy(tmp, rev), tmp / "numba-cache"
                    cache.mkdir()
                    for kind in ("cold", "warm"):
                        before = os.getloadavg()[0]
                        sec, cpu, code = time_demo(args, src, cache, tmp / f"out-{kind}")
                        print(
                            f"{label:<28} {kind:<5} {sec:7.1f} s  CPU {cpu:6.1f} s  load {before:4.1f}"
                            f"  (exit {code})",
                            flush=True,
                        )
                        report["runs"].append(
                            {
                                "command": f"baxter-redundancy {label}",
                                "cache": kind,
                                "seconds": sec,
                                "cpu_seconds": cpu,
                                "load_average": before,
                            }
                        )
    if not a.no_figures_bench:
        f = figure_time()
        report["figures"] = f
        print(
            f"figures of a {f['duration_s']:g} s run at {1 / f['dt_s']:g} Hz ({f['samples']} samples): "
            f"{f['seconds']:.2f} s decimated (CPU {f['cpu_seconds']:.2f} s), "
            f"{f['seconds_every_sample']:.2f} s from every sample (CPU {f['cpu_seconds_every_sample']:.2f} s)"
        )
    report["load_average_end"] = os.getloadavg()[0]
    if a.json:
        a.json.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
