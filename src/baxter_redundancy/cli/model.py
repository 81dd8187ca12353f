"""``baxter-redundancy model``: print the Baxter model and w at a named pose."""

from __future__ import annotations

import typer

from baxter_redundancy.cli._app import app, fail


@app.command()
def model(
    arm: str = typer.Option("left", help="left or right"),
    pose: str = typer.Option("neutral", help="named pose: neutral, thesis_start, zeros"),
    tool: str = typer.Option("hand", help="hand, gripper, null_gripper, electric_gripper"),
) -> None:
    """Print the DH model, limits and the manipulability at a named pose."""
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    import baxter_redundancy as br

    try:
        a = br.baxter.arm(arm, tool=tool)
        q = a.pose(pose)
        st = a.state(q, gradient=True)
    except br.BaxterRedundancyError as exc:
        raise fail(str(exc)) from exc
    con = Console()
    t = Table(title=f"Baxter {arm} arm, modified DH (thesis Table 1.8), tool '{tool}'")
    for col in (
        "joint",
        "alpha_{i-1} (deg)",
        "a_{i-1} (m)",
        "d_i (m)",
        "offset (deg)",
        "limits (rad)",
        "max speed (rad/s)",
    ):
        t.add_column(col)
    c = a.chain
    for i, name in enumerate(a.joint_names):
        t.add_row(
            name,
            f"{np.degrees(c.alpha[i]):.0f}",
            f"{c.a[i]:.6g}",
            f"{c.d[i]:.6g}",
            f"{np.degrees(c.offset[i]):.0f}",
            f"[{c.lower[i]:+.4f}, {c.upper[i]:+.4f}]",
            f"{a.velocity_limits[i]:.1f}",
        )
    con.print(t)
    J = st.J
    p = st.T[:3, 3]
    con.print(f"pose '{pose}': q = {np.array2string(q, precision=4)}")
    con.print(f"tool position in {{0}} (m): {np.array2string(p, precision=5)}")
    con.print(f"tool position in {{B}} (m): {np.array2string(a.fk(q, frame='body')[:3, 3], precision=5)}")
    con.print(f"manipulability w = {st.w:.6g}   ellipsoid volume = {br.ellipsoid_volume(J):.6g}")
    con.print(f"sigma_min = {br.min_singular_value(J):.6g}   condition number = {br.condition_number(J):.6g}")
    con.print(f"xi = dw/dq (3.5): {np.array2string(st.xi, precision=5)}")
