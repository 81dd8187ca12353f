"""The demo: both thesis experiments on the simulated Baxter, written into one run folder.

The thesis experiments run first, in this process; the reactive-avoidance suite (``reactive_runs``,
``scenes``) runs after them, here, or with ``workers`` > 1 partly in worker processes
(:func:`run_reactive`) started before the thesis runs so that both proceed together. Every run is a
pure function of its config, so the results are those of a serial run (tested), in the serial order.
On a cold numba cache a second process compiles kernels beside the thesis runs (:class:`Prewarm`).

Layout of the run folder::

    summary.json                 one entry per run (name, k1, min_w, max_path_error_m, ...)
    experiment.json              what was run: configs, taught postures, versions
    <run name>/timeseries.csv    t, q1..q7, qd1..qd7, x, y, z, ..., w, ...
    <run name>/meta.json         config, versions, seed, events, summary
    figures/*.png                w(t) per k1, paths, joints, obstacle distance, 3D postures
    report/index.html            with ``report=True``: the interactive page of the runs
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from baxter_redundancy.experiments import reactive, thesis
from baxter_redundancy.experiments.runner import (
    RunFolder,
    first_contact,
    run_config,
    run_experiment,
    teach_from,
    write_results,
)
from baxter_redundancy.loop.result import Result, versions
from baxter_redundancy.robots import baxter

DemoProgress = Callable[[str, int, int], None]  # (run name, step, steps)


def planned_runs(
    quick: bool = False,
    reactive_runs: bool = True,
    scenes: Sequence[str] | None = None,
    thesis_runs: bool = True,
) -> list[str]:
    """Names of the runs :func:`run_demo` makes, in order (a two-arm run's progress goes by its config)."""
    names: list[str] = []
    if thesis_runs:
        names += [c["run"]["name"] for c in thesis.singularity_avoidance(quick)]
        for plain, ctl in thesis.obstacle_avoidance():
            names += [plain["run"]["name"], ctl["run"]["name"]]
    if reactive_runs:
        names += [cfg["run"]["name"] for _, _, cfg in _reactive_selection(scenes)]
    return names


def _reactive_selection(scenes: Sequence[str] | None) -> list[tuple[str, str, dict[str, Any]]]:
    """The reactive configs of ``scenes`` (None: every scene), in the demo's order."""
    every = reactive.reactive_configs()
    return every if scenes is None else [c for c in every if c[0] in set(scenes)]


def is_baseline(name: str) -> bool:
    """Whether the run ``name`` is a baseline: a comparison whose failure is the expected outcome.

    The uncontrolled runs (k1 = 0) of both thesis experiments, and in the reactive suite every method
    of :data:`~baxter_redundancy.experiments.reactive.BASELINE_METHODS` (k1 = 0 and the methods from
    the literature the suite compares with). A two-arm run's arm suffix (``_left``) is ignored.
    """
    if name.startswith(("singularity_", "obstacle_")):
        return name.endswith("_k1_0")
    base = name.removesuffix("_left").removesuffix("_right")
    return any(base == f"{s}_{m}" for s in reactive.scene_names() for m in reactive.BASELINE_METHODS)


def outcome(entry: dict[str, Any]) -> str:
    """A ``summary.json`` entry's outcome in words: ``ok``, ``baseline: collides``, ``FAILED: misses``, ...

    A run *collides* when its smallest recorded clearance is below zero and *misses* when it left its
    tracking tolerance (``ok`` false). A baseline's collision or miss is its expected outcome and is
    labelled ``baseline: ...``; any other run's is ``FAILED: ...`` (and ``demo`` exits 3).
    """
    d = entry.get("min_obstacle_distance_m")
    what = "collides" if d is not None and d < 0 else "misses" if not entry.get("ok", True) else None
    if what is None:
        return "ok"
    return f"baseline: {what}" if is_baseline(entry["name"]) else f"FAILED: {what}"


def usable_cores() -> int:
    """The cores this process may run on (its affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


LOCAL_METHODS = ("k1_0", "clearance")  # closed-form methods: the thesis runs' compiled step, in this process


def _reactive_batch(jobs: list[tuple[dict[str, Any], dict[str, Any]]], backend: str) -> list[list[Result]]:
    """The runs of each ``(config, backend options)``: a worker process's job (module level: it pickles)."""
    return [run_experiment(cfg, None, backend=backend, backend_options=opts) for cfg, opts in jobs]


def _worker_init() -> None:
    """A worker leaves Ctrl-C to the parent (which ends the workers itself): no traceback from a worker."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Pending:
    """The reactive runs under way (:func:`run_reactive`): :meth:`result` waits for them, :meth:`close` ends them."""

    def __init__(
        self, run: Callable[[], list[list[Result]]], pool: ProcessPoolExecutor | None = None
    ) -> None:
        self._run, self._pool = run, pool

    def result(self) -> list[list[Result]]:
        """Each config's runs, in the order of the configs."""
        return self._run()

    def close(self) -> None:
        """End the worker processes (at once if they are still running; a no-op after :meth:`result`)."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        procs = list(getattr(pool, "_processes", {}).values())  # CPython's pool keeps its workers there
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=5)


def run_reactive(
    configs: Sequence[tuple[str, str, dict[str, Any]]],
    backend: str = "kinematic",
    backend_options: dict[str, Any] | None = None,
    video_dir: Path | None = None,
    workers: int | None = None,
    progress: DemoProgress | None = None,
) -> Pending:
    """Start the reactive runs of ``configs``; :meth:`Pending.result` waits for them, in order.

    With ``workers`` > 1 (default 1: on 2 cores the pool was measured slower, warm and cold, than
    one process: a spawned worker's start-up and kernel loading cost more than the few seconds of
    runs it takes over; ``workers=usable_cores()`` is the parallel mode) the methods other than the closed-form ones
    (:data:`LOCAL_METHODS`, which share the thesis runs' compiled step) run in a pool of ``workers - 1``
    fresh (spawned) processes, one job per method (a worker compiles a method's kernels once), all
    submitted at once so that this process can run the thesis meanwhile; the closed-form ones run here
    when ``result`` is called. With ``workers=1`` (or a live viewer) everything runs here then.
    ``progress`` hears ``(name, k, n)`` from the runs here and ``(name, 1, 1)`` for each config of a
    worker's job as it finishes (from the pool's thread). Call :meth:`Pending.close` when done (it ends the workers on an error).
    """

    def opts_of(cfg: dict[str, Any]) -> dict[str, Any]:
        opts = dict(backend_options or {})
        if video_dir is not None:
            (video_dir / cfg["run"]["name"]).mkdir(parents=True, exist_ok=True)
            opts["video"] = video_dir / cfg["run"]["name"] / "video.mp4"
        return opts

    def here(idx: Sequence[int]) -> list[list[Result]]:
        out = []
        for i in idx:
            cfg = configs[i][2]
            name = cfg["run"]["name"]
            cb = None if progress is None else (lambda k, m, name=name: progress(name, k, m))
            out.append(run_experiment(cfg, cb, backend=backend, backend_options=opts_of(cfg)))
        return out

    # The closed-form methods run here, on the step the thesis runs compiled (or loaded) already; the
    # others go to the workers, one job per method, so that no kernel is compiled twice on a cold cache.
    local = [i for i, c in enumerate(configs) if c[1] in LOCAL_METHODS]
    batches: dict[str, list[int]] = {}
    for i, (_, method, _) in enumerate(configs):
        if method not in LOCAL_METHODS:
            batches.setdefault(method, []).append(i)
    n = 1 if workers is None else max(1, int(workers))
    if n <= 1 or not batches or (backend_options or {}).get("viewer"):  # a live viewer: one process
        return Pending(lambda: here(range(len(configs))))
    import multiprocessing

    pool = ProcessPoolExecutor(  # this process is busy too: one worker fewer than the cores
        max_workers=min(max(1, n - 1), len(batches)),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_worker_init,
    )
    futures: list[tuple[list[int], Future[list[list[Result]]]]] = []

    def gather() -> list[list[Result]]:
        out: list[list[Result] | None] = [None] * len(configs)
        for i, runs in zip(local, here(local), strict=True):
            out[i] = runs
        for idx, f in futures:
            for i, runs in zip(idx, f.result(), strict=True):
                out[i] = runs
        return [r for r in out if r is not None]

    pending = Pending(gather, pool)
    try:
        for idx in sorted(batches.values(), key=len, reverse=True):  # the longest jobs first
            jobs = [(configs[i][2], opts_of(configs[i][2])) for i in idx]
            f = pool.submit(_reactive_batch, jobs, backend)
            if progress is not None:
                names = [configs[i][2]["run"]["name"] for i in idx]
                f.add_done_callback(lambda _f, names=names: [progress(n, 1, 1) for n in names])
            futures.append((idx, f))
    except BaseException:
        pending.close()
        raise
    return pending


# Cold start (nothing compiled cached yet): numba compiles one kernel at a time, and the closed-form step
# (the thesis runs' kernel) with what it calls is most of a cold demo. Its callees are compiled on their
# own first (numba types the step's calls by compiling them, and loads one from its on-disk cache when
# there), so a second process compiles some callees, and then the kernels the runs' summaries call,
# while this one compiles the others and then the step. The cache files are the same either way (a
# kernel's machine code does not depend on which process compiled it), and so are the numbers.
_PREWARM_TIMEOUT_S = 300.0


def _kernel_signatures() -> tuple[list[tuple[str, str, tuple[Any, ...]]], ...]:
    """The demo's kernels as ``(module, function, numba argument types)``, in three groups.

    ``(here, worker_first, worker_then)``: the callees of the closed-form step compiled here (with
    the kernels the runs' set-up calls), those the worker compiles meanwhile, and those it compiles
    next (the integrator's, the summaries' and figures', every specialisation the demo uses). The
    types are the ones the demo's calls have (``dispatcher.signatures`` after a demo run shows
    them); a wrong one costs a needless compilation, never a different number.

    numba's cache is safe for two processes saving the same specialisation at once (the same file
    contents), not two different specialisations of one function (both may take the same data
    file's name): so the first two groups share no function (callees included), and the worker
    starts its third group only when this process has finished its own.
    """
    from numba import types as t

    f8, b1 = t.float64, t.boolean

    def a(ndim: int, readonly: bool = False, dtype: Any = f8) -> Any:
        return t.Array(dtype, ndim, "C", readonly=readonly)

    C1, C2, C3, C4, R1, R2, R3 = a(1), a(2), a(3), a(4), a(1, True), a(2, True), a(3, True)
    kin, so3, lin = "kinematics._kernels", "kinematics._so3", "control.resolvers._linalg"
    here = [
        (kin, "check_q", (C2, R1, R1, b1)),
        (kin, "jacobian_single", (C1, R2, R2, R1, R1, b1)),
        (kin, "jacobian_one", (C3, C1, C2)),
        (kin, "hessian_one", (C3, C2, C3)),
        (so3, "so3_log", (C2, C1)),
        (lin, "svd_solve", (C2, C1, f8, f8, f8, C1)),
        (lin, "reorthonormalise", (C2, C2, f8)),
        (lin, "project_null", (C2, C1, C1)),
    ]
    first = [  # sns calls fits_unscaled, exact_solve2, svd_solve2, gram_lower; the gradient gram_lower
        (lin, "fits_unscaled", (C1, C1, C1, C1)),  # the step's own call (sns' has other layouts)
        (lin, "sns", (C2, C1, C1, C1, C1, C1, f8, f8, f8, f8, C1, t.literal(False))),
        (kin, "manipulability_gradient_one", (C2, C3, C2, C2, C2, C1)),
    ]
    caps = "geometry._kernels"
    then = [  # in the order the demo first calls them
        ("sim._kernels", "check_command", (C1, C1, R1, R1, R1, f8, C1)),
        ("sim._kernels", "integrate", (C1, C1, f8, f8, R1, R1, C1)),
        (kin, "fk_many", (C2, R2, R2, C3)),
        (kin, "jacobian_many", (C2, R2, R2, C3, C3)),
        (kin, "state_many", (C2, R2, R2, b1, C3, C3, C1, C2)),
        (kin, "frames_many", (C2, R2, C4)),  # a read-only q is copied (Chain.prepare): one specialisation
        (caps, "capsule_sphere_many", (C4, R2, C2, C2, f8, b1, C2, C3)),
        (so3, "pose_error_many", (R3, R3, C2)),
        (so3, "so3_log_many", (C3, C2)),
    ]
    return here, first, then


def _compile(sigs: Sequence[tuple[str, str, tuple[Any, ...]]]) -> None:
    """Compile (or load from numba's cache) each ``(module, function, types)`` of ``sigs``."""
    import importlib

    for mod, name, types in sigs:
        try:
            getattr(importlib.import_module(f"baxter_redundancy.{mod}"), name).compile(types)
        except Exception:  # a stale entry only costs its compilation on first use
            continue


def prewarm_worker() -> None:
    """The worker process of :class:`Prewarm`: compiles its kernels, says ``first`` and ``done`` on stdout."""
    import sys

    _, first, then = _kernel_signatures()
    _compile(first)
    print("first", flush=True)
    sys.stdin.readline()  # "go" (or the end: the demo ended) when the demo has compiled its group
    _compile(then)
    print("done", flush=True)
    sys.stdout.close()


def _cold_cache() -> bool:
    """Whether numba has no cache index of the closed-form step yet (a fresh install's first run)."""
    try:
        from baxter_redundancy.control.resolvers import _step

        return not Path(_step.closed_form_step._cache._cache_file._index_path).exists()
    except Exception:  # numba internals moved: behave as warm (compile as needed)
        return False


class Prewarm:
    """On a cold numba cache: a worker process compiling half the closed-form step's callees.

    :meth:`wait_first` compiles this process's half and waits for the worker's, so that compiling
    the step (on its first call) loads the callees from the cache instead of compiling them again.
    On a warm cache, with one usable core, or with ``BAXTER_REDUNDANCY_PREWARM=0``, nothing happens.
    """

    def __init__(self) -> None:
        import subprocess
        import sys
        import threading

        self._proc: Any = None
        self._first, self._done = threading.Event(), threading.Event()
        if os.environ.get("BAXTER_REDUNDANCY_PREWARM", "1") == "0" or usable_cores() < 2 or not _cold_cache():
            return
        code = "from baxter_redundancy.experiments.demo import prewarm_worker; prewarm_worker()"
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-c", code],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
        except OSError:
            return
        threading.Thread(target=self._listen, daemon=True).start()

    def _listen(self) -> None:
        for line in self._proc.stdout:
            if line.strip() == "first":
                self._first.set()
            elif line.strip() == "done":
                self._done.set()
        self._first.set()  # the worker ended (or failed): stop waiting
        self._done.set()

    def wait_first(self, meanwhile: Callable[[], None] | None = None) -> None:
        """Compile this process's callees, run ``meanwhile``, then wait (bounded) for the worker's first group."""
        if self._proc is None:
            return
        _compile(_kernel_signatures()[0])
        try:
            self._proc.stdin.write("go\n")
            self._proc.stdin.close()
        except OSError:  # the worker ended
            pass
        if meanwhile is not None:
            meanwhile()
        self._first.wait(_PREWARM_TIMEOUT_S)

    def wait_done(self) -> None:
        """Wait (bounded) for the worker's last group: before this process compiles kernels of its own
        again (the reactive suite's), so that no two processes save one function's cache at once."""
        if self._proc is not None:
            self._done.wait(_PREWARM_TIMEOUT_S)

    def close(self) -> None:
        """End the worker if it is still compiling (the demo is done, or failed: nothing waits for it)."""
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            import subprocess

            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:  # a worker deaf to SIGTERM: no traceback, no orphan
                proc.kill()
                proc.wait()


def run_demo(
    out: str | Path,
    quick: bool = False,
    progress: DemoProgress | None = None,
    figures: bool = True,
    backend: str = "kinematic",
    backend_options: dict[str, Any] | None = None,
    video: bool = False,
    reactive_runs: bool = True,
    report: bool = False,
    scenes: Sequence[str] | None = None,
    workers: int | None = None,
    thesis_runs: bool = True,
) -> list[dict[str, Any]]:
    """Run experiment 1 (singularity) and experiment 2 (obstacles) into ``out``, on ``backend``.

    With ``reactive_runs`` (not over ROS) also the reactive-avoidance scenes of
    :mod:`~baxter_redundancy.experiments.reactive` (``scenes``: only these; None: all): every method on
    each scene, nothing taught, in ``workers`` processes (:func:`run_reactive`). ``thesis_runs=False``
    leaves the thesis experiments out.

    ``backend``, ``backend_options``: see :func:`baxter_redundancy.experiments.backends.open_robot`;
    with ``video`` each run also writes ``<run>/video.mp4`` (mujoco).
    With ``report``, the folder also holds ``report/index.html``, the interactive page of the
    runs (:mod:`baxter_redundancy.report`). Returns the ``summary.json`` entries. The folder
    appears only when complete.
    """

    def cb(name: str) -> Callable[[int, int], None] | None:
        return None if progress is None else (lambda k, n: progress(name, k, n))

    results: list[Result] = []
    extra: dict[str, Any] = {"versions": versions(), "quick": quick, "experiments": {}}
    if backend != "kinematic":
        extra["backend"] = backend
    if backend == "ros":
        reactive_runs = False
    chosen = _reactive_selection(scenes) if reactive_runs else []
    # a cold cache: a second process compiles too (not beside the reactive pool, which has the cores)
    pool = bool(chosen) and workers is not None and workers > 1
    prewarm = Prewarm() if thesis_runs and not pool else None
    with RunFolder(out, kind="demo") as folder:
        pending = run_reactive(  # started first: the pool works while the thesis runs go on here
            chosen, backend, backend_options, folder.tmp if video else None, workers, progress
        )
        try:
            if prewarm is not None:
                prewarm.wait_first(_import_figure_modules if figures else None)
            entries = _run_into(
                folder.tmp,
                pending,
                chosen,
                quick,
                cb,
                figures,
                backend,
                backend_options,
                video,
                report,
                thesis_runs,
                results,
                extra,
                prewarm,
            )
        finally:
            pending.close()
            if prewarm is not None:
                prewarm.close()
    return entries


def _run_into(
    tmp: Path,
    pending: Pending,
    chosen: Sequence[tuple[str, str, dict[str, Any]]],
    quick: bool,
    cb: Callable[[str], Callable[[int, int], None] | None],
    figures: bool,
    backend: str,
    backend_options: dict[str, Any] | None,
    video: bool,
    report: bool,
    thesis_runs: bool,
    results: list[Result],
    extra: dict[str, Any],
    prewarm: Prewarm | None = None,
) -> list[dict[str, Any]]:
    """The body of :func:`run_demo`: the thesis runs here, the reactive ones from ``pending``, into ``tmp``."""

    def one(c: dict[str, Any], theta_r: Any = None) -> Result:
        name = c["run"]["name"]
        opts = dict(backend_options or {})
        if video:
            (tmp / name).mkdir(parents=True, exist_ok=True)
            opts["video"] = tmp / name / "video.mp4"
        return run_config(c, cb(name), theta_r=theta_r, backend=backend, backend_options=opts)

    sing = [one(c) for c in thesis.singularity_avoidance(quick)] if thesis_runs else []
    results += sing
    if sing:
        extra["experiments"]["singularity_avoidance"] = {
            "runs": [r.name for r in sing],
            "claim": "min w grows with k1 while the path error stays below 1 mm",
            "min_w": {r.name: r.min_w for r in sing},
        }
    pairs: list[tuple[Result, Result, dict[str, Any], dict[str, Any]]] = []
    for plain_cfg, ctl_cfg in thesis.obstacle_avoidance() if thesis_runs else []:
        plain = one(plain_cfg)
        arm = baxter.arm(ctl_cfg["run"]["arm"], tool=ctl_cfg["run"]["tool"])
        taught = teach_from(plain, arm, ctl_cfg)
        ctl = one(ctl_cfg, taught["theta_r"])
        results += [plain, ctl]
        pairs.append((plain, ctl, ctl_cfg, taught))
        extra["experiments"][ctl_cfg["run"]["name"]] = {
            "uncontrolled": plain.name,
            "controlled": ctl.name,
            "t_first_contact_s": taught["t_hit"],
            "q_hit": taught["q_hit"],
            "theta_r": taught["theta_r"],
            "teach_message": taught["teach"].message,
            "obstacle": ctl_cfg["obstacle"],
        }
    by_scene: dict[str, dict[str, list[Result]]] = {}
    if chosen:
        if prewarm is not None:
            prewarm.wait_done()
        for (scene, method, _cfg), runs in zip(chosen, pending.result(), strict=True):
            results += runs
            by_scene.setdefault(scene, {})[method] = runs
        for _plain, ctl, _cfg, _ in pairs:  # the thesis scenes' uncontrolled and taught runs
            key = "thesis_" + ctl.name.removeprefix("obstacle_").split("_k1_")[0]
            if key in by_scene:
                by_scene[key] = {"taught": [ctl], **by_scene[key]}
        extra["experiments"]["reactive"] = {
            scene: {m: [r.name for r in rs] for m, rs in by.items()} for scene, by in by_scene.items()
        }
    entries = write_results(tmp, results, extra)
    if figures:
        if sing:
            _figures(tmp / "figures", sing, pairs)
        if by_scene:
            _reactive_figures(tmp / "figures", by_scene)
        if backend == "mujoco":
            _stills(tmp / "figures", pairs)
    if report:
        from baxter_redundancy.experiments.report import demo_report
        from baxter_redundancy.report import INDEX, write_report_file

        write_report_file(tmp / "report" / INDEX, demo_report(results))
    return entries


def _import_figure_modules() -> None:
    """Import what :func:`_figures` draws with (matplotlib's start-up: done while the worker compiles)."""
    import baxter_redundancy.plots.arm3d
    import baxter_redundancy.plots.control
    import baxter_redundancy.plots.save  # noqa: F401


def _reactive_figures(d: Path, scenes: dict[str, dict[str, list[Result]]]) -> None:
    """Per reactive scene: the clearance of every method over time, and the postures at the closest approach."""
    from baxter_redundancy.experiments.runner import scene_of
    from baxter_redundancy.plots.avoidance import figure_clearance, figure_scene_postures
    from baxter_redundancy.plots.save import save_pngs

    jobs = []
    for scene, by in scenes.items():
        first = next(iter(by.values()))[0]
        cfg = first.meta["config"]
        arms = {
            m: [(baxter.arm(r.meta["arm"]["name"], tool=r.meta["arm"]["tool"]), r) for r in rs]
            for m, rs in by.items()
        }
        sc = scene_of(cfg, arms[next(iter(arms))][0][0])
        title = f"Reactive avoidance ({scene})"
        ds = cfg["controller"]["d_s"]
        clearance = functools.partial(
            figure_clearance, {m: rs[0] for m, rs in by.items()}, f"{title}: clearance", ds
        )
        postures = functools.partial(figure_scene_postures, arms, sc, f"{title}: closest approach")
        jobs += [
            (f"reactive_{scene}_clearance.png", clearance, 110, 1.0),
            (f"reactive_{scene}_3d.png", postures, 90, 2.0),
        ]
    save_pngs(d, jobs)


def _stills(d: Path, pairs: list[tuple[Result, Result, dict[str, Any], dict[str, Any]]]) -> None:
    """MuJoCo renders of the obstacle postures (beside thesis Figures 3.2 / 3.3): at the first contact
    of the uncontrolled run, and the controlled run at the same time."""
    from baxter_redundancy.experiments.runner import obstacle_spheres
    from baxter_redundancy.mujoco import MujocoBaxter

    d.mkdir(parents=True, exist_ok=True)
    for plain, ctl, cfg, _ in pairs:
        key = ctl.name.removeprefix("obstacle_").split("_k1_")[0]
        k = first_contact(plain)
        k = len(plain.t) - 1 if k is None else k
        side = cfg["run"]["arm"]
        for tag, res in (("uncontrolled", plain), ("controlled", ctl)):
            i = min(k, len(res.q) - 1)
            # a still of the first contact: the posture may touch the ball (nothing moves)
            robot = MujocoBaxter({side: res.q[i]}, spheres=obstacle_spheres(cfg), allow_start_contact=True)
            robot.render(d / f"obstacle_{key}_mujoco_{tag}.png")


def _figures(
    d: Path, sing: list[Result], pairs: list[tuple[Result, Result, dict[str, Any], dict[str, Any]]]
) -> None:
    """The thesis experiments' figures (:func:`~baxter_redundancy.experiments.figures.experiment_figures`)."""
    from baxter_redundancy.experiments.figures import ObstaclePair, experiment_figures

    obstacle = []
    for plain, ctl, cfg, _ in pairs:
        key = ctl.name.removeprefix("obstacle_").split("_k1_")[0]
        obstacle.append(
            ObstaclePair(
                prefix=f"obstacle_{key}",
                title=f"Obstacle avoidance ({key})",
                arm=baxter.arm(cfg["run"]["arm"], tool=cfg["run"]["tool"]),
                plain=plain,
                ctl=ctl,
                obstacle=cfg["obstacle"],
                distance="minimum link-sphere distance",
                joints=True,
                layout="row" if key.endswith("y") else "column",
            )
        )
    experiment_figures(
        d,
        sing,
        "Singularity avoidance: left arm along Y of the base (body) frame, (3.3)+(3.5)",
        "Singularity avoidance: desired vs actual tool path",
        obstacle,
    )
