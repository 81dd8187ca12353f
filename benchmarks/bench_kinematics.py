"""Kinematics benchmark: one configuration from Python, and batched manipulability.

Run: ``python benchmarks/bench_kinematics.py`` (pinocchio, ``pip install pin``, is
measured beside us in the same run when installed). Prints medians of repeated
timings and the ratios; the machine is shared and noisy, so quote medians.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time
import timeit

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.kinematics import _manipulability_kernels
from baxter_redundancy.kinematics.transforms import rot_x, rot_z, translation


def median_us(fn, number: int = 2000, repeat: int = 15) -> float:
    """Median time of one call (us) over ``repeat`` rounds of ``number`` calls."""
    fn()
    times = timeit.repeat(fn, number=number, repeat=repeat)
    return statistics.median(times) / number * 1e6


def batch_rate(fn, n: int, repeat: int = 7) -> float:
    """Median configurations per second of ``fn()`` evaluating ``n`` configurations."""
    fn()
    rates = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def pinocchio_arm(arm: br.Arm):
    """The same arm as a pinocchio model, built from our DH numbers.

    (Pinocchio's URDF reduction trips over Baxter's duplicate link/joint names, so
    the chain is built joint by joint: placement_i = RotZ(offset_{i-1}) TransZ(d_{i-1})
    RotX(alpha_{i-1}) TransX(a_{i-1}), a revolute-z joint, and the hand frame TransZ(d_7).)
    """
    import pinocchio as pin

    c = arm.chain
    model = pin.Model()
    parent = 0
    prev = np.eye(4)
    for i in range(c.n):
        M = prev @ rot_x(c.alpha[i]) @ translation((c.a[i], 0.0, 0.0))
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(M[:3, :3], M[:3, 3]), c.joint_names[i])
        prev = rot_z(c.offset[i]) @ translation((0.0, 0.0, c.d[i]))
    tool = prev @ c.T_flange_tool
    fid = model.addFrame(
        pin.Frame("tool", parent, 0, pin.SE3(tool[:3, :3], tool[:3, 3]), pin.FrameType.OP_FRAME)
    )
    return pin, model, model.createData(), fid


def main() -> None:
    arm = br.baxter.left_arm()
    rng = np.random.default_rng(7)
    q = arm.pose("thesis_start")
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}"
    )
    print(f"numpy {np.__version__}, baxter-redundancy {br.__version__}")
    rows: list[tuple[str, float, float | None]] = []

    # --- one configuration ---------------------------------------------------
    t_state = median_us(lambda: arm.state(q))
    t_grad = median_us(lambda: arm.state(q, gradient=True))
    t_sep = median_us(lambda: (arm.fk(q), br.manipulability(arm.jacobian(q))))
    t_pin = t_pin_grad = None
    try:
        pin, model, data, fid = pinocchio_arm(arm)

        # Joint order: the reduced model keeps the URDF's left_* joints in chain order.
        def pin_state():
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            return data.oMf[fid].homogeneous, J, np.sqrt(np.linalg.det(J @ J.T))

        T_pin, J_pin, w_pin = pin_state()  # the same model: check before timing
        assert abs(w_pin - arm.state(q).w) < 1e-12, "manipulability differs"
        st = arm.state(q)
        assert np.allclose(T_pin, st.T, atol=1e-12) and np.allclose(J_pin, st.J, atol=1e-12), "models differ"

        def pin_w(qq):
            pin.computeJointJacobians(model, data, qq)
            J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            return np.sqrt(np.linalg.det(J @ J.T))

        eye_h = np.eye(7) * 1e-6

        def pin_grad():
            # Pinocchio has no manipulability gradient; the usual route is central
            # differences of w (14 Jacobians), which is what we time here.
            return np.array([(pin_w(q + e) - pin_w(q - e)) / 2e-6 for e in eye_h])

        xi_pin = pin_grad()
        assert np.allclose(xi_pin, arm.state(q, gradient=True).xi, atol=1e-7), (xi_pin, "gradients differ")
        t_pin = median_us(pin_state)
        t_pin_grad = median_us(pin_grad)
    except ImportError:
        print("pinocchio not installed: `pip install pin` to compare")
    rows.append(("FK + J + w, fused arm.state(q)", t_state, t_pin))
    rows.append(("FK + J + w, three calls fk/jacobian/manipulability", t_sep, t_pin))
    rows.append(("FK + J + w + gradient (ours analytic (3.5); pin: FD)", t_grad, t_pin_grad))
    print("\none configuration from Python (median us per call)")
    print(f"{'computation':<52}{'ours':>10}{'pinocchio':>12}{'ratio':>8}")
    for name, ours, other in rows:
        o = f"{other:12.2f}" if other else f"{'-':>12}"
        r = f"{other / ours:7.1f}x" if other else ""
        print(f"{name:<52}{ours:10.2f}{o}{r}")

    # --- batched w -------------------------------------------------------------
    N = 2_000_000
    Q = rng.uniform(arm.lower, arm.upper, size=(N, 7))
    out = np.empty(N)
    tool = np.ascontiguousarray(arm.T_flange_tool[:3, 3])
    r_reduced = batch_rate(lambda: _manipulability_kernels.w7_many(Q, arm.chain.dh, tool, True, out), N)
    r_full = batch_rate(lambda: _manipulability_kernels.w7_many(Q, arm.chain.dh, tool, False, out), N)
    r_api = batch_rate(lambda: arm.manipulability(Q), N)
    n_small = 20_000
    r_general = batch_rate(lambda: arm.state(Q[:n_small]), n_small, repeat=5)
    r_pin = None
    if t_pin is not None:
        n_pin = 5_000
        Qp = Q[:n_pin]

        def pin_batch():
            for qq in Qp:
                pin.computeJointJacobians(model, data, qq)
                J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                np.sqrt(np.linalg.det(J @ J.T))

        r_pin = batch_rate(pin_batch, n_pin, repeat=3)
    print("\nbatched w over random configurations (median configurations per second)")
    print(f"  arm.manipulability(Q), N = {N:,}:                 {r_api / 1e6:8.1f} M/s")
    print(f"  reduced kernel (joints 2-6, vectorised, 2 threads): {r_reduced / 1e6:8.1f} M/s")
    print(f"  full 7-joint kernel at the tool point:             {r_full / 1e6:8.1f} M/s")
    print(f"  general fused kernel arm.state (serial):           {r_general / 1e6:8.2f} M/s")
    if r_pin:
        print(f"  pinocchio computeJointJacobians + numpy, loop:    {r_pin / 1e6:8.3f} M/s")
        print(f"  ratio reduced / pinocchio:                        {r_reduced / r_pin:8.0f}x")


if __name__ == "__main__":
    main()
