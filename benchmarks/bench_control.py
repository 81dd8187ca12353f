"""Benchmark of the singularity-avoidance control step and of a closed-loop run.

One step = FK, Jacobian, analytic xi (3.5), J+ (1.36), null-space projection (3.3),
error feedback (4.3) and uniform speed scaling. Measured in the same run:

* ours, ``Controller.step_into`` from Python: the compiled closed-form step of
  ``control.resolvers._step`` (small kernels calling those of ``kinematics._kernels``);
* ours, that step's compiled entry called directly (no Python wrapper), with its parameters
  packed in one structref;
* pinocchio (``pip install pin``): the same maths from the same DH numbers, built
  with the ``pin.Model`` API, ``forwardKinematics`` + ``computeJointJacobians`` +
  ``computeJointKinematicHessians``, and numpy for (3.5), ``np.linalg.pinv``,
  the projector and the scaling. Both steps give the same command (checked here).

And a 10 s closed-loop run at 1 kHz (10^4 steps) on the SimulatedBaxter.

Usage::

    .venv/bin/python benchmarks/bench_control.py [--repeat 20000] [--rounds 5] [--runs 5]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import time

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability, pack_reference
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.loop import Line, run
from baxter_redundancy.sim import SimulatedBaxter
from baxter_redundancy.sim.robot import start_pose


def machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        info = dict(line.split(":", 1) for line in out.splitlines() if ":" in line)
        return (
            f"{info['Model name'].strip()}, {info['CPU(s)'].strip()} CPUs, Python {platform.python_version()}"
        )
    except Exception:  # pragma: no cover - no lscpu
        return f"{platform.processor()}, Python {platform.python_version()}"


def median_ns(fn, repeat: int) -> float:
    for _ in range(min(1000, repeat)):
        fn()
    ts = np.empty(repeat)
    clock = time.perf_counter_ns
    for i in range(repeat):
        t0 = clock()
        fn()
        ts[i] = clock() - t0
    return float(np.median(ts))


def pinocchio_step_factory(arm: br.Arm, k1: float, kp: float, ko: float):
    """The same control step on pinocchio: model from our DH numbers via pin.Model."""
    import pinocchio as pin

    model = pin.Model()
    c = arm.chain
    parent = 0
    for i in range(arm.n):
        ca, sa = np.cos(c.alpha[i]), np.sin(c.alpha[i])
        RX = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        co, so = np.cos(c.offset[i]), np.sin(c.offset[i])
        RZ = np.array([[co, -so, 0], [so, co, 0], [0, 0, 1]])
        # RotX(alpha) TransX(a) RotZ(offset) TransZ(d): the joint turns about its z after that
        placement = pin.SE3(
            RX @ RZ, RX @ np.array([c.a[i], 0.0, 0.0]) + RX @ RZ @ np.array([0.0, 0.0, c.d[i]])
        )
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, arm.joint_names[i])
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    tool = pin.SE3(c.T_flange_tool[:3, :3].copy(), c.T_flange_tool[:3, 3].copy())
    fid = model.addFrame(pin.Frame("tool", parent, 0, tool, pin.FrameType.OP_FRAME))
    data = model.createData()
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    vmax = np.asarray(arm.velocity_limits)
    jid = parent

    def step(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, LWA)  # (6, 7) [v; omega] at the tool, world axes
        pin.computeJointKinematicHessians(model, data, q)
        # (6, 7, 7); eigenpy hands the tensor over with its column-major layout: reorder so
        # that A[a, j, l] = d J[a, j] / d q_l (checked against finite differences)
        A = pin.getJointKinematicHessian(model, data, jid, LWA).ravel().reshape((6, 7, 7), order="F")
        # (3.5): xi_l = w tr(G^-1 Jj dJj/dq_l^T), w is the same at the joint and the tool point
        Jj = pin.getJointJacobian(model, data, jid, LWA)
        G = Jj @ Jj.T
        w = np.sqrt(np.linalg.det(G))
        X = np.linalg.solve(G, Jj)
        xi = w * np.einsum("ab,abl->l", X, A)
        T = data.oMf[fid]
        Rd = ref[3:12].reshape(3, 3)
        e_o = pin.log3(Rd @ T.rotation.T)
        rdot = np.concatenate([ref[12:15] + kp * (ref[:3] - T.translation), ref[15:18] + ko * e_o])
        Jp = np.linalg.pinv(J)
        qdot = Jp @ rdot + k1 * (xi - Jp @ (J @ xi))
        s = min(1.0, float(np.min(vmax / np.maximum(np.abs(qdot), 1e-300))))
        return qdot * s

    return step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20000, help="timed calls per step variant")
    ap.add_argument("--rounds", type=int, default=5, help="alternated rounds of the step variants")
    ap.add_argument("--runs", type=int, default=5, help="repeats of the 10 s closed-loop run")
    args = ap.parse_args()

    arm = br.baxter.left_arm()
    q = arm.pose("thesis_start") + np.array([0.1, -0.05, 0.2, -0.1, 0.15, 0.1, -0.2])  # a generic posture
    T = arm.fk(q)
    ref = pack_reference(T[:3, 3] + [0.001, -0.002, 0.001], T[:3, :3], [0.0, 0.1, 0.0], [0.0, 0.0, 0.05])
    k1 = 20.0
    ctl = Controller(arm, Manipulability(), k1=k1, dt=0.001)
    out = np.empty(arm.n + B.N_DIAG)
    q = np.ascontiguousarray(q)

    print(f"machine: {machine()}")
    print(
        f"one singularity-avoidance control step (k1 = {k1}, median of {args.rounds} alternated "
        f"medians of {args.repeat} calls):"
    )
    entry, data = ctl.resolver._entry, ctl.resolver._data  # the compiled specialisation, its structref
    variants = {
        "ours": lambda: ctl.step_into(q, ref, out),
        "raw": lambda: entry(q, ref, data, out),
    }
    rounds: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.rounds):  # alternated, so that a burst of load on a shared machine hits both
        for k, fn in variants.items():
            rounds[k].append(median_ns(fn, args.repeat))
    t_ours, t_kern = (float(np.median(rounds[k])) for k in variants)
    print(f"  ours, Controller.step_into from Python   {t_ours / 1e3:8.2f} us   (target <= 3 us)")
    print(f"  ours, raw compiled step call             {t_kern / 1e3:8.2f} us")
    dls = Controller(arm, Manipulability(), k1=k1, dt=0.001, method="dls", eps=0.2)  # damping active here
    t_dls = median_ns(lambda: dls.step_into(q, ref, out), args.repeat)
    lam = out[arm.n + B.LAM]
    print(f"  ours, damped least squares (SVD) step    {t_dls / 1e3:8.2f} us   (lambda = {lam:.3f})")
    try:
        import pinocchio as pin

        pstep = pinocchio_step_factory(arm, k1, ctl.kp, ctl.ko)
        ctl.step_into(q, ref, out)
        theirs = pstep(q, ref)
        agree = np.max(np.abs(theirs - out[: arm.n]))
        t_pin = median_ns(lambda: pstep(q, ref), max(2000, args.repeat // 5))
        print(f"  pinocchio {pin.__version__} + numpy (same maths)      {t_pin / 1e3:8.2f} us")
        print(f"  ratio pinocchio / ours: {t_pin / t_ours:.1f}x   (commands agree to {agree:.1e} rad/s)")
    except ImportError:
        print("  pinocchio not installed (pip install pin): comparison skipped")

    # the same step on every built-in arm, alternated in one run (issue goal: Panda <= 1.2x Baxter)
    steps = {}
    for name in ("baxter", "panda", "iiwa14", "xarm7", "sawyer"):
        a = br.robots.load(name)
        # each arm's default start (iiwa14's and xArm7's first named poses are singular)
        qa = q if name == "baxter" else np.ascontiguousarray(start_pose(a) + 0.05)
        Ta = a.fk(qa)
        refa = pack_reference(
            Ta[:3, 3] + [0.001, -0.002, 0.001], Ta[:3, :3], [0.0, 0.1, 0.0], [0.0, 0.0, 0.05]
        )
        ca, oa = Controller(a, Manipulability(), k1=k1, dt=0.001), np.empty(a.n + B.N_DIAG)
        steps[name] = lambda c=ca, qq=qa, rr=refa, oo=oa: c.step_into(qq, rr, oo)
    per_arm: dict[str, list[float]] = {k: [] for k in steps}
    for _ in range(args.rounds):
        for k, fn in steps.items():
            per_arm[k].append(median_ns(fn, args.repeat))
    base = float(np.median(per_arm["baxter"]))
    print("the same step, every built-in arm (alternated rounds), and its ratio to Baxter's:")
    for k, v in per_arm.items():
        print(f"  {k:8s} {np.median(v) / 1e3:8.2f} us   {np.median(v) / base:.2f}x")

    q0 = arm.pose("thesis_start")
    traj = Line.along(arm, q0, "y", "body", speed=0.04, duration=10.0)
    run(SimulatedBaxter({"left": q0}), ctl, traj, duration=0.1)  # warm up
    times = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        res = run(SimulatedBaxter({"left": q0}), ctl, traj)
        times.append(time.perf_counter() - t0)
    per_step = np.median(times) / res.stats["steps"] * 1e6
    print(
        f"10 s closed-loop run at 1 kHz ({res.stats['steps']} steps, SimulatedBaxter, Result): "
        f"median {np.median(times):.3f} s of {args.runs}   (target <= 0.2 s; {per_step:.1f} us per step)"
    )


if __name__ == "__main__":
    main()
