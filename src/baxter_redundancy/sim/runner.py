"""The closed loop: read the joint state, compute the command, send it, step the robot.

Example:
    >>> import baxter_redundancy as br
    >>> from baxter_redundancy.control import Controller, Manipulability
    >>> from baxter_redundancy.sim import Line, SimulatedBaxter, run
    >>> arm = br.baxter.left_arm()
    >>> q0 = arm.pose("thesis_start")
    >>> robot = SimulatedBaxter({"left": q0})
    >>> ctl = Controller(arm, Manipulability(), k1=2.0, dt=0.01)
    >>> res = run(robot, "left", ctl, Line.along(arm, q0, "y", speed=0.05, duration=1.0))
    >>> res.max_position_error < 1e-3, len(res.t)
    (True, 101)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.control import _kernels as K
from baxter_redundancy.control.controller import Controller
from baxter_redundancy.errors import InputError
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.sim.result import Result, versions
from baxter_redundancy.sim.robot import Robot
from baxter_redundancy.sim.trajectory import Trajectory

DistanceFn = Callable[[Arm, NDArray[np.float64]], NDArray[np.float64]]


def run(
    robot: Robot,
    arm_name: str,
    controller: Controller,
    trajectory: Trajectory,
    duration: float | None = None,
    *,
    record_every: int = 1,
    obstacle_distance: DistanceFn | None = None,
    name: str = "run",
    meta: dict[str, Any] | None = None,
    seed: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """Run the loop for ``duration`` s (default: the trajectory's) at the controller's dt.

    Args:
        robot: the robot (e.g. a :class:`~baxter_redundancy.sim.SimulatedBaxter`).
        arm_name: the arm to drive; the controller's arm model must describe it.
        controller: computes each command.
        trajectory: the desired tool trajectory in {0}.
        record_every: keep every k-th sample in the Result (the whole-run extrema in
            ``Result.stats`` still cover every step).
        obstacle_distance: ``f(arm, Q (N, n)) -> (N,)`` minimum link-obstacle distance (m).
        name, meta, seed: stored in the Result's metadata (the loop itself is deterministic).
        progress: called as ``progress(step, steps)`` about a hundred times.
    """
    dt = controller.dt
    T_run = trajectory.duration if duration is None else float(duration)
    if not T_run > 0:
        raise InputError(f"duration must be > 0 s, got {duration}")
    if record_every < 1:
        raise InputError(f"record_every must be >= 1, got {record_every}")
    arm = controller.arm
    n = arm.n
    steps = round(T_run / dt)
    t_all = np.arange(steps + 1) * dt
    chunk = 4096  # the reference is sampled chunk by chunk: memory stays flat for long runs
    ref = trajectory.sample(t_all[:chunk]).packed()  # (chunk, 18)
    k0 = 0
    rec = np.arange(0, steps + 1, record_every)
    if rec[-1] != steps:
        rec = np.append(rec, steps)
    nrec = len(rec)
    Q = np.empty((nrec, n))
    QD = np.zeros((nrec, n))
    D = np.empty((nrec, K.N_DIAG))
    out = np.empty(n + K.N_DIAG)
    n_events0 = len(robot.events)
    positions = getattr(robot, "joint_positions", None)
    send = robot.command_velocity
    kw = {"horizon": dt} if positions is not None else {}  # SimulatedBaxter: check one step ahead
    advance = robot.step
    step_into = controller.step_into
    ep_max = eo_max = 0.0
    w_min = np.inf
    scaled = svd_steps = rejected = 0
    every = max(1, steps // 100)
    r = 0  # index of the next recorded sample
    next_rec = rec[0]
    for k in range(steps + 1):
        q = positions(arm_name) if positions is not None else robot.joint_state(arm_name).position
        if k - k0 == chunk:
            k0 = k
            ref = trajectory.sample(t_all[k0 : k0 + chunk]).packed()
        step_into(q, ref[k - k0], out)
        if out[n + K.D_EP] > ep_max:
            ep_max = out[n + K.D_EP]
        if out[n + K.D_EO] > eo_max:
            eo_max = out[n + K.D_EO]
        if out[n + K.D_W] < w_min:
            w_min = out[n + K.D_W]
        if k == steps:  # the final sample: measured, not commanded
            Q[r] = q
            D[r] = out[n:]
            break
        if out[n + K.D_SCALE] < 1.0:
            scaled += 1
        if out[n + K.D_SING]:
            svd_steps += 1
        if k == next_rec:
            Q[r] = q
            QD[r] = out[:n]
            D[r] = out[n:]
            r += 1
            next_rec = rec[r]
        if not send(arm_name, out[:n], **kw):
            rejected += 1
        advance(dt)
        if progress is not None and k % every == 0:
            progress(k, steps)
    if progress is not None:
        progress(steps, steps)

    # ---- post-processing, batched over the recorded samples -----------------------
    t = t_all[rec]
    T = arm.fk(Q, check_limits=False)
    J = arm.jacobian(Q, check_limits=False)
    s = np.linalg.svd(J, compute_uv=False)  # (N, 6)
    smin = s[:, -1]
    with np.errstate(divide="ignore"):
        cond = np.where(smin > 0, s[:, 0] / np.where(smin > 0, smin, 1.0), np.inf)
    obj = controller.objective
    objective = obj.value(arm, Q) if obj is not None else np.full(nrec, np.nan)
    dist = obstacle_distance(arm, Q) if obstacle_distance is not None else None
    T_des = trajectory.sample(t_all[rec]).poses()
    events = [e for e in robot.events[n_events0:] if e.arm == arm_name]
    stats = {
        "steps": steps,
        "dt": dt,
        "max_position_error_m": float(ep_max),
        "max_orientation_error_rad": float(eo_max),
        "min_w": float(w_min),
        "scaled_steps": scaled,
        "svd_branch_steps": svd_steps,
        "rejected_commands": rejected,
    }
    info = {
        "controller": controller.describe(),
        "trajectory": trajectory.describe(),
        "arm": {"name": arm_name, "tool": arm.tool},
        "q0": Q[0].tolist(),
        "record_every": record_every,
        "seed": seed,
        "versions": versions(),
        **(meta or {}),
    }
    return Result(
        name=name,
        t=t,
        q=Q,
        qdot=QD,
        T_des=T_des,
        T=T,
        position_error=D[:, K.D_EP].copy(),
        orientation_error=D[:, K.D_EO].copy() if controller.task == "pose" else np.zeros(nrec),
        w=D[:, K.D_W].copy(),
        sigma_min=smin,
        condition=cond,
        objective=np.asarray(objective, dtype=np.float64),
        joint_names=arm.joint_names,
        lower=np.asarray(arm.lower),
        upper=np.asarray(arm.upper),
        velocity_limits=controller.speed_limits.copy(),
        obstacle_distance=None if dist is None else np.asarray(dist, dtype=np.float64),
        events=events,
        stats=stats,
        meta=info,
    )
