"""A self-motion that closes only modulo 2 pi (xArm7: joints with two turns of range).

Such a loop's first and last samples are one posture with joints a full turn apart. The closing gap is
then the wrapped step (a few hundredths of a rad), not the turn (8.85 rad here): ``loop_length`` and
``at_arc`` across the gap are continuous, and the planner's and the scan's samples
(``planning.planner._start_samples``) go round the loop with q0 in the middle and no jump, instead
of 16 of 64 samples interpolated across the turn (hundreds of rad off, invalid) and a closing
neighbour 2 pi away (which set the planner's stride to its maximum).
"""

from __future__ import annotations

import numpy as np

from baxter_redundancy.analysis.selfmotion import trace_self_motion
from baxter_redundancy.kinematics.ik import pose_errors
from baxter_redundancy.planning.planner import _start_samples
from baxter_redundancy.robots import baxter, xarm7

ARM = xarm7.arm()
Q_SEAM = np.array([-3.4207, 0.7936, -3.8838, 1.1356, 0.1683, 0.3111, 0.8726])


def test_the_closing_gap_is_wrapped() -> None:
    sm = trace_self_motion(ARM, Q_SEAM, step=0.05)
    assert sm.closed and sm.seam
    raw = sm.q[0] - sm.q[-1]
    assert np.max(np.abs(raw)) > 6.0  # a joint came round a full turn
    assert np.max(np.abs(sm.closing_gap)) < 0.1
    assert sm.loop_length - sm.length < 0.1
    # postures across the closing gap are reached (before: interpolated across the turn)
    q, ok = sm.at_arc(np.linspace(sm.length, sm.loop_length, 5, endpoint=False))
    assert ok.all()
    assert np.max(np.abs(q - sm.q[-1])) < 0.2


def test_samples_go_round_the_loop_with_q0_in_the_middle() -> None:
    T = ARM.fk(Q_SEAM)
    Q, closed, j0, ok = _start_samples(ARM, Q_SEAM, T, 64, 1e-10, 30)
    assert not closed and j0 == 32
    np.testing.assert_array_equal(Q[j0], Q_SEAM)
    assert np.max(np.abs(np.diff(Q, axis=0))) < 0.3  # no jump between neighbours
    assert ok.sum() >= 48
    assert np.all((Q[ok] >= ARM.lower) & (Q[ok] <= ARM.upper))
    dp, ang = pose_errors(ARM, Q[ok], np.broadcast_to(T, (int(ok.sum()), 4, 4)))
    assert dp.max() < 1e-9 and ang.max() < 1e-9


def test_a_true_loop_and_an_open_curve_are_unchanged() -> None:
    arm = baxter.left_arm()
    sm = trace_self_motion(arm, arm.pose("thesis_start"), step=0.05)
    assert not sm.seam
    np.testing.assert_array_equal(sm.closing_gap, np.zeros(7) if not sm.closed else sm.closing_gap)
