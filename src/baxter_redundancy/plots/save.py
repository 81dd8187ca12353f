"""Write figures as PNG files, quickly.

* :func:`save_png`: one figure, with fast zlib compression (level 1) instead of PIL's default (6). At
  110 dpi the encoding at level 6 is the largest single cost of saving a figure (about 0.1 s of CPU
  per figure); level 1 makes it several times faster for files about 1.3 times larger.
* :func:`save_pngs`: several figures, drawn by this process and (on Linux, with a second core) a
  forked copy of it at once: a figure is drawn from data already in memory, so the copy needs no
  start-up, and every file is the same as when drawn here.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["PNG_COMPRESS_LEVEL", "FigureJob", "save_png", "save_pngs"]

PNG_COMPRESS_LEVEL = 1

FigureJob = tuple[str, Callable[[], Figure], float, float]  # (file name, make the figure, dpi, cost weight)


def save_png(fig: Figure, path: str | Path, dpi: float = 110) -> Path:
    """Save ``fig`` to ``path`` (PNG) at ``dpi``; returns the path."""
    fig.savefig(path, dpi=dpi, format="png", pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return Path(path)


def _draw(d: Path, jobs: Sequence[FigureJob]) -> None:
    for name, make, dpi, _ in jobs:
        save_png(make(), d / name, dpi)


def _own_streams() -> None:
    """The forked child's own ``sys.stdout`` (discarded) and ``sys.stderr`` (a new stream on a copy of
    file descriptor 2): the parent's may be a progress bar's proxies, whose locks another thread of
    the parent may have held at the fork (a warning printed through them could then never return)."""
    sys.stdout = open(os.devnull, "w", encoding="utf-8")
    try:
        sys.stderr = os.fdopen(os.dup(2), "w", encoding="utf-8", errors="replace")
    except OSError:  # no stderr: discard warnings too
        sys.stderr = sys.stdout


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _split(jobs: Sequence[FigureJob], mine0: float = 0.0) -> tuple[list[FigureJob], list[FigureJob]]:
    """Two shares of about equal cost (the heaviest first, each to the lighter share); ``mine0``: the
    cost the first share has already."""
    mine: list[FigureJob] = []
    other: list[FigureJob] = []
    load = [mine0, 0.0]
    for job in sorted(jobs, key=lambda j: -j[3]):
        k = 0 if load[0] <= load[1] else 1
        (mine, other)[k].append(job)
        load[k] += job[3]
    return mine, other


def save_pngs(d: str | Path, jobs: Sequence[FigureJob], parallel: bool | None = None) -> list[Path]:
    """Draw and save each ``(name, make, dpi, weight)`` of ``jobs`` as ``d / name``; returns the paths.

    With ``parallel`` (default: on Linux with two usable cores and at least four figures) a forked
    child draws about half of them (by ``weight``, a figure's relative cost) while this process
    draws the rest; if the child fails, this process draws its share too. Files are only written
    under ``d`` (created), by the child's share or this process's, never both at once.
    """
    d = Path(d)
    d.mkdir(parents=True, exist_ok=True)
    paths = [d / j[0] for j in jobs]
    if parallel is None:
        parallel = sys.platform == "linux" and hasattr(os, "fork") and _cores() >= 2 and len(jobs) >= 4
    if not parallel:
        _draw(d, jobs)
        return paths
    # The first figure here, before the fork: matplotlib's caches (fonts, text layout, mathtext's
    # parser) are filled once and the child inherits them, instead of filling its own.
    _draw(d, jobs[:1])
    mine, other = _split(jobs[1:], jobs[0][3])
    import gc
    import warnings

    # Every object so far out of the collector's reach for both processes (gc.freeze): a collection
    # would otherwise write to every object's header, copying nearly all of the shared memory.
    gc.freeze()
    try:
        with warnings.catch_warnings():  # Python >= 3.12 warns about fork() beside threads (a progress
            warnings.simplefilter("ignore", DeprecationWarning)  # bar's): the child only draws and exits
            pid = os.fork()
    except OSError:  # no fork (memory, process limit): everything here
        gc.unfreeze()
        _draw(d, [*mine, *other])
        return paths
    if pid != 0:
        gc.unfreeze()
    if pid == 0:  # the child: draw, then leave at once (no atexit, no flushing of the parent's buffers)
        code = 1
        try:
            _own_streams()
            _draw(d, other)
            code = 0
        finally:
            os._exit(code)
    try:
        _draw(d, mine)
        ok = _child_ok(pid, CHILD_TIMEOUT_S)
    except BaseException:  # an error or Ctrl-C here: the child ends before anyone cleans up after us
        import signal

        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except OSError:  # already reaped
            pass
        raise
    if not ok:
        _draw(d, other)  # the child failed, was killed or hung: its share here
    return paths


# A forked copy still drawing after this long is taken to hang: it is killed and its share drawn here.
CHILD_TIMEOUT_S = 300.0


def _child_ok(pid: int, timeout: float) -> bool:
    """Wait (at most ``timeout`` s) for the child ``pid``; whether it exited 0 (else it is killed)."""
    import signal
    import time

    end = time.monotonic() + timeout
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
        if time.monotonic() > end:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return False
        time.sleep(0.01)
