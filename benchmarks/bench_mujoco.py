"""Benchmark of the MuJoCo backend beside the kinematic one.

1. The thesis experiments on both backends (``kinematic``: SimulatedBaxter, ideal velocity
   tracking; ``mujoco``: MujocoBaxter, physics at 1 kHz): per run the path error, min w, min
   link-sphere clearance and the robot's events (contacts included).
2. The step response of the velocity-mode servo (each joint alone, 0.5 rad/s from rest at the
   thesis start pose): the time to 90 % of the commanded speed and the overshoot.
3. The real-time factor of a closed-loop run of both arms at 1 kHz with control: per 1 ms step,
   both arms' joint states read, both controllers' closed-form steps (3.3)+(3.5), both commands
   checked and sent, one physics step (goal >= 50x real time).
4. The render time per frame at 640x480 (off-screen, the platform of MUJOCO_GL).

Usage::

    .venv/bin/python benchmarks/bench_mujoco.py [--seconds 10] [--frames 100] [--skip-thesis]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.loop import Line
from baxter_redundancy.loop.dual import ArmPlan, run_arms
from baxter_redundancy.mujoco import MujocoBaxter


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        info = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        return (
            f"{info['Model name'].strip()}, {info['CPU(s)'].strip()} CPUs, Python {platform.python_version()}"
        )
    except Exception:  # pragma: no cover - no lscpu
        return f"{platform.processor()}, Python {platform.python_version()}"


def thesis_table() -> None:
    from baxter_redundancy.experiments import thesis
    from baxter_redundancy.experiments.runner import run_config, teach_from

    print("\n## The thesis experiments on both backends\n")
    print("| run | backend | path error (mm) | min w | min clearance (mm) | events |")
    print("|---|---|---:|---:|---:|---|")
    rows = []
    for cfg in thesis.singularity_avoidance(quick=True):
        for be in ("kinematic", "mujoco"):
            rows.append((cfg["run"]["name"], be, run_config(cfg, backend=be)))
    for plain_cfg, ctl_cfg in thesis.obstacle_avoidance():
        for be in ("kinematic", "mujoco"):
            plain = run_config(plain_cfg, backend=be)
            taught = teach_from(plain, br.baxter.arm(ctl_cfg["run"]["arm"]), ctl_cfg)
            ctl = run_config(ctl_cfg, theta_r=taught["theta_r"], backend=be)
            rows += [(plain.name, be, plain), (ctl.name, be, ctl)]
    for name, be, res in sorted(rows, key=lambda r: (r[0], r[1])):
        s = res.summary()
        d = s["min_obstacle_distance_m"]
        ev = ", ".join(f"{k} {v}" for k, v in sorted(s["events"].items()) if k != "velocity_mode") or "-"
        print(
            f"| {name} | {be} | {s['max_path_error_m'] * 1e3:.3f} | {s['min_w']:.4f} | "
            f"{'-' if d is None else f'{d * 1e3:+.1f}'} | {ev} |"
        )


def step_response() -> None:
    arm = br.baxter.left_arm()
    q0 = arm.pose("thesis_start")
    t90, over = [], []
    for j in range(7):
        robot = MujocoBaxter({"left": q0})
        v = np.zeros(7)
        v[j] = 0.5
        t, vs = None, []
        for _ in range(300):
            robot.command_velocity("left", v, horizon=0.001)
            robot.step(0.001)
            x = robot.joint_state("left").velocity[j]
            vs.append(x)
            if t is None and x >= 0.45:
                t = robot.time
        t90.append(t * 1e3)
        over.append((max(vs) / 0.5 - 1.0) * 100)
    print("\n## Step response (0.5 rad/s, each joint alone, from thesis_start)\n")
    print("| joint | " + " | ".join(arm.joint_names) + " |")
    print("|---|" + "---:|" * 7)
    print("| t to 90 % (ms) | " + " | ".join(f"{x:.0f}" for x in t90) + " |")
    print("| overshoot (%) | " + " | ".join(f"{x:.1f}" for x in over) + " |")


def _rtf_setup(seconds: float, dt: float):
    arms = {s: br.baxter.arm(s) for s in ("left", "right")}
    q0 = {s: a.pose("thesis_start") if s == "left" else a.pose("neutral") for s, a in arms.items()}
    robot = MujocoBaxter(q0)
    ctl = {s: Controller(a, Manipulability(), k1=5.0, dt=dt) for s, a in arms.items()}
    # the left hand up, the right hand down (from neutral, upward runs into its workspace limit)
    axis = {"left": "z", "right": "-z"}
    traj = {s: Line.along(a, q0[s], axis[s], "body", speed=0.02, duration=seconds) for s, a in arms.items()}
    return arms, robot, ctl, traj


def _hand_loop(seconds: float) -> tuple[float, float, float, int]:
    """The plain loop: (wall s, CPU s, max path error m, events)."""
    dt = 0.001
    arms, robot, ctl, traj = _rtf_setup(seconds, dt)
    steps = round(seconds / dt)
    refs = {s: traj[s].sample(np.arange(steps + 1) * dt).packed() for s in arms}
    out = {s: np.empty(7 + B.N_DIAG) for s in arms}
    # per arm, bound once: the live joint-angle view, the controller's step, its references, the
    # output buffer and its command part (what a hand-written 1 kHz loop keeps at hand)
    send = robot.command_velocity
    per_arm = [(s, robot.positions(s), ctl[s].step_into, refs[s], out[s], out[s][:7]) for s in arms]
    EP = 7 + B.EP
    err = np.zeros(steps)
    t0, c0 = time.perf_counter(), time.thread_time()
    for k in range(steps):
        e = 0.0
        for s, q, step_into, ref, o, cmd in per_arm:
            step_into(q, ref[k], o)
            send(s, cmd, dt)
            if o[EP] > e:
                e = o[EP]
        robot.step(dt)
        err[k] = e
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    return wall, cpu, float(err.max()), len(robot.events)


def _run_arms(seconds: float, record_every: int = 1) -> tuple[float, float, float, int]:
    """The library's loop (``run_arms``: events, tracking checks, braking, Results), recording every
    ``record_every``-th step (a recorded sample also gets its FK, Jacobian and w for the Result)."""
    dt = 0.001
    arms, robot, ctl, traj = _rtf_setup(seconds, dt)
    plans = [ArmPlan(s, ctl[s], traj[s]) for s in arms]
    t0, c0 = time.perf_counter(), time.thread_time()
    res = run_arms(robot, plans, record_every=record_every)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    err = max(r.stats["max_position_error_m"] for r in res.values())
    return wall, cpu, err, len(robot.events)


def real_time_factor(seconds: float, repeats: int = 5) -> None:
    print(f"\n## Real-time factor: both arms, control at 1 kHz, {seconds:g} s of robot time\n")
    print(
        f"Median of {repeats} runs; wall clock and this thread's CPU time (the CPU time leaves out "
        "the time the shared machine gave to other processes).\n"
    )
    print(
        "| loop | wall (us/step) | real time (wall) | CPU (us/step) | real time (CPU) | max path error (mm) |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    steps = round(seconds / 0.001)
    loops = (
        ("plain loop (control, command, physics)", _hand_loop),
        ("run_arms, every step recorded", _run_arms),
        ("run_arms, every 10th step recorded", lambda t: _run_arms(t, 10)),
    )
    for name, fn in loops:
        fn(min(seconds, 0.5))  # warm: the compiled kernels loaded
        runs = [fn(seconds) for _ in range(repeats)]
        wall = float(np.median([r[0] for r in runs]))
        cpu = float(np.median([r[1] for r in runs]))
        print(
            f"| {name} | {wall / steps * 1e6:.1f} | {seconds / wall:.1f}x | {cpu / steps * 1e6:.1f} | "
            f"{seconds / cpu:.1f}x | {runs[-1][2] * 1e3:.2f} |"
        )


def render_time(frames: int) -> None:
    from baxter_redundancy.mujoco.render import _Renderer, check_gl

    robot = MujocoBaxter(
        {"left": br.baxter.left_arm().pose("thesis_start")}, spheres=[((0.5, 0.45, 0.52), 0.05)]
    )
    r = _Renderer(robot.mj_model, 640, 480)
    r.render(robot.mj_data)
    t0 = time.perf_counter()
    for _ in range(frames):
        r.render(robot.mj_data)
    dt = (time.perf_counter() - t0) / frames
    r.close()
    print(f"\n## Render time per frame, 640x480, {check_gl()} (MUJOCO_GL={os.environ.get('MUJOCO_GL')})\n")
    print(f"{dt * 1e3:.1f} ms per frame ({frames} frames)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--skip-thesis", action="store_true")
    a = p.parse_args()
    import mujoco

    print(f"# bench_mujoco: {machine()}, mujoco {mujoco.__version__}")
    if not a.skip_thesis:
        thesis_table()
    step_response()
    real_time_factor(a.seconds)
    render_time(a.frames)


if __name__ == "__main__":
    main()
