"""The closed-form step held at one posture settles on one command (no 2-cycle of the saturation).

Before the pulled-back retry of ``control.resolvers._step.saturate``, Sawyer held at its default
start (the control benchmark's state) alternated from step to step between the task alone (the null
motion dropped by SNS, K1 = 0) and the task with a scaled null motion, the acceleration bound's width
apart: the command chattered and SNS ran on every other step (5.7x Baxter's step time). A joint whose
task part lay outside its acceleration box let the null motion run past the box's other side, so
SNS found nothing and dropped it.
"""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy.control import Controller, Manipulability, pack_reference
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.sim.robot import start_pose


@pytest.mark.parametrize("name", ["baxter", "panda", "iiwa14", "xarm7", "sawyer"])
def test_held_step_settles_with_the_null_motion(name: str) -> None:
    arm = br.robots.load(name)
    q = np.ascontiguousarray(start_pose(arm) + 0.05)  # benchmarks/bench_control.py's state
    T = arm.fk(q)
    ref = pack_reference(T[:3, 3] + [0.001, -0.002, 0.001], T[:3, :3], [0.0, 0.1, 0.0], [0.0, 0.0, 0.05])
    ctl = Controller(arm, Manipulability(), k1=20.0, dt=0.001)
    out = np.empty(arm.n + B.N_DIAG)
    vmax = np.asarray(arm.velocity_limits)
    for _ in range(400):  # from rest: 250 steps reach any speed under the default acceleration bound
        ctl.step_into(q, ref, out)
    cmds, k1 = [], []
    for _ in range(50):
        ctl.step_into(q, ref, out)
        cmds.append(out[: arm.n].copy())
        k1.append(out[arm.n + B.K1])
    cmds_a = np.array(cmds)
    # one command: the old 2-cycle moved joints by the acceleration bound's width (4e-3 vmax) each step
    assert np.abs(np.diff(cmds_a, axis=0)).max() <= 1e-9 * vmax.max()
    assert min(k1) > 1.0  # the null motion is kept on every step (it was dropped on every other one)
    assert out[arm.n + B.FALLBACK] == 0.0
