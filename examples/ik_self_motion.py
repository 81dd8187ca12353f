"""Inverse kinematics, then every posture that holds the same hand pose (self-motion).

Baxter's arm has 7 joints for a 6D hand pose: at a non-singular pose the solutions form a
one-dimensional curve, the self-motion manifold (thesis chapter II section 2, Figure 2.1).
Along it the hand does not move but the elbow swings, and the manipulability w changes.
This script solves IK for one pose, traces the whole curve through the solution and picks
the best and the worst posture by w (what `baxter-redundancy ik --all-postures` does).

Run:  python examples/ik_self_motion.py
"""

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.analysis.selfmotion import trace_self_motion

arm = br.baxter.left_arm()

# The target: the hand pose of the thesis start posture, in the arm base frame {0}
# (position in m; any 4x4 pose works, e.g. from a quaternion with scipy's Rotation).
T = arm.fk(arm.pose("thesis_start"))
print(f"target: p = {np.round(T[:3, 3], 4).tolist()} m")

sol = arm.ik(T, rng=0, tol=1e-9, tol_rot=1e-9)  # Levenberg-Marquardt, seeded random restarts
assert sol.success, sol
print(f"IK: q (deg) = {np.round(np.degrees(sol.q), 2).tolist()}")
print(f"    position error = {sol.position_error:.2e} m, orientation error = {sol.orientation_error:.2e} rad")
print(f"    w = {arm.manipulability(sol.q):.4f}")

# Follow the null direction of J both ways from the IK solution, re-projecting onto the pose
# at each step, until the curve closes or meets a joint limit.
sm = trace_self_motion(arm, sol.q, T)
best, worst = sm.best(), sm.worst()  # best is refined between samples
print(f"self-motion: {len(sm)} postures over {sm.length:.2f} rad of joint space, ends: {sm.ends}")
print(f"    max pose error along it = {sm.position_error.max():.1e} m, {sm.orientation_error.max():.1e} rad")
print(f"    best  w = {best.w:.4f} at q (deg) = {np.round(np.degrees(best.q), 1).tolist()}")
print(f"    worst w = {worst.w:.4f} at q (deg) = {np.round(np.degrees(worst.q), 1).tolist()}")

# Every posture holds the pose; w varies along the curve, and the best posture is the thesis
# start posture itself (symmetric: theta_3 = theta_5 = theta_7 = 0), not the one IK found.
assert np.allclose(arm.fk(best.q), T, atol=1e-6) and np.allclose(arm.fk(worst.q), T, atol=1e-6)
assert sm.position_error.max() < 1e-6 and sm.orientation_error.max() < 1e-6
assert (
    best.w >= arm.manipulability(sol.q) >= worst.w and best.w > 1.2 * worst.w
)  # w varies by > 20 % along it
assert np.allclose(best.q, arm.pose("thesis_start"), atol=1e-4)
