"""Obstacle avoidance with a taught posture (thesis chapter IV, Figure 3.2).

A ball sits beside the left arm's forearm while the hand moves 0.2 m along Y of the body
frame {B}. Plain pseudo-inverse control (k1 = 0) swings the forearm into the ball. The
thesis's remedy, in three steps:

1. run uncontrolled and stop at the first contact (signed link-ball distance < 0);
2. there, move the arm in the null space only (the hand does not move) until it is clear
   of the ball: that posture is theta_r (geometry.teach_posture);
3. run again with the posture objective p = -1/2 (q - theta_r)^T (q - theta_r),
   xi = -(q - theta_r) (4.1)-(4.2): the null-space term pulls the arm towards theta_r
   while the hand follows the same line.

Run:  python examples/obstacle_avoidance.py
"""

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Posture
from baxter_redundancy.geometry import obstacle_scenarios, sphere_distance, teach_posture
from baxter_redundancy.loop import Line, run
from baxter_redundancy.sim import SimulatedBaxter

scene = obstacle_scenarios()["body_y"]  # ball centre (m, in {B}), radius, the line, k1
arm = br.baxter.left_arm()
q0 = scene.start_array  # the thesis start pose (rad)
line = Line.along(arm, q0, axis=scene.axis, frame=scene.frame, speed=scene.speed, duration=scene.duration)


def ball_distance(arm, Q):
    """Smallest signed distance (m) between the arm's link capsules and the ball, (N,)."""
    d = sphere_distance(arm, Q, scene.center_array, scene.radius, frame=scene.frame, check_limits=False)
    return d.min(axis=-1)  # (N, 7 capsules) -> (N,); negative = inside the ball


def drive(objective, k1):
    """One run of the line on a fresh simulated Baxter, recording the ball distance."""
    ctl = Controller(arm, objective=objective, k1=k1, kp=5.0, ko=5.0, dt=0.01)
    return run(SimulatedBaxter({"left": q0}), ctl, line, obstacle_distance=ball_distance)


# 1. uncontrolled: the forearm enters the ball
plain = drive(None, 0.0)
hit = int(np.flatnonzero(plain.obstacle_distance < 0)[0])  # the first sample in contact
print(
    f"k1 = 0: first contact at t = {plain.t[hit]:.2f} s, min distance = {plain.min_obstacle_distance:+.4f} m"
)

# 2. teach theta_r at the contact: same hand pose, 0.12 m clear of the ball
taught = teach_posture(
    arm, plain.q[hit], scene.center_array, scene.radius, clearance=scene.teach_clearance, frame=scene.frame
)
assert taught.success, taught.message
theta_r = taught.theta_r
print(f"taught theta_r (deg) = {np.round(np.degrees(theta_r), 1).tolist()}")
print(f"  distance at theta_r = {ball_distance(arm, theta_r[None])[0]:+.4f} m")

# 3. controlled: xi = -(q - theta_r) in the null space keeps the arm clear
ctl_run = drive(Posture(theta_r), scene.k1)
print(
    f"k1 = {scene.k1:g}: min distance = {ctl_run.min_obstacle_distance:+.4f} m, "
    f"max path error = {1e3 * ctl_run.max_position_error:.3f} mm"
)

assert plain.min_obstacle_distance < 0  # without the null-space term a link hits the ball
assert ctl_run.min_obstacle_distance > 0  # with the taught posture it stays clear
assert ctl_run.stats["ok"], ctl_run.stats["reason"]  # and the hand stays on the line
