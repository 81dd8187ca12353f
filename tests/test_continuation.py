"""The one self-motion walker (kinematics/continuation.py): its stop and its joint limits."""

from __future__ import annotations

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.analysis.selfmotion import trace_self_motion
from baxter_redundancy.kinematics.continuation import walk_self_motion
from baxter_redundancy.kinematics.manipulability import null_direction
from baxter_redundancy.kinematics.so3 import pose_error

ARM = br.baxter.left_arm()


def test_the_walker_stops_where_asked_and_holds_the_pose() -> None:
    q0 = ARM.pose("neutral")
    T = np.ascontiguousarray(ARM.fk(q0))
    t0 = null_direction(ARM.jacobian(q0))[0]
    seen: list[np.ndarray] = []

    def third(q: np.ndarray) -> bool:
        seen.append(q)
        return len(seen) == 3

    out, why = walk_self_motion(ARM, T, q0, t0, 0.02, 1e-5, 100, 1e-10, True, stop=third)
    assert why == "stop" and len(out) == 3 and out[-1] is seen[-1]
    # the same first three postures as the trace that walks the same way without a stop
    free, _ = walk_self_motion(ARM, T, q0, t0, 0.02, 1e-5, 3, 1e-10, True)
    np.testing.assert_array_equal(np.array(out), np.array(free))
    for q in out:
        assert np.abs(pose_error(T, ARM.fk(q))).max() < 1e-9


def test_the_walker_stays_inside_the_limits_it_is_given() -> None:
    q0 = ARM.pose("neutral")
    T = np.ascontiguousarray(ARM.fk(q0))
    t0 = null_direction(ARM.jacobian(q0))[0]
    lo, hi = q0 - 0.1, q0 + 0.1  # a box around the start that the self-motion must leave
    out, why = walk_self_motion(ARM, T, q0, t0, 0.02, 1e-5, 1000, 1e-10, False, lower=lo, upper=hi)
    assert why.startswith("limit ")
    Q = np.array(out)
    assert len(Q) > 0 and np.all(Q >= lo) and np.all(Q <= hi)
    # the trace through q0 walks further: only the given box stopped this walk
    assert (
        trace_self_motion(ARM, q0).length > np.linalg.norm(np.diff(np.vstack([q0, Q]), axis=0), axis=1).sum()
    )
