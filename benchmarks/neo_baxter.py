"""NEO (Haviland & Corke, RA-L 2021) on Baxter's left arm, run through the Robotics Toolbox's code.

What the Robotics Toolbox for Python (``roboticstoolbox-python``, the ``bench`` extra) has and what
this module adds, found by reading its source (rtb 1.5.0, spatialgeometry 1.4.2):

* rtb's only Baxter is ``rtb.models.DH.Baxter``: a standard-DH ``DHRobot`` with the numbers of
  Ju et al. (2015) and no collision shapes, so it is neither our kinematics nor collidable. We build
  an rtb ``Robot`` from rtb's own ``ETS``/``Link`` classes with our modified-DH table
  (``robots/baxter/data.py``): base = ``T_body_base`` (rtb's world is our body frame {B}), one
  ``Link`` per joint, the hand frame {7} as its end (FK equal to ours to 1e-15, checked in
  tests/test_bench_neo.py).
* Link collision shapes: spatialgeometry has no capsule, so each of our capsules (the URDF's
  collision radii, ``geometry/capsules.py``) is given to rtb as its exact union, a ``Cylinder``
  plus a ``Sphere`` at each end, attached to the link that carries it. The shoulder column o0 -> o1
  never moves (no joint moves it) and is left out. The wrist capsule o5 -> w2 spans two links (w2
  moves with w1): it is split at o6 into o5 -> o6 (1 cm, link 5) and o6 -> w2 (link 6), which
  differs from our straight o5 -> w2 by at most 1 cm. The obstacles are ``spatialgeometry.Sphere``.
* Closest points: spatialgeometry 1.4.2's ``CollisionShape.closest_point`` calls coal (signed
  distance), not pybullet (not installed; not needed). The distances equal ours to 1e-12 (test).
* The QP is NEO's, as in rtb's ``examples/neo.py``: ``Q = diag(Y I_n, I_6 / e)``, the equality
  ``[J_e  I_6] [qdot; s] = v_e``, ``joint_velocity_damper(ps=0.05, pi=0.9)``,
  ``link_collision_damper(sphere, q, di=0.3, ds=0.05, xi=1.0)`` per sphere, the linear term
  ``-jacobm(q)`` (manipulability), bounds +-qdlim on qdot (the arm's speed caps) and +-10 on the
  slack, solved by ``qpsolvers.solve_qp`` (quadprog by default). Only the task changes: NEO
  servos to a goal with ``p_servo``; here v_e is the path's feed-forward plus the same error
  feedback as our controllers (H1 = 5 /s on position and orientation) in the end-effector frame,
  and e is the path error (NEO's sum of absolute position and rpy errors) floored at
  ``E_FLOOR`` (0 at the start would divide by zero).
* A finding: rtb 1.5's ``link_collision_damper`` multiplies the world-frame normal by
  ``jacobe(q, end=link, tool=shape.T)``, the Jacobian of the *shape's origin* expressed in the
  *shape's own frame*. Its rows are therefore not ``n^T J_p`` of the closest point in one frame:
  against finite differences of coal's distance they are wrong in sign and size (shown in
  tests/test_bench_neo.py). ``damper="rtb"`` runs rtb's code as shipped; ``damper="world"`` runs
  the same NEO with the row NEO's paper writes, ``n^T J_p`` at the closest point in the world
  frame (rtb's ``jacob0`` and coal's closest points), which matches finite differences.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import qpsolvers
import roboticstoolbox as rtb
import spatialgeometry as sg
import spatialmath as sm
from numpy.typing import NDArray
from roboticstoolbox import ET, ETS, Link

from baxter_redundancy.experiments.avoidance import KO, KP, AvoidanceScene, StepFn
from baxter_redundancy.geometry import link_capsules
from baxter_redundancy.kinematics.so3 import so3_log
from baxter_redundancy.kinematics.transforms import to_body
from baxter_redundancy.loop.trajectory import Trajectory
from baxter_redundancy.robots.arm import Arm
from baxter_redundancy.robots.baxter import data as D

Y = 0.01  # NEO's joint-velocity weight (examples/neo.py)
PS, PI = 0.05, 0.9  # rad: NEO's joint damper (examples/neo.py)
DI, DS, XI = 0.3, 0.05, 1.0  # m, m, 1: NEO's collision damper (examples/neo.py)
SLACK_BOUND = 10.0  # NEO's bound on the slack (examples/neo.py)
E_FLOOR = 1e-3  # the path error below which the slack weight 1/e stops growing


def _local_segment_pose(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """A pose at the midpoint of a -> b with z along it, and its length."""
    z = b - a
    length = float(np.linalg.norm(z))
    z = z / length
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, np.cross(z, x), z, 0.5 * (a + b)
    return T, length


def baxter_robot(arm: Arm) -> rtb.Robot:
    """An rtb ``Robot`` of ``arm`` (our modified DH, world = {B}) with capsule collision shapes."""
    links = [Link(ETS(ET.SE3(sm.SE3(arm.T_body_base, check=False))), name="base", parent=None)]
    for i in range(arm.n):
        e = ETS()
        if i > 0:
            e = e * ET.tz(D.DH_D[i - 1])
        e = e * ET.Rx(D.DH_ALPHA[i]) * ET.tx(D.DH_A[i])
        if D.DH_OFFSET[i]:
            e = e * ET.Rz(D.DH_OFFSET[i])
        e = e * ET.Rz()
        links.append(Link(e, name=f"link{i + 1}", parent=links[-1], qlim=[arm.lower[i], arm.upper[i]]))
    end = ETS(ET.tz(D.DH_D[arm.n - 1])) * ET.SE3(sm.SE3(arm.T_flange_tool, check=False))
    links.append(Link(end, name="tool", parent=links[-1]))
    robot = rtb.Robot(links, name=f"baxter_{arm.name}")
    robot.qdlim = np.array(arm.velocity_limits)
    # capsule end points at a reference posture, expressed in the frame of the link carrying them
    q = np.array(arm.pose("thesis_start"))
    caps = link_capsules(arm, q, frame="body")
    o6 = to_body(arm.T_body_base, arm.frames(q)[6, :3, 3])
    segments = {
        1: [(caps.a[1], caps.b[1], caps.radius[1])],  # shoulder_offset
        2: [(caps.a[2], caps.b[2], caps.radius[2])],  # upper_arm
        3: [(caps.a[3], caps.b[3], caps.radius[3])],  # elbow
        4: [(caps.a[4], caps.b[4], caps.radius[4])],  # forearm
        5: [(caps.a[5], o6, caps.radius[5])],  # wrist, o5 -> o6
        6: [(o6, caps.b[5], caps.radius[5])],  # wrist, o6 -> w2
        7: [(caps.a[6], caps.b[6], caps.radius[6])],  # hand
    }
    for li, segs in segments.items():
        link = robot.links[li]
        inv = np.linalg.inv(robot.fkine(q, end=link).A)
        shapes: list[Any] = []
        for a, b, r in segs:
            al, bl = (inv @ np.r_[a, 1.0])[:3], (inv @ np.r_[b, 1.0])[:3]
            P, length = _local_segment_pose(al, bl)
            shapes += [
                sg.Cylinder(float(r), length, pose=sm.SE3(P, check=False)),
                sg.Sphere(float(r), pose=sm.SE3.Trans(al)),
                sg.Sphere(float(r), pose=sm.SE3.Trans(bl)),
            ]
        link.collision = shapes
    return robot


def set_configuration(robot: rtb.Robot, q: NDArray[np.float64]) -> None:
    """Set q and bring every collision shape's world pose up to date (Swift does this in NEO's example)."""
    robot.q = q
    robot._update_link_tf(q)
    robot.update()


def obstacles(scene: AvoidanceScene) -> list[sg.Sphere]:
    """The scene's spheres as spatialgeometry shapes (fixed: v = 0)."""
    out = []
    for c, R in zip(scene.centers, scene.radii, strict=True):
        s = sg.Sphere(float(R), pose=sm.SE3.Trans(c))
        s.v = np.zeros(6)
        out.append(s)
    return out


def world_collision_damper(
    robot: rtb.Robot, shape: sg.Sphere, q: NDArray[np.float64], ds: float = DS
) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
    """NEO's damper row with n^T J_p at the closest point, world frame (see the module docstring)."""
    rows, rhs = [], []
    for link in robot.links[1 : robot.n + 1]:
        for col in link.collision:
            d, p_link, p_obs = col.closest_point(shape, DI)
            if d is None:
                continue
            n = (p_obs - p_link) / d if abs(d) > 1e-12 else np.zeros(3)
            J0 = robot.jacob0(q, end=link)  # (6, j) at the link frame's origin, world frame
            o = robot.fkine(q, end=link).A[:3, 3]
            Jp = J0[:3] - np.cross(p_link - o, J0[3:].T).T  # v_p = v_o + omega x (p - o)
            row = np.zeros(robot.n)
            row[: Jp.shape[1]] = n @ Jp
            rows.append(row)
            rhs.append(XI * (d - ds) / (DI - ds) + n @ np.asarray(shape.v)[:3])
    if not rows:
        return None, None
    return np.array(rows), np.array(rhs)


def neo(
    solver: str = "quadprog", damper: Literal["rtb", "world"] = "rtb", ds: float | None = None
) -> Any:  # a MethodFactory of experiments/avoidance.py
    """NEO as a method of the avoidance benchmark (``factory(arm, scene, trajectory, dt)``).

    Args:
        solver: the qpsolvers solver. damper: ``"rtb"`` (rtb's link_collision_damper) or
            ``"world"`` (:func:`world_collision_damper`). ds: the damper's stopping distance (m);
            None: NEO's example value ``DS``.
    """
    d_s = DS if ds is None else float(ds)

    def factory(arm: Arm, scene: AvoidanceScene, traj: Trajectory, dt: float) -> StepFn:
        robot = baxter_robot(arm)
        shapes = obstacles(scene)
        n = arm.n
        steps = round(traj.duration / dt)
        ref = traj.sample(np.arange(steps + 1) * dt)
        Rb = arm.T_body_base[:3, :3]
        p_des = to_body(arm.T_body_base, ref.p)  # (N, 3) in {B}
        R_des = Rb @ ref.R
        v_des, w_des = ref.v @ Rb.T, ref.omega @ Rb.T
        vmax = np.array(arm.velocity_limits)
        lb = -np.r_[vmax, SLACK_BOUND * np.ones(6)]
        ub = np.r_[vmax, SLACK_BOUND * np.ones(6)]
        start, end = robot.links[1], robot.links[n]

        def step(q: NDArray[np.float64], k: int) -> NDArray[np.float64]:
            set_configuration(robot, q)
            Te = robot.fkine(q).A
            R = Te[:3, :3]
            ep = p_des[k] - Te[:3, 3]
            eo = so3_log(R_des[k] @ R.T)
            v = np.r_[R.T @ (v_des[k] + KP * ep), R.T @ (w_des[k] + KO * eo)]  # end-effector frame
            e = max(float(np.abs(ep).sum() + np.abs(eo).sum()), E_FLOOR)
            Q = np.eye(n + 6)
            Q[:n, :n] *= Y
            Q[n:, n:] = (1.0 / e) * np.eye(6)
            Aeq = np.c_[robot.jacobe(q), np.eye(6)]
            Ain = np.zeros((n + 6, n + 6))
            bin_ = np.zeros(n + 6)
            Ain[:n, :n], bin_[:n] = robot.joint_velocity_damper(q, PS, PI, n)
            for s in shapes:
                if damper == "rtb":
                    cA, cb = robot.link_collision_damper(s, q, DI, d_s, XI, start=start, end=end)
                else:
                    cA, cb = world_collision_damper(robot, s, q, d_s)
                if cA is not None and cb is not None:
                    Ain = np.r_[Ain, np.c_[cA, np.zeros((cA.shape[0], 6))]]
                    bin_ = np.r_[bin_, cb]
            c = np.r_[-robot.jacobm(q).reshape((n,)), np.zeros(6)]
            x = qpsolvers.solve_qp(Q, c, Ain, bin_, Aeq, v, lb=lb, ub=ub, solver=solver)
            if x is None:  # the QP failed: a safe stop (scored as any other command)
                return np.zeros(n)
            return np.asarray(x[:n])

        return step

    return factory
