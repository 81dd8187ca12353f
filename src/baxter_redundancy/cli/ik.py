"""``baxter-redundancy ik``: inverse kinematics of one tool pose, and all its postures."""

from __future__ import annotations

from pathlib import Path

import typer

from baxter_redundancy.cli._app import app, fail
from baxter_redundancy.cli._robot import resolve_arm, robot_option, title, tool_option, urdf_options

_POSE_HELP = "tool pose: position X Y Z (m) and unit quaternion QX QY QZ QW (ROS order), 7 numbers"


QUAT_NORM_TOL = 1e-3  # |norm - 1| accepted: 4 typed digits (0.7071) give ~1e-4


def pose_matrix(values: tuple[float, ...] | list[float]):
    """4x4 transform from (x, y, z, qx, qy, qz, qw); the unit quaternion is renormalised.

    A quaternion typed with rounded digits (0.7071 for cos 45 deg) is within
    :data:`QUAT_NORM_TOL` of norm 1 and is normalised silently; a quaternion further from a unit
    one is refused, since a typo (say 2 for 1) would otherwise give a different rotation.

    Raises:
        InputError: not 7 finite numbers, or a quaternion whose norm differs from 1 by more
            than :data:`QUAT_NORM_TOL`.
    """
    import numpy as np
    from scipy.spatial.transform import Rotation

    from baxter_redundancy.errors import InputError

    v = np.asarray(values, dtype=np.float64)
    if v.shape != (7,):
        raise InputError(f"--pose needs 7 numbers X Y Z QX QY QZ QW, got {v.size}")
    if not np.isfinite(v).all():
        raise InputError(f"--pose values must be finite, got {v.tolist()}")
    nq = float(np.linalg.norm(v[3:]))
    if abs(nq - 1.0) > QUAT_NORM_TOL:
        raise InputError(
            f"--pose quaternion (QX QY QZ QW) = {v[3:].tolist()} has norm {nq:.6g}, not 1 "
            f"(within {QUAT_NORM_TOL:g}); give a unit quaternion, e.g. 0 0 0 1 is no rotation"
        )
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(v[3:] / nq).as_matrix()  # scipy: (x, y, z, w)
    T[:3, 3] = v[:3]
    return T


_URDF, _BASE, _TIP = urdf_options()


def _fmt(x, digits: int) -> str:
    return "[" + ", ".join(f"{v:+.{digits}f}" for v in x) + "]"


@app.command()
def ik(
    pose: tuple[float, float, float, float, float, float, float] = typer.Option(
        ..., "--pose", help=_POSE_HELP, show_default=False
    ),
    robot: str = robot_option(),
    arm: str = typer.Option("left", help="left or right (baxter)"),
    frame: str = typer.Option("base", help="frame of --pose: base (arm base {0}) or body (Baxter {B})"),
    tool: str = tool_option(),
    urdf: str = _URDF,
    base: str = _BASE,
    tip: str = _TIP,
    position_only: bool = typer.Option(
        False, "--position-only", help="solve the position, ignore the rotation"
    ),
    all_postures: bool = typer.Option(
        False, "--all-postures", help="trace every posture of the pose (self-motion); write CSV and figures"
    ),
    out: str = typer.Option(
        "ik-out", "--out", help="folder for --all-postures output (an earlier one of ours there is replaced)"
    ),
    rng: int = typer.Option(0, "--rng", help="seed of the random restarts (reproducible)"),
    tol: float = typer.Option(1e-9, "--tol", help="tolerance (m and rad), >= 1e-12"),
    max_restarts: int = typer.Option(
        200, "--max-restarts", help="random restarts after the first attempt, >= 0"
    ),
    time_limit: float = typer.Option(
        None, "--time-limit", help="wall-clock limit of the solve (s), > 0; default: none"
    ),
) -> None:
    """Solve IK for a tool pose and print the solution with its manipulability w.

    With --all-postures, trace the self-motion manifold(s) of the pose (6D only),
    print the best and worst postures by w, and write manifold.csv, manifold.png,
    postures.png and trajectory.png (the same tool line run from the best and worst
    postures) into --out.
    """
    import numpy as np
    from rich.console import Console

    import baxter_redundancy as br

    if frame not in ("base", "body"):
        raise fail(f"--frame must be 'base' or 'body', got {frame!r}")
    if all_postures and position_only:
        raise fail("--all-postures traces the self-motion of a full 6D pose; drop --position-only")
    import math

    from baxter_redundancy.kinematics.ik import MIN_TOL, IKOptions
    from baxter_redundancy.kinematics.transforms import to_base

    if not (math.isfinite(tol) and tol > 0):
        raise fail(f"--tol must be a positive finite number (m and rad), got {tol!r}")
    if tol < MIN_TOL:
        raise fail(
            f"--tol {tol:g} is below the smallest tolerance {MIN_TOL:g} (m and rad): below double "
            "precision at the arm's scale (1 m), no configuration could ever reach it"
        )
    if max_restarts < 0:
        raise fail(f"--max-restarts must be >= 0, got {max_restarts}")
    if time_limit is not None and not (math.isfinite(time_limit) and time_limit > 0):
        raise fail(f"--time-limit must be a positive finite number of seconds, got {time_limit!r}")
    opts = IKOptions(tol=tol, tol_rot=tol, max_restarts=max_restarts, time_limit=time_limit)
    from baxter_redundancy._io import OutputFolder

    try:
        # the output place is checked before any work; it is written whole at the end
        folder = OutputFolder(out, kind="ik") if all_postures else None
        a = resolve_arm(robot, arm, tool, urdf, base, tip)
        if all_postures and a.n != 7:  # refused before the IK solve, not after printing its solution
            raise br.InputError(
                f"--all-postures traces the self-motion of a 7-joint arm; this one has {a.n} joints"
            )
        T = pose_matrix(pose)
        res = a.ik(T, position_only=position_only, frame=frame, rng=rng, options=opts)  # type: ignore[arg-type]
    except br.BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    except KeyboardInterrupt:
        typer.echo("interrupted: nothing written", err=True)
        raise typer.Exit(code=130) from None
    con = Console()
    st = a.state(res.q)
    sv = np.linalg.svd(st.J, compute_uv=False)
    status = "solved" if res.success else "NOT REACHED (closest configuration found)"
    con.print(f"{title(a)}, tool '{a.tool}', target in {{{'0' if frame == 'base' else 'B'}}}: {status}")
    con.print(f"q (rad) = {_fmt(res.q, 6)}")
    con.print(f"q (deg) = {_fmt(np.degrees(res.q), 3)}")
    con.print(
        f"position error = {res.position_error:.3g} m   orientation error = {res.orientation_error:.3g} rad"
        + ("  (ignored: --position-only)" if position_only else "")
    )
    con.print(f"manipulability w = {st.w:.6g}   sigma_min = {sv[-1]:.6g}")
    con.print(f"iterations = {res.iterations}   restarts = {res.restarts}")
    if not res.success:
        raise typer.Exit(code=3)  # completed, task missed (README: exit statuses)
    if folder is None:
        return
    try:
        with folder:
            _all_postures(a, T if frame == "base" else to_base(a.T_body_base, T), res.q, folder.tmp, rng, con)
    except KeyboardInterrupt:
        typer.echo("interrupted: nothing written", err=True)
        raise typer.Exit(code=130) from None
    except br.BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    except OSError as exc:
        raise fail(f"cannot write {folder.path}: {exc.strerror or exc}") from exc
    con.print(f"wrote {folder.path}: manifold.csv, arm.json, manifold.png, postures.png, trajectory.png")


def _all_postures(a, T, q, out: Path, rng: int, con) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import numpy as np

    from baxter_redundancy._io import atomic_open, atomic_write_text, json_text
    from baxter_redundancy.analysis.selfmotion import self_motion_family, trace_self_motion
    from baxter_redundancy.experiments.selfmotion import run_same_trajectory
    from baxter_redundancy.plots import selfmotion as figs

    comps = self_motion_family(a, T, rng=rng)
    if not any(np.min(np.linalg.norm(c.q - q, axis=1)) < 0.05 for c in comps):
        comps.insert(0, trace_self_motion(a, q, T))
    rows = []
    for i, c in enumerate(comps):
        data = np.column_stack(
            [
                np.full(len(c), i + 1),
                c.s,
                c.q,
                c.w,
                c.sigma_min,
                c.margin,
                c.position_error,
                c.orientation_error,
            ]
        )
        rows.append(data)
    header = (
        "component,s_rad,"
        + ",".join(a.joint_names)
        + ",w,sigma_min,margin_rad,position_error_m,orientation_error_rad"
    )
    with atomic_open(out / "manifold.csv", "wb") as fh:
        np.savetxt(fh, np.vstack(rows), delimiter=",", header=header, comments="", fmt="%.12g")
    # what rebuilds the arm (report --ik): the joint names alone do not name it (a URDF arm's
    # joint1..joint7 are also the xArm7's; the tool is not in the CSV)
    atomic_write_text(out / "arm.json", json_text({"arm_description": a.describe()}))
    bests = [c.best() for c in comps]
    kb = int(np.argmax([b.w for b in bests]))
    best = bests[kb]
    worst_c = int(np.argmin([c.w.min() for c in comps]))
    worst = comps[worst_c].worst()
    n = sum(len(c) for c in comps)
    con.print(
        f"self-motion: {len(comps)} component(s), {n} postures, max pose error "
        f"{max(c.position_error.max() for c in comps):.2g} m"
    )
    for i, c in enumerate(comps):
        ends = "closed loop" if c.closed else f"ends: {c.ends[0]}, {c.ends[1]}"
        con.print(
            f"  component {i + 1}: {len(c)} postures, length {c.length:.3f} rad, "
            f"w in [{c.w.min():.5f}, {c.w.max():.5f}], {ends}"
        )
    con.print(f"best posture (component {kb + 1}): w = {best.w:.6g}, q (rad) = {_fmt(best.q, 6)}")
    con.print(f"worst posture (component {worst_c + 1}): w = {worst.w:.6g}, q (rad) = {_fmt(worst.q, 6)}")
    figs.figure_manifold(comps).savefig(out / "manifold.png", dpi=130)
    figs.figure_postures(a, comps[kb].spread(4)).savefig(out / "postures.png", dpi=130)
    runs = run_same_trajectory(
        a, [best, worst], labels=[f"best, w0 = {best.w:.4f}", f"worst, w0 = {worst.w:.4f}"]
    )
    figs.figure_same_trajectory(a, runs).savefig(out / "trajectory.png", dpi=130)
