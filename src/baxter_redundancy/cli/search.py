"""``baxter-redundancy search``: the global manipulability search (thesis ch. II section 2)."""

from __future__ import annotations

import re

import typer

from baxter_redundancy.cli._app import app, fail
from baxter_redundancy.cli._robot import resolve_arm, robot_option, title, tool_option, urdf_options

_URDF, _BASE, _TIP = urdf_options()


# The smallest --certify-tol taken: certify's bounds carry rounding margins near 1e-14 relative, so
# 1e-12 is the tightest interval that the branch and bound can close without splitting to its cap.
CERTIFY_TOL_MIN = 1e-12


def _parse_offsets(text: str | None) -> list[float] | None:
    if text is None:
        return None
    parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise fail(
            f"--offsets must be numbers of degrees separated by commas or spaces, got {text!r}"
        ) from None


_OPTION = {"step": "--step", "chunk_size": "--chunk-size", "top_k": "--top"}


def max_workers() -> int:
    """The most --workers of a local cluster: 8 x the CPU count.

    --workers starts that many worker processes on this machine (each a Python with numba and
    Dask loaded, ~150 MB), each running one CPU-bound kernel thread: beyond the CPU count they only
    share the cores, so 8x leaves room for oversubscription while refusing a typo (100000) that
    would exhaust memory and the process table. Larger clusters: --scheduler.
    """
    import os

    return 8 * (os.cpu_count() or 1)


CORES_SHOWN = (8, 64, 512)  # the dry run's estimate on that many cores (at the rate measured a core here)
_HUGE_CHUNK = 1 << 62  # a chunk size that makes one chunk a prefix block: the grid without the chunk cap


def min_chunk_size(spec: object) -> int:
    """The smallest chunk size with which ``spec``'s grid fits in :data:`~baxter_redundancy.analysis.search.MAX_CHUNKS`.

    The chunk count of a grid falls as the chunk size grows (each offset's prefixes are cut into
    ``chunk_size // L`` per chunk), so a bisection finds the exact figure, not an estimate.
    """
    import dataclasses

    from baxter_redundancy.analysis.search import MAX_CHUNKS

    lo, hi = 1, _HUGE_CHUNK
    while lo < hi:
        mid = (lo + hi) // 2
        if dataclasses.replace(spec, chunk_size=mid).n_chunks <= MAX_CHUNKS:  # type: ignore[type-var]
            hi = mid
        else:
            lo = mid + 1
    return lo


def human_seconds(s: float) -> str:
    """A duration in the unit that reads best: ``12.3 s``, ``4.5 min``, ``6.7 h``, ``8.9 days``, ``1.2 years``."""
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.3g} s"


def probe_scheduler(address: str) -> None:
    """Refuse, before anything is created, a Dask scheduler address that is malformed or does not accept
    a connection (a TCP connect to its host and port, 5 s at most).

    Accepted schemes: ``tcp``, ``tls``, ``ws``, ``wss`` (``inproc://`` is within one process, which a
    command line cannot share; it made Dask raise ValueError).

    Raises:
        typer.Exit: (status 2) after a one-line message saying it cannot connect.
    """
    import socket
    from urllib.parse import urlparse

    try:
        u = urlparse(address)
        host, port = u.hostname, u.port
    except ValueError as exc:
        raise fail(f"--scheduler {address!r} is not an address like tcp://HOST:PORT ({exc})") from None
    if u.scheme not in ("tcp", "tls", "ws", "wss") or not host or port is None or not 1 <= port <= 65535:
        raise fail(
            f"--scheduler {address!r} is not an address like tcp://HOST:PORT (tcp, tls, ws or wss; a host; a "
            "port 1-65535)"
        )
    try:
        with socket.create_connection((host, port), timeout=5.0):
            pass
    except OSError as exc:
        raise fail(
            f"cannot connect to the Dask scheduler at {address} ({exc.strerror or exc}): start it "
            "(`dask scheduler`) or check the address; nothing was written"
        ) from None


@app.command(context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def search(
    ctx: typer.Context,
    step: float = typer.Option(20.0, "--step", help="grid step (degrees), > 0"),
    offsets: str = typer.Option(
        None,
        "--offsets",
        help="grid offsets (degrees, each in [0, step)): --offsets 0 2.5 5, or '0,10'; default 8 offsets 0, step/8, ...",
    ),
    brute_force: bool = typer.Option(
        False, "--brute-force", help="enumerate all 7 joints (default: joints 2-6)"
    ),
    top: int = typer.Option(10, "--top", help="how many best and worst configurations to keep"),
    refine: bool = typer.Option(
        True, "--refine/--no-refine", help="refine the extremes with a bounded optimiser"
    ),
    scheduler: str = typer.Option(None, "--scheduler", help="Dask scheduler address, tcp://HOST:PORT"),
    workers: int = typer.Option(
        None, "--workers", help="run on a local Dask cluster with N worker processes (1 to 8 x CPU count)"
    ),
    out: str = typer.Option("search-out", "--out", help="output folder (search.json, figures, checkpoints)"),
    dry_run: bool = typer.Option(
        False, "--dry-run", help="print the number of configurations and the estimated time"
    ),
    robot: str = robot_option(),
    arm: str = typer.Option("left", "--arm", help="baxter: left or right"),
    tool: str = tool_option(),
    urdf: str = _URDF,
    base: str = _BASE,
    tip: str = _TIP,
    chunk_size: int = typer.Option(
        1 << 22, "--chunk-size", help="configurations per chunk (checkpoint unit)"
    ),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="write the figures"),
    certify: bool = typer.Option(
        False, "--certify", help="also certify the global max w by branch and bound (into search.json)"
    ),
    certify_tol: float = typer.Option(
        1e-6, "--certify-tol", help="relative tolerance of --certify, >= 1e-12"
    ),
) -> None:
    """Find an arm's best and worst manipulability on a joint grid, exactly (resumable).

    Any 7-joint arm: ``--robot NAME`` (Baxter by default, ``--arm left|right``) or ``--urdf FILE
    --base LINK --tip LINK``.
    """
    import contextlib
    import math
    import time
    from pathlib import Path

    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    import baxter_redundancy as br
    from baxter_redundancy.analysis import search as S

    con = Console()
    t_start = time.perf_counter()
    # `--offsets 0 2.5 5` (the values after the first arrive as extra arguments).
    extra = list(ctx.args)
    if extra and offsets is None:
        raise fail(f"unexpected arguments {' '.join(extra)!r}")
    if extra:
        offsets = " ".join([offsets, *extra])
    offs = _parse_offsets(offsets)
    from baxter_redundancy.analysis.search import MAX_TOP_K

    if not 1 <= top <= MAX_TOP_K:
        raise fail(
            f"--top must be between 1 and {MAX_TOP_K:,} (best and worst configurations kept), got {top}"
        )
    if chunk_size < 1:
        raise fail(f"--chunk-size must be >= 1, got {chunk_size}")
    if certify and not (math.isfinite(certify_tol) and certify_tol > 0):
        raise fail(f"--certify-tol must be a positive number, got {certify_tol!r}")
    if certify and certify_tol < CERTIFY_TOL_MIN:
        raise fail(
            f"--certify-tol {certify_tol:g} is below {CERTIFY_TOL_MIN:g}: the bound's rounding margins "
            "are about 1e-14 relative, so a tighter interval cannot be proved in floating point"
        )
    if not (math.isfinite(step) and step > 0):
        raise fail(f"--step must be a positive finite number of degrees, got {step!r}")
    too_many: int | None = None  # the chunks of the given --chunk-size, when above the maximum
    try:
        a = resolve_arm(robot, arm, tool, urdf, base, tip)
        grid = {"brute_force": brute_force, "top_k": top}
        try:
            spec = S.make_grid(a, step, offs, chunk_size=chunk_size, **grid)
        except br.ConfigError:
            # the grid without the chunk cap: when it is valid, the chunk size was the one problem
            import dataclasses

            big = S.make_grid(a, step, offs, chunk_size=_HUGE_CHUNK, **grid)
            too_many = dataclasses.replace(big, chunk_size=chunk_size).n_chunks
            need = min_chunk_size(big)
            if not dry_run:
                raise br.ConfigError(
                    f"--chunk-size {chunk_size:,}: the grid of {big.evaluations:.3g} w evaluations would be "
                    f"{too_many:,} chunks, above the maximum {S.MAX_CHUNKS:,} (one checkpoint file a chunk); "
                    f"use --chunk-size {need} or more (--dry-run estimates the time)"
                ) from None
            spec = dataclasses.replace(big, chunk_size=need)
        if scheduler is not None and workers is not None:
            raise br.ConfigError("give either --scheduler or --workers, not both")
        if workers is not None and not 1 <= workers <= max_workers():
            raise br.ConfigError(
                f"--workers must be between 1 and {max_workers()} (8 x this machine's CPU count: the "
                f"workers are local processes; use --scheduler for a larger cluster), got {workers}"
            )
        if scheduler is not None and "://" not in scheduler:
            raise br.ConfigError(f"--scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}")
    except br.BaxterRedundancyError as exc:
        # name the command-line option of make_grid's argument
        msg = re.sub(r"^(step|chunk_size|top_k)\b", lambda m: _OPTION[m.group(1)], str(exc))
        raise fail(msg) from exc

    if scheduler is not None and not dry_run:  # before any work: an unreachable one creates nothing
        probe_scheduler(scheduler)
    mode = (
        "brute force (all 7 joints)"
        if brute_force
        else "reduced (joints 2-6; w does not depend on joints 1 and 7)"
    )
    if a.robot != "baxter":  # Baxter's output stays as it was
        con.print(f"arm: {title(a)} ({a.tool}); {S.reduction_reason(a)}")
    thesis = (  # the thesis's estimate is of Baxter's grid: quoted for Baxter only
        f" (the thesis estimated {S.THESIS_CASES:,} = {len(spec.offsets)} offsets x the offset-0 grid of "
        f"{spec.cases_offset0_estimate // len(spec.offsets):,})"
        if a.robot == "baxter"
        else ""
    )
    con.print(
        f"grid: step {step:g} deg, offsets {[round(math.degrees(o), 6) for o in spec.offsets]} deg, {mode}\n"
        f"configurations: {spec.cases:,} exact{thesis}; "
        f"w evaluations: {spec.evaluations:,} in {spec.n_chunks:,} chunks"
    )
    if dry_run:
        import numba

        est = S.estimate(spec)
        threads = numba.get_num_threads()
        per_core = est["rate"] / threads
        con.print(
            f"dry run: measured {est['rate'] / 1e6:.1f} M evaluations/s on {est['sample_evaluations']:,.0f} "
            f"evaluations (in-process, {threads} threads); estimated grid time here {est['seconds']:.2f} s "
            f"({human_seconds(est['seconds'])}; plus refinement, about 0.3 s)\n"
            f"on N cores at the {per_core / 1e6:.2f} M evaluations/s measured a core here: "
            + ", ".join(f"{n} cores {human_seconds(spec.evaluations / (per_core * n))}" for n in CORES_SHOWN)
        )
        if too_many is None:
            con.print(
                f"chunks: {spec.n_chunks:,} of --chunk-size {spec.chunk_size:,} (at most {S.MAX_CHUNKS:,} "
                "chunks are allowed): a real run can use this chunk size"
            )
        else:
            con.print(
                f"chunks: a real run needs --chunk-size {spec.chunk_size} or more ({spec.n_chunks:,} chunks); "
                f"--chunk-size {chunk_size:,} makes {too_many:,} chunks, above the maximum {S.MAX_CHUNKS:,}"
            )
        return

    from baxter_redundancy._io import (
        FolderLock,
        atomic_write_text,
        check_output_place,
        json_text,
        prepare_folder,
    )

    try:  # the output place is checked before any work
        out_dir = check_output_place(out, "search")
    except br.BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc

    paths: list[Path] = []
    with (
        contextlib.ExitStack() as held,
        Progress(
            TextColumn("[progress.description]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("chunks {task.fields[chunks]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=con,
            transient=False,
        ) as bar,
    ):
        task = bar.add_task("evaluating w", total=spec.evaluations, chunks="0/0")

        def progress(p: S.Progress) -> None:
            bar.update(task, completed=p.evaluations_done, chunks=f"{p.chunks_done}/{p.chunks_total}")

        try:
            out_dir = prepare_folder(out_dir, "search")
            held.enter_context(
                FolderLock(out_dir, "search")
            )  # held until search.json and figures are written
            res = S.run_search(
                a,
                spec,
                out_dir=out_dir,
                refine=refine,
                progress=progress,
                scheduler=scheduler,
                workers=workers,
            )
            payload = res.to_json()
            if a.robot != "baxter":  # what rebuilds the arm (report); Baxter's search.json stays as it was
                payload["arm_description"] = a.describe()
                del payload["thesis_cases_estimate"]  # the thesis's figure is of Baxter's grid
            cert = None
            if certify:
                from baxter_redundancy.analysis.certify import certify_max

                cert = certify_max(a, rel_tol=certify_tol)
                payload["certified_max"] = cert.to_json()
            atomic_write_text(out_dir / "search.json", json_text(payload, indent=1))
            if figures:
                from baxter_redundancy.plots.search import save_figures

                paths = save_figures(res, a, out_dir)
            else:  # an earlier run's figures would not be of this search.json: ours, removed
                for name in ("histogram.png", "joint_maps.png", "postures.png"):
                    with contextlib.suppress(FileNotFoundError):
                        (out_dir / name).unlink()
        except br.BaxterRedundancyError as exc:
            raise fail(str(exc)) from exc
        except KeyboardInterrupt:
            con.print(
                f"interrupted: finished chunks are kept in {out_dir / 'checkpoints'}; run the same command to resume"
            )
            raise typer.Exit(code=130) from None
        except OSError as exc:
            if scheduler is not None and "connect" in str(exc).lower():  # distributed's Client
                raise fail(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from exc
            raise fail(f"cannot write to {out_dir}: {exc.strerror or exc}") from exc

    def qd(q: object) -> str:
        import numpy as np

        return "[" + ", ".join(f"{x:+.2f}" for x in np.degrees(np.asarray(q))) + "] deg"

    con.print(
        f"\n[bold]Manipulability search[/bold] ({res.backend}; {res.chunks_resumed} of {res.chunks} chunks resumed)"
    )
    con.print(
        f"cases: {res.cases:,}" + (f" (thesis estimate {S.THESIS_CASES:,})" if a.robot == "baxter" else "")
    )
    con.print(f"grid max   w = {res.max.w:.6g}  volume = {res.max.volume:.6g}  q = {qd(res.max.q)}")
    con.print(f"grid min   w = {res.min.w:.4g}  volume = {res.min.volume:.4g}  q = {qd(res.min.q)}")
    if res.refined_max is not None and res.refined_min is not None:
        rm, rn = res.refined_max, res.refined_min
        con.print(
            f"refined max w = {rm.best.w:.8g}  volume = {rm.best.volume:.8g}  q = {qd(rm.best.q)}\n"
            f"   certificate: {len(rm.starts)} starts, {rm.agreement} agree to {rm.rtol:g}, "
            f"projected gradient {rm.projected_gradient:.2e}, active limits {rm.active or 'none'}"
        )
        con.print(
            f"refined min w = {rn.best.w:.3g}  q = {qd(rn.best.q)}\n"
            f"   {rn.agreement} of {len(rn.starts)} starts reach w < {rn.rtol:g}"
        )
        if res.singularity is not None:
            con.print(f"   {res.singularity.description}")
    if cert is not None:
        c = cert.certificate
        inside = "" if res.refined_max is None else (
            "; refined max " + ("inside" if cert.lower <= res.refined_max.best.w <= cert.upper else "NOT inside")
            + " the interval"
        )  # fmt: skip
        con.print(
            f"certified max w in [{cert.lower:.9g}, {cert.upper:.9g}] (rel. width {cert.rel_width:.2g})  "
            f"q = {qd(cert.q)}\n"
            f"   certificate: branch and bound on the exact Fourier polynomial of w^2 "
            f"({c.polynomial['terms']:,} terms, joints {c.polynomial['active_joints']}); {c.boxes:,} boxes split, "
            f"{c.pruned:,} pruned, depth {c.depth}, {c.evaluations:,} bound evaluations, {c.seconds:.2f} s on "
            f"{c.threads} threads; rounding margin {c.rounding['eps_polynomial_w2'] + c.rounding['evaluation_w2']:.2g} "
            f"in w^2{inside}"
        )
    con.print(f"mean w over the grid = {res.mean_w:.6g}")
    con.print(
        f"time: {res.seconds:.2f} s (grid {res.seconds_grid:.2f} s at {res.rate / 1e6:.1f} M evaluations/s, "
        f"refinement {res.seconds_refine:.2f} s); wall including output {time.perf_counter() - t_start:.2f} s"
    )
    con.print(f"wrote {out_dir / 'search.json'}" + "".join(f", {p.name}" for p in paths))
