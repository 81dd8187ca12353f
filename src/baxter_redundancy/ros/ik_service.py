"""Baxter's IK service (``ExternalTools/<side>/PositionKinematicsNode/IKService``) answered by our IK.

``baxter_core_msgs/SolvePositionIK``: for each requested endpoint pose (``geometry_msgs/PoseStamped``
in Baxter's ``base`` frame) the joint angles that put the arm's endpoint (the mounted tool, the
frame ``endpoint_state`` reports) there, by :meth:`~baxter_redundancy.robots.Arm.ik` (position and
orientation, within 1e-6 m and 1e-6 rad), with the robot's seed modes:

* ``SEED_USER`` (1): the request's ``seed_angles[i]`` (a ``JointState`` naming the arm's 7 joints);
* ``SEED_CURRENT`` (2): the arm's current joint angles;
* ``SEED_NS_MAP`` (3): the robot seeds from its "null-space setpoints"; here: the ``neutral`` pose,
  then seeded random restarts (a fixed seed: the same request gets the same answer);
* ``SEED_AUTO`` (0, the default): user (when given), current, then null-space, until one is valid.

One solve per seed from the seed alone (no restarts) for user and current, so the answer stays
near the seed, as the robot's does. The response, per pose: ``joints[i]`` (the arm's joint names
and the solution; empty when none was found: our choice), ``isValid[i]`` and ``result_type[i]``
(the seed type that gave the solution, or ``RESULT_INVALID`` = 0). A pose in a frame other than
``base`` (or empty), or one that is not finite or has a zero quaternion, is invalid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baxter_redundancy.errors import BaxterRedundancyError
from baxter_redundancy.robots.arm import Arm

SEED_AUTO, SEED_USER, SEED_CURRENT, SEED_NS_MAP = 0, 1, 2, 3  # SolvePositionIK.srv
RESULT_INVALID = 0
FRAMES = ("base", "/base", "")  # Baxter's base frame (the URDF's `base`); empty: base (our choice)
NS_RESTARTS = 50  # random restarts of the null-space seed (seeded)
NS_RNG = 0  # their seed


def quaternion_matrix(x: float, y: float, z: float, w: float) -> NDArray[np.float64] | None:
    """The rotation (3, 3) of a quaternion (normalised), or None if it is zero or not finite."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(n) or n < 1e-9:
        return None
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _pose(ps: dict[str, Any]) -> NDArray[np.float64] | None:
    frame = str(ps.get("header", {}).get("frame_id", ""))
    if frame not in FRAMES:
        return None
    p, o = ps.get("pose", {}).get("position", {}), ps.get("pose", {}).get("orientation", {})
    try:
        xyz = [float(p.get(k, 0.0)) for k in "xyz"]
        R = quaternion_matrix(*(float(o.get(k, 0.0)) for k in "xyzw"))
    except (TypeError, ValueError):
        return None
    if R is None or not all(math.isfinite(v) for v in xyz):
        return None
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, xyz
    return T


def _neutral(arm: Arm) -> NDArray[np.float64] | None:
    try:
        return arm.pose("neutral")
    except BaxterRedundancyError:  # an arm without named poses: mid-range
        return None


def _user_seed(arm: Arm, seeds: list[Any], i: int) -> NDArray[np.float64] | None:
    if i >= len(seeds):
        return None
    js = seeds[i]
    names, pos = list(js.get("name", ())), list(js.get("position", ()))
    if len(names) != len(pos) or not set(arm.joint_names) <= set(names):
        return None
    q = np.array([float(pos[names.index(n)]) for n in arm.joint_names])
    return q if np.all(np.isfinite(q)) else None


def solve_position_ik(arm: Arm, request: dict[str, Any], current: NDArray[np.float64]) -> dict[str, Any]:
    """Answer a ``SolvePositionIK`` request (plain data) for ``arm`` at its angles ``current`` (7,).

    Returns:
        The response fields ``joints``, ``isValid``, ``result_type`` (one entry per pose).
    """
    mode = int(request.get("seed_mode", SEED_AUTO))
    seeds = list(request.get("seed_angles", ()))
    joints: list[dict[str, Any]] = []
    valid: list[bool] = []
    kinds: list[int] = []
    for i, ps in enumerate(request.get("pose_stamp", ())):
        T = _pose(ps)
        user = _user_seed(arm, seeds, i)
        order = {
            SEED_AUTO: ([SEED_USER] if user is not None else []) + [SEED_CURRENT, SEED_NS_MAP],
            SEED_USER: [SEED_USER] if user is not None else [],
            SEED_CURRENT: [SEED_CURRENT],
            SEED_NS_MAP: [SEED_NS_MAP],
        }.get(mode, [])
        found: tuple[int, NDArray[np.float64]] | None = None
        for kind in order if T is not None else []:
            if kind == SEED_NS_MAP:
                seed, extra = _neutral(arm), {"max_restarts": NS_RESTARTS, "rng": NS_RNG}
            else:
                seed, extra = (user if kind == SEED_USER else current), {"max_restarts": 0}
            try:
                res = arm.ik(T, seed=seed, frame="body", **extra)
            except BaxterRedundancyError:
                break
            if res.success:
                found = (kind, res.q)
                break
        if found is None:
            joints.append({"name": [], "position": []})
            valid.append(False)
            kinds.append(RESULT_INVALID)
        else:
            joints.append({"name": list(arm.joint_names), "position": [float(v) for v in found[1]]})
            valid.append(True)
            kinds.append(found[0])
    return {"joints": joints, "isValid": valid, "result_type": bytes(kinds)}
