"""The parts of the demo's cold start that are easy to let go stale: the prewarm worker's list of kernel
signatures (a wrong entry is silently skipped, and the demo compiles that kernel itself, on its critical
path), and the figures drawn in two processes (the same files as drawn in one)."""

from __future__ import annotations

import importlib
import inspect
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from baxter_redundancy.experiments.demo import _kernel_signatures
from baxter_redundancy.plots.save import save_pngs


def test_every_prewarm_entry_names_a_kernel_with_that_many_arguments() -> None:
    """Each (module, function, types) is a compiled kernel taking len(types) arguments; the two groups
    compiled at once by the two processes share no function (numba's cache takes two processes saving
    one specialisation at once, not two specialisations of one function)."""
    here, first, then = _kernel_signatures()
    for mod, name, types in [*here, *first, *then]:
        f = getattr(importlib.import_module(f"baxter_redundancy.{mod}"), name)
        assert hasattr(f, "compile"), f"{mod}.{name} is not a numba kernel"
        params = inspect.signature(f.py_func).parameters
        assert len(types) == len(params), f"{mod}.{name}: {len(types)} types for {len(params)} parameters"
    assert not {n for _, n, _ in here} & {n for _, n, _ in first}
    seen = [(m, n, str(t)) for m, n, t in [*here, *first, *then]]
    assert len(seen) == len(set(seen)), "an entry twice"


def _jobs(n: int) -> list:
    def make(i: int) -> Figure:
        fig = Figure(figsize=(2, 1.5))
        ax = fig.add_subplot()
        ax.plot(np.arange(10), np.arange(10) ** (1 + i / 4))
        ax.set_title(f"figure {i}")
        return fig

    return [(f"f{i}.png", lambda i=i: make(i), 60, 1.0 + (i % 3)) for i in range(n)]


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform != "linux", reason="fork: Linux only")
def test_figures_drawn_in_two_processes_are_the_files_of_one(tmp_path: Path) -> None:
    jobs = _jobs(5)
    one = save_pngs(tmp_path / "one", jobs, parallel=False)
    two = save_pngs(tmp_path / "two", jobs, parallel=True)
    assert [p.name for p in one] == [p.name for p in two] == [j[0] for j in jobs]
    for a, b in zip(one, two, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform != "linux", reason="fork: Linux only")
def test_a_failing_child_share_is_drawn_here(tmp_path: Path) -> None:
    """The forked child fails on its first figure (it is not this process: it exits 1); this process then
    draws the child's share itself, so every file is written."""
    parent = os.getpid()
    jobs = _jobs(4)

    def broken_in_child(make):
        def f() -> Figure:
            if os.getpid() != parent:
                raise RuntimeError("child")
            return make()

        return f

    jobs = [(n, broken_in_child(m), dpi, w) for n, m, dpi, w in jobs]
    paths = save_pngs(tmp_path / "d", jobs, parallel=True)
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform != "linux", reason="fork: Linux only")
def test_a_hung_child_is_killed_and_its_share_drawn_here(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A forked copy that never finishes does not hang the command: after ``CHILD_TIMEOUT_S`` it is
    killed and this process draws its share."""
    import time

    import baxter_redundancy.plots.save as S

    monkeypatch.setattr(S, "CHILD_TIMEOUT_S", 1.0)
    parent = os.getpid()

    def hangs_in_child(make):
        def f() -> Figure:
            if os.getpid() != parent:
                time.sleep(3600)
            return make()

        return f

    jobs = [(n, hangs_in_child(m), dpi, w) for n, m, dpi, w in _jobs(4)]
    paths = save_pngs(tmp_path / "d", jobs, parallel=True)
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths)
