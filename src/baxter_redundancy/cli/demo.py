"""``baxter-redundancy demo`` and ``baxter-redundancy track``: closed-loop runs on the simulated Baxter."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from baxter_redundancy.cli._app import app, fail
from baxter_redundancy.cli.ros import BACKEND_HELP, ROBOT_STOPPED, backend_options

DEMO_OUT = Path("runs/demo")
TRACK_OUT = Path("runs/track")
MISSED = 3  # exit status of `track` when the run completed (and was written) but missed its tolerance


def _mark(e: dict[str, Any]) -> str:
    """``ok``, or ``FAILED (reason)`` for a run that left its tracking tolerance."""
    return "ok" if e.get("ok", True) else f"FAILED ({e.get('reason')})"


def _table(entries: list[dict[str, Any]], title: str) -> Any:
    from rich.table import Table

    t = Table(title=title)
    t.add_column("run", no_wrap=True)
    for col in ("k1", "min w", "path err (mm)", "obstacle (mm)"):
        t.add_column(col, justify="right")
    t.add_column("ok")
    t.add_column("events")
    for e in entries:
        d = e["min_obstacle_distance_m"]
        # entering velocity mode is routine; show what the robot did on its own
        ev = ", ".join(f"{k} {v}" for k, v in sorted(e["events"].items()) if k != "velocity_mode") or "-"
        t.add_row(
            e["name"],
            f"{e['k1']:g}",
            f"{e['min_w']:.4f}",
            f"{e['max_path_error_m'] * 1e3:.3f}",
            "-" if d is None else f"{d * 1e3:+.1f}",
            _mark(e),
            ev,
        )
    return t


# ---- the demo's summary table: 80 columns, events summarised, baselines labelled -------------------
EVENT_WORDS = {  # short words for the events a run reports (the full list is in summary.json)
    "task_infeasible": "infeasible",
    "tracking_lost": "lost",
    "limit_clip": "clip",
    "stale_state": "stale",
    "robot_stopped": "stopped",
}
QUIET_EVENTS = {"velocity_mode", "task_feasible", "tracking_recovered", "contact_end"}  # routine / the ends
EVENTS_WIDTH = 13


def summarise_events(events: dict[str, int], width: int = EVENTS_WIDTH) -> str:
    """``"infeasible 11"``: the most frequent event the robot or controller reported, within ``width``.

    Routine events (entering velocity mode) and the ends of episodes (``task_feasible``,
    ``tracking_recovered``, ``contact_end``) are left out; more kinds add ``+k``; ``-`` for none.
    """
    kinds = sorted(
        ((n, EVENT_WORDS.get(k, k)) for k, n in events.items() if k not in QUIET_EVENTS), reverse=True
    )
    if not kinds:
        return "-"
    n, word = kinds[0]
    text = f"{word} {n}" + (f" +{len(kinds) - 1}" if len(kinds) > 1 else "")
    if len(text) > width:
        total = sum(k for k, _ in kinds)
        text = f"{total} events"
    return text


def _mm(x: float | None, signed: bool = False) -> str:
    if x is None:
        return "-"
    v = x * 1e3
    return f"{v:+.1f}" if signed else (f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}")


def demo_table(entries: list[dict[str, Any]], title: str) -> Any:
    """The demo's summary: one row per run, fits an 80-column terminal without wrapping or ellipses.

    Columns: run, min w, err (the largest path error, mm), gap (the smallest clearance, mm; < 0 is
    a penetration), outcome (``ok``, ``baseline: collides``, ``FAILED: misses``, ...:
    :func:`~baxter_redundancy.experiments.demo.outcome`) and the events summarised.
    """
    from rich import box
    from rich.table import Table

    from baxter_redundancy.experiments.demo import outcome

    t = Table(
        title=title,
        box=box.SIMPLE_HEAD,  # its column divider is one space: no padding, no edges, 80 columns hold a row
        padding=0,
        show_edge=False,
        caption="err: max path error, gap: min clearance (mm; < 0: a penetration)",
    )
    t.add_column("run", no_wrap=True)
    for col in ("min w", "err", "gap"):
        t.add_column(col, justify="right", no_wrap=True)
    t.add_column("outcome", no_wrap=True)
    t.add_column("events", no_wrap=True)
    for e in entries:
        t.add_row(
            e["name"],
            f"{e['min_w']:.4f}",
            _mm(e["max_path_error_m"]),
            _mm(e["min_obstacle_distance_m"], signed=True),
            outcome(e),
            summarise_events(e["events"]),
        )
    return t


def demo_selection(all_runs: bool, groups: list[str] | None) -> tuple[bool, bool, list[str] | None]:
    """``(thesis_runs, reactive_runs, scenes)`` of ``demo --all`` / ``--group NAME ...``.

    Groups: ``thesis`` (the default), ``reactive`` (every reactive scene), or a reactive scene's name
    (``cluttered``, ``moving``, ``crossing``, ...). Raises ConfigError on an unknown group.
    """
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.reactive import scene_names

    if all_runs:
        return True, True, None
    if not groups:
        return True, False, None
    known = ["thesis", "reactive", *scene_names()]
    for g in groups:
        if g not in known:
            raise ConfigError(f"--group {g!r} is unknown; expected one of {', '.join(known)}")
    scenes = None if "reactive" in groups else [g for g in groups if g in scene_names()]
    return "thesis" in groups, "reactive" in groups or bool(scenes), scenes


def show_figures(paths: list[Path], show: bool, con: Any) -> None:
    """List the figures; with ``show`` and a display, open them in matplotlib windows."""
    for p in paths:
        con.print(f"  figure: {p}")
    if not show or not paths:
        return
    import os

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or os.name == "nt"):
        con.print("(no display: open the PNG files above; --no-show silences this)")
        return
    try:
        import matplotlib.pyplot as plt

        for p in paths:
            fig = plt.figure(p.stem)
            ax = fig.add_axes((0, 0, 1, 1))
            ax.imshow(plt.imread(p))
            ax.set_axis_off()
        plt.show()
    except Exception as exc:  # a missing GUI toolkit must not turn a finished run into a failure
        con.print(f"(could not open a window: {exc}; open the PNG files above)")


# The backend options, shared by `demo` and `track`.
BackendOpt = Annotated[str, typer.Option("--backend", help=BACKEND_HELP)]
VideoOpt = Annotated[
    bool, typer.Option("--video", help="write <run>/video.mp4 per run (--backend mujoco, off-screen)")
]
ViewerOpt = Annotated[
    bool, typer.Option("--viewer", help="MuJoCo's live viewer (--backend mujoco, needs a display)")
]
MasterOpt = Annotated[
    str | None, typer.Option("--ros-master-uri", help="ROS master of --backend ros [$ROS_MASTER_URI]")
]
DryRunOpt = Annotated[
    bool, typer.Option("--dry-run", help="--backend ros: print what would be sent, send nothing")
]
EnableOpt = Annotated[bool, typer.Option("--enable", help="--backend ros: enable the robot if it is not")]
MoveToStartOpt = Annotated[
    bool, typer.Option("--move-to-start", help="--backend ros: drive the arm to the start posture first")
]
StaleAfterOpt = Annotated[
    float | None,
    typer.Option(
        "--stale-after",
        help="--backend ros: stop the run when the joint state is older than this (s; default 0.1, "
        "ten periods of Baxter's 100 Hz state)",
    ),
]


def check_backend(backend: str, video: bool, viewer: bool) -> None:
    """Refuse an unknown --backend, and --video/--viewer without mujoco or its rendering, before any work."""
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.backends import BACKENDS

    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r} is unknown; expected one of {', '.join(BACKENDS)}")
    if (video or viewer) and backend != "mujoco":
        raise ConfigError("--video and --viewer need --backend mujoco")
    if backend == "mujoco":  # a MUJOCO_GL that `import mujoco` refuses: a traceback at the first import
        from baxter_redundancy.mujoco.render import check_gl_variable

        check_gl_variable()
    if video:
        from baxter_redundancy.mujoco.render import check_gl

        check_gl()
    if viewer:  # a stale DISPLAY: GLFW would end the process from C, leaving MUJOCO_LOG.TXT behind
        from baxter_redundancy.mujoco.viewer import viewer_problem

        problem = viewer_problem()
        if problem is not None:
            raise ConfigError(problem)


def check_pose(cfg: dict[str, Any], pose: str | None, source: str = "options") -> None:
    """Refuse a ``--pose`` that is not one of the configured arm's named poses.

    The config maps Baxter's default start (``thesis_start``) onto another arm's own default, so a
    ``--pose thesis_start`` given for such an arm would otherwise run from a start it did not ask for.

    Raises:
        ConfigError: naming the arm and its named poses.
    """
    from baxter_redundancy.errors import ConfigError
    from baxter_redundancy.experiments.config import config_arm, is_baxter

    if pose is None or is_baxter(cfg):  # Baxter's poses are checked by the config itself
        return
    arm = config_arm(cfg)
    if pose not in arm.poses:
        known = ", ".join(arm.poses) or "none (give [run].q0_deg in a config file)"
        raise ConfigError(f"{source}: --pose: unknown pose {pose!r} for {arm.robot}; known poses: {known}")


@contextmanager
def _progress() -> Iterator[Any]:
    """The runs' progress bar, shown while the block runs and left on screen when it succeeds.

    On an error (or Ctrl-C) the bar is taken away before the error is printed, so that the error
    is the one line the command leaves (exit-status rules: ``error: ...`` on stderr and nothing else).
    """
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        transient=False,
    )
    con, done = bar.console, False
    bar.start()
    try:
        yield bar
        done = True
    finally:
        quiet = con.quiet
        if not done:
            bar.live.transient = True  # a terminal: the bar is erased when it stops
            con.quiet = quiet or not con.is_terminal  # captured output: no last frame printed
        try:
            bar.stop()
        finally:
            con.quiet = quiet


@app.command()
def demo(
    out: Annotated[
        Path, typer.Option("--out", help="run folder to write (an earlier run folder there is replaced)")
    ] = DEMO_OUT,
    quick: Annotated[
        bool, typer.Option("--quick", help="fewer k1 values for the singularity experiment")
    ] = False,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="write the PNG figures")] = True,
    show: Annotated[
        bool, typer.Option("--show/--no-show", help="open the figures in windows when a display is available")
    ] = True,
    backend: BackendOpt = "kinematic",
    video: VideoOpt = False,
    viewer: ViewerOpt = False,
    ros_master_uri: MasterOpt = None,
    dry_run: DryRunOpt = False,
    enable: EnableOpt = False,
    move_to_start: MoveToStartOpt = False,
    stale_after: StaleAfterOpt = None,
    report: Annotated[
        bool, typer.Option("--report", help="also write report/index.html, the interactive page of the runs")
    ] = False,
    all_runs: Annotated[
        bool, typer.Option("--all", help="also the reactive-avoidance suite (--workers N: in N processes)")
    ] = False,
    group: Annotated[
        list[str] | None,
        typer.Option(
            "--group", help="run only these groups: thesis, reactive, or a reactive scene (repeatable)"
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            "--workers",
            min=1,
            help="processes for the reactive suite [default: 1; the pool was slower on 2 cores]",
        ),
    ] = None,
    robot: Annotated[
        str,
        typer.Option(
            "--robot",
            help="the thesis experiments re-posed for another built-in arm (panda, iiwa14, xarm7, "
            "sawyer): a line toward a singularity, a ball beside the elbow; kinematic backend",
        ),
    ] = "baxter",
) -> None:
    """Run the thesis experiments (singularity and obstacle avoidance) on the simulated Baxter (or --backend).

    With --robot NAME, the same two experiments re-posed for that arm (found by computation from its
    geometry: the line along which w falls most, a ball where the uncontrolled elbow passes).

    Exits 0 when every run met its expectation: a baseline's collision or miss is its expected
    outcome (labelled "baseline: ..."); 3 when any other run collided or missed its tracking
    tolerance (labelled FAILED: the folder is written); 2 on bad input or an unusable --out;
    4 when the robot stopped the run (--backend ros).
    """
    from rich.console import Console

    from baxter_redundancy._io import check_output_place
    from baxter_redundancy.errors import BaxterRedundancyError
    from baxter_redundancy.experiments import demo as _demo
    from baxter_redundancy.ros.baxter import RobotStoppedError

    con = Console()
    if robot != "baxter":
        _arm_demo(
            robot, out, quick, figures, show, con, backend, video, viewer, report, all_runs, group, workers
        )
        return
    try:
        thesis_runs, reactive_runs, scenes = demo_selection(all_runs, group)
        names = _demo.planned_runs(quick, reactive_runs and backend != "ros", scenes, thesis_runs)
        check_backend(backend, video, viewer)
        bk, printer = backend_options(
            backend, ros_master_uri, dry_run, enable, move_to_start, viewer, stale_after
        )
        check_output_place(out, "demo")  # before any work
    except BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    try:
        with _progress() as bar:
            total = bar.add_task("runs", total=len(names))
            entries = _demo.run_demo(
                out,
                quick=quick,
                progress=_demo_progress(bar, total),
                figures=figures,
                backend=backend,
                backend_options=bk,
                video=video,
                report=report,
                reactive_runs=reactive_runs,
                scenes=scenes,
                workers=workers,
                thesis_runs=thesis_runs,
            )
            bar.update(total, completed=len(names), description="done")
    except RobotStoppedError as exc:  # printed once the bar is gone: the one line left
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(code=ROBOT_STOPPED) from exc
    except BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    except OSError as exc:
        raise fail(f"cannot write {out}: {exc.strerror or exc}") from exc
    if printer is not None:
        printer.finish()
    robot = (
        "simulated Baxter"
        if backend == "kinematic"
        else f"{backend} backend" + (" (dry run)" if dry_run else "")
    )
    con.print(demo_table(entries, f"baxter-redundancy demo: {robot}, left arm, hand frame"))
    con.print(
        f"run folder: {out.resolve()} (summary.json, <run>/timeseries.csv{', figures/' if figures else ''})"
    )
    if report:
        con.print(f"  report: {(out / 'report' / 'index.html').resolve()} (open it in a browser)")
    if figures:
        show_figures(sorted((out / "figures").glob("*.png")), show, con)
    if not reactive_runs:
        con.print("(the reactive-avoidance suite: demo --all, or --group reactive)")
    _demo_exit(entries)


def _arm_demo(
    robot: str,
    out: Path,
    quick: bool,
    figures: bool,
    show: bool,
    con: Any,
    backend: str,
    *others: Any,
) -> None:
    """``demo --robot NAME``: the two experiments re-posed for another built-in arm (kinematic backend)."""
    from baxter_redundancy._io import check_output_place
    from baxter_redundancy.errors import BaxterRedundancyError
    from baxter_redundancy.experiments import arm_demo

    if robot not in arm_demo.ROBOTS:
        raise fail(f"--robot {robot!r} is unknown; expected baxter or one of {', '.join(arm_demo.ROBOTS)}")
    video, viewer, report, all_runs, group, workers = others
    if backend != "kinematic" or video or viewer or report or all_runs or group or workers is not None:
        raise fail(
            "demo --robot runs on the kinematic backend, without --video, --viewer, --report, --all, "
            "--group or --workers (those are Baxter's demo)"
        )
    try:
        names = arm_demo.planned_runs(robot, quick)
        check_output_place(out, "demo")  # before any work
    except BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    try:
        with _progress() as bar:
            total = bar.add_task("runs", total=len(names))
            entries = arm_demo.run_arm_demo(
                robot, out, quick=quick, progress=_demo_progress(bar, total), figures=figures
            )
            bar.update(total, completed=len(names), description="done")
    except BaxterRedundancyError as exc:  # printed once the bar is gone: the one line left
        raise fail(str(exc)) from exc
    except OSError as exc:
        raise fail(f"cannot write {out}: {exc.strerror or exc}") from exc
    con.print(demo_table(entries, f"baxter-redundancy demo: simulated {robot}"))
    con.print(
        f"run folder: {out.resolve()} (summary.json, <run>/timeseries.csv{', figures/' if figures else ''})"
    )
    if figures:
        show_figures(sorted((out / "figures").glob("*.png")), show, con)
    _demo_exit(entries)


def _demo_progress(bar: Any, task: Any) -> Any:
    """The demo's progress callback: the bar counts finished runs (also those finishing in the workers)."""
    import threading

    done: set[str] = set()
    lock = threading.Lock()

    def progress(name: str, k: int, n: int) -> None:
        with lock:
            if k >= n:
                done.add(name)
            bar.update(task, completed=len(done), description=name)

    return progress


def _demo_exit(entries: list[dict[str, Any]]) -> None:
    """Exit 3, with one line per run on stderr, when a run that is not a baseline FAILED."""
    from baxter_redundancy.experiments.demo import outcome

    failed = [(e, outcome(e)) for e in entries if outcome(e).startswith("FAILED")]
    for e, what in failed:
        reason = f" ({e.get('reason')})" if e.get("reason") else ""
        typer.secho(f"{e['name']}: {what}{reason}", err=True)
    if failed:
        raise typer.Exit(code=MISSED)


@app.command()
def track(
    config: Annotated[
        Path | None, typer.Option("--config", "-c", help="TOML experiment file (options below override it)")
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="run folder to write (an earlier run folder there is replaced)")
    ] = TRACK_OUT,
    name: Annotated[str | None, typer.Option(help="run name")] = None,
    robot: Annotated[
        str | None, typer.Option("--robot", help="baxter, panda, iiwa14, xarm7, sawyer ([robot].name)")
    ] = None,
    tool: Annotated[str | None, typer.Option("--tool", help="a tool frame of --robot ([robot].tool)")] = None,
    urdf: Annotated[str | None, typer.Option("--urdf", help="any other arm: its URDF ([robot].urdf)")] = None,
    base: Annotated[str | None, typer.Option("--base", help="--urdf: the chain's base link")] = None,
    tip: Annotated[str | None, typer.Option("--tip", help="--urdf: the chain's tip link")] = None,
    arm: Annotated[str | None, typer.Option(help="baxter: left or right")] = None,
    pose: Annotated[str | None, typer.Option(help="start pose: thesis_start, neutral, zeros")] = None,
    axis: Annotated[str | None, typer.Option(help="line axis: x, y, z, -x, ...")] = None,
    frame: Annotated[
        str | None, typer.Option(help="frame of the axis: body ({B}, the URDF base) or base ({0})")
    ] = None,
    speed: Annotated[float | None, typer.Option(help="tool speed (m/s)")] = None,
    duration: Annotated[float | None, typer.Option(help="duration (s)")] = None,
    k1: Annotated[float | None, typer.Option(help="null-space gain k1 of (3.3)")] = None,
    objective: Annotated[str | None, typer.Option(help="manipulability, posture, joint_limits, none")] = None,
    method: Annotated[str | None, typer.Option(help="pinv or dls")] = None,
    task: Annotated[str | None, typer.Option(help="pose (m = 6) or position (m = 3)")] = None,
    dt: Annotated[float | None, typer.Option(help="control period (s)")] = None,
    record_every: Annotated[
        int | None,
        typer.Option(
            "--record-every",
            help="record every N-th control step (default: at most 100000 samples per run)",
        ),
    ] = None,
    position_tolerance: Annotated[
        float | None,
        typer.Option("--position-tolerance", help="tool position error (m) that counts as lost [0.01]"),
    ] = None,
    orientation_tolerance: Annotated[
        float | None,
        typer.Option(
            "--orientation-tolerance", help="tool orientation error (rad) that counts as lost [0.05]"
        ),
    ] = None,
    figures: Annotated[bool, typer.Option("--figures/--no-figures", help="write the PNG figures")] = True,
    backend: BackendOpt = "kinematic",
    video: VideoOpt = False,
    viewer: ViewerOpt = False,
    ros_master_uri: MasterOpt = None,
    dry_run: DryRunOpt = False,
    enable: EnableOpt = False,
    move_to_start: MoveToStartOpt = False,
    stale_after: StaleAfterOpt = None,
) -> None:
    """One closed-loop run from options or from a TOML experiment file.

    Exits 0 when the run stayed within its tracking tolerances, 3 when it completed and was
    written but missed them (the reason is printed), 2 on bad input or an unusable --out,
    4 when the robot stopped the run (--backend ros: stale joint state, disabled, e-stop).
    """
    from rich.console import Console

    from baxter_redundancy.errors import BaxterRedundancyError
    from baxter_redundancy.experiments.config import arm_key, is_baxter, load_toml, merged, validate
    from baxter_redundancy.experiments.runner import RunFolder, run_experiment, write_results
    from baxter_redundancy.ros.baxter import RobotStoppedError

    try:
        data: dict[str, Any] = load_toml(config) if config is not None else {}
        overrides: dict[str, dict[str, Any]] = {"run": {}, "trajectory": {}, "controller": {}}
        if any(v is not None for v in (robot, tool, urdf, base, tip)):
            overrides["robot"] = {}
        for table, key, value in (
            ("robot", "name", robot),
            ("robot", "tool", tool),
            ("robot", "urdf", urdf),
            ("robot", "base", base),
            ("robot", "tip", tip),
            ("run", "name", name),
            ("run", "arm", arm),
            ("run", "q0", pose),
            ("run", "dt", dt),
            ("run", "record_every", record_every),
            ("run", "position_tolerance_m", position_tolerance),
            ("run", "orientation_tolerance_rad", orientation_tolerance),
            ("trajectory", "axis", axis),
            ("trajectory", "frame", frame),
            ("trajectory", "speed", speed),
            ("trajectory", "duration", duration),
            ("controller", "k1", k1),
            ("controller", "objective", objective),
            ("controller", "method", method),
            ("controller", "task", task),
        ):
            if value is not None:
                overrides[table][key] = value
        given = merged(data, **overrides)
        if pose is not None:  # --pose overrides the file's start, also one given (or made) as q0_deg
            given["run"].pop("q0_deg", None)
        cfg = validate(given, str(config) if config else "options")
        check_pose(cfg, pose, str(config) if config else "options")
        if not is_baxter(cfg) and backend == "ros":  # before any work
            raise BaxterRedundancyError(
                f"--backend ros runs Baxter only; {arm_key(cfg)} runs on --backend kinematic or mujoco"
            )
        check_backend(backend, video, viewer)
        bk, printer = backend_options(
            backend, ros_master_uri, dry_run, enable, move_to_start, viewer, stale_after
        )
        con = Console()
        out_folder = RunFolder(out, kind="track")  # checks the output place before any work
        with _progress() as bar:
            t = bar.add_task(cfg["run"]["name"], total=1)
            with out_folder as folder:
                run_dir = folder.tmp / cfg["run"]["name"]
                if video:
                    run_dir.mkdir(parents=True, exist_ok=True)
                runs = run_experiment(
                    cfg,
                    progress=lambda k, n: bar.update(t, total=n, completed=k),
                    stream_to=run_dir,  # a two-arm run: its arms' folders beside it, <name>_<arm>
                    backend=backend,
                    backend_options={**(bk or {}), "video": run_dir / "video.mp4" if video else None},
                )
                entries = write_results(folder.tmp, runs, {"config": cfg})
                if figures:
                    for res in runs:
                        sub = "figures" if len(runs) == 1 else f"figures/{res.name}"
                        _track_figures(folder.tmp / sub, res)
        if printer is not None:
            printer.finish()
    except RobotStoppedError as exc:
        typer.secho(f"error: {exc}", err=True, fg="red")
        raise typer.Exit(code=ROBOT_STOPPED) from exc
    except BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    except OSError as exc:
        raise fail(f"cannot write {out}: {exc.strerror or exc}") from exc
    con.print(_table(entries, "baxter-redundancy track"))
    con.print(f"run folder: {out.resolve()}")
    for res in runs:
        note = plan_note(res.meta.get("plan"))
        if note is not None:
            typer.secho(note + (f" [{res.name}]" if len(runs) > 1 else ""), err=True)
    for res in runs:
        if res.ok:
            continue
        losses = [e for e in res.events if e.kind == "tracking_lost"]
        lost = losses[-1] if losses else None  # the latest loss: the one that decided the reason
        typer.secho(
            f"missed tolerance: tracking lost at t = {res.stats['t_tracking_lost_s']:g} s"
            + (f", {len(losses)} times" if len(losses) > 1 else "")
            + f" ({res.reason})"
            + (f": at t = {lost.t:g} s, {lost.detail}" if lost is not None else "")
            + (f" [{res.name}]" if len(runs) > 1 else ""),
            err=True,
        )
    if not all(res.ok for res in runs):
        raise typer.Exit(code=MISSED)


def plan_note(plan: dict[str, Any] | None) -> str | None:
    """The line ``track`` prints for a run whose plan (its ``meta["plan"]``) is tracked at a damper gain
    other than ``[controller].xi`` (``planning.tracking_gain``), needs more than it is tracked with
    (``planning.Plan.approach_gain``), or misses the planner's stride check of the dampers' approach bound
    (``planning.Plan.within_dampers``); None otherwise. The two checks differ (the stride check: the
    nearest shape between the plan's strides; the gain: every pair, every step), so either may trip
    alone: the note says which, and what the run does."""
    if not plan:
        return None
    within = bool(plan.get("within_dampers", True))
    miss = f"{1e3 * float(plan.get('damper_shortfall_m', 0.0)):.1f} mm in a stride"
    xi = plan.get("tracking_xi_m_s")
    if xi is None:  # a plan with no damper gain (or a record from before the gain)
        if within:
            return None
        return f"note: the plan brings an obstacle nearer faster than the QP's dampers allow (by {miss}): the tracker may lag it"
    xi, need, base = float(xi), plan.get("approach_gain_m_s"), plan.get("damper_gain_m_s")
    by = "" if within else f" (by {miss})"
    if need is None:  # approach_gain inf
        return (
            f"note: the plan comes nearer a shape inside the dampers' stopping distance d_s{by}, which no damper "
            f"gain lets the tracker follow: tracked at xi = {xi:.3g} m/s, the tracker may lag it"
        )
    need = float(need)
    if need > xi:
        return (
            f"note: the plan brings a shape nearer faster than the dampers allow{by}: tracked at xi = {xi:.3g} m/s, "
            f"less than the {need:.3g} m/s it needs: the tracker may lag it"
        )
    if base is not None and xi > float(base):
        return (
            f"note: the plan brings a shape nearer faster than the dampers at [controller].xi = {float(base):.3g} "
            f"m/s allow{by}: tracked with the dampers at xi = {xi:.3g} m/s (it needs {need:.3g})"
        )
    if within:
        return None
    return (
        f"note: the planner's stride check finds the plan nearer the nearest shape faster than the dampers allow "
        f"(by {miss}), but every pair keeps to their bound step by step (it needs {need:.3g} m/s): tracked at "
        f"xi = {xi:.3g} m/s"
    )


def _track_figures(d: Path, res: Any) -> None:
    from baxter_redundancy.plots.control import (
        figure_joints,
        figure_manipulability,
        figure_obstacle_distance,
        figure_path,
    )
    from baxter_redundancy.plots.save import save_pngs

    jobs = [
        ("w.png", lambda: figure_manipulability([res]), 110, 1.0),
        ("path.png", lambda: figure_path([res]), 110, 1.2),
        ("joints.png", lambda: figure_joints(res), 110, 1.0),
    ]
    if res.obstacle_distance is not None:
        jobs.append(("obstacle_distance.png", lambda: figure_obstacle_distance([res]), 110, 1.0))
    save_pngs(d, jobs)
