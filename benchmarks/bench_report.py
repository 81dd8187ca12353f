"""Benchmark of the HTML report (issue 13): page size, time to interactive, playback rate.

Run from the repository root:

    .venv/bin/python benchmarks/bench_report.py             # the demo's report and the full report
    .venv/bin/python benchmarks/bench_report.py --loads 9   # more loads per page

It writes ``demo --report`` (the full demo, 5 values of k1) and ``report`` (demo, search,
IK self-motion) into a temporary folder with the installed CLI, then loads each page
``--loads`` times in a fresh headless Chromium (the system's, via Playwright; the flags of
tests/test_report.py) and prints the median time to interactive (the page's own
``performance.now()`` when its script has built every view and drawn the first frame,
counted from navigation start) and the frames drawn per second while the first run plays
at 1x for 2 s (software WebGL: --disable-gpu).
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}"


def cli(*args: str) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "baxter_redundancy.cli", *args], check=True, capture_output=True)
    return time.perf_counter() - t


def measure(pw, chromium: str, page: Path, loads: int) -> tuple[list[float], list[float], float]:
    ready, wall, fps = [], [], []
    for _ in range(loads):
        with tempfile.TemporaryDirectory() as ud:
            ctx = pw.chromium.launch_persistent_context(
                ud,
                executable_path=chromium,
                args=FLAGS,
                headless=True,
                viewport={"width": 1280, "height": 1000},
            )
            try:
                pg = ctx.new_page()
                t0 = time.perf_counter()
                pg.goto(page.as_uri())
                while not pg.evaluate("window.reportState !== undefined && window.reportState.ready > 0"):
                    pg.wait_for_timeout(10)
                wall.append(time.perf_counter() - t0)
                ready.append(pg.evaluate("window.reportState.ready") / 1e3)
                r0 = pg.evaluate("window.reportState.renders")
                pg.click("#play")
                pg.wait_for_timeout(2000)
                fps.append((pg.evaluate("window.reportState.renders") - r0) / 2.0)
            finally:
                ctx.close()
    return ready, wall, statistics.median(fps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--loads", type=int, default=5, help="loads per page (median reported)")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    version = subprocess.run([args.chromium, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"machine: {machine()}; {version}; python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as d:
        demo, full = Path(d) / "demo", Path(d) / "report"
        cli("demo", "--no-figures", "--report", "--out", str(demo))  # warm-up: numba caches
        t_demo = cli("demo", "--no-figures", "--report", "--out", str(demo))
        t_full = cli("report", "--out", str(full))
        pages = {
            f"demo --report ({t_demo:.1f} s)": demo / "report" / "index.html",
            f"report ({t_full:.1f} s)": full / "index.html",
        }
        with sync_playwright() as pw:
            for name, page in pages.items():
                ready, wall, fps = measure(pw, args.chromium, page, args.loads)
                print(
                    f"{name}: {page.stat().st_size / 1e6:.2f} MB; time to interactive median "
                    f"{statistics.median(ready):.2f} s (range {min(ready):.2f}-{max(ready):.2f}, {len(ready)} loads; "
                    f"wall incl. navigation {statistics.median(wall):.2f} s); playback {fps:.0f} frames/s"
                )


if __name__ == "__main__":
    main()
