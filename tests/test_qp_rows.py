"""The QP resolver's compiled rows (``control._pair_kernels.qp_rows``) against the dampers' own rows, bit for bit.

The default QP (``Controller(resolver="qp", proximity=ProximityModel(...))``: an obstacle and a
self-collision damper on one model) takes every damper's rows and DAQP's bounds from one compiled call
into buffers it keeps. Here: the rows equal the stacked ``CollisionDamper.inequalities`` exactly
(same order, same arithmetic), the bounds equal those ``qp._daqp`` builds, each damper's clearance is
set as its own evaluation sets it, and the commands equal those of the Python rows path exactly.
"""

from __future__ import annotations

import numpy as np

import baxter_redundancy as br
from baxter_redundancy.control import Controller, pack_reference
from baxter_redundancy.control.resolvers import N_DIAG
from baxter_redundancy.control.resolvers import qp as qpmod
from baxter_redundancy.geometry import Obstacle, ProximityModel, Scene, Sphere, link_capsules

LEFT, RIGHT = br.baxter.left_arm(), br.baxter.right_arm()
N = LEFT.n
Q0 = LEFT.pose("thesis_start")
QR = RIGHT.pose("thesis_start")


def _model() -> ProximityModel:
    caps = link_capsules(LEFT, Q0, frame="body")
    elbow = caps.b[2]
    scene = Scene(
        [
            Obstacle("ball", Sphere(elbow + [0.0, 0.1, 0.08], 0.06)),
            Obstacle("moving", Sphere(elbow - [0.0, 0.25, 0.0], 0.05), velocity=[0.0, 0.2, 0.0]),
        ]
    )
    return ProximityModel(LEFT, scene, other_arm=RIGHT)


def _ref(q: np.ndarray) -> np.ndarray:
    T = LEFT.fk(q)
    return pack_reference(T[:3, 3] + [0.0, 0.01, 0.0], T[:3, :3], [0.0, 0.05, 0.0], [0.0, 0.0, 0.0])


def test_compiled_rows_are_the_dampers_rows_and_daqps_bounds() -> None:
    ctl = Controller(LEFT, resolver="qp", proximity=_model(), d_s=0.02, predict=None)
    R = ctl.resolver
    assert R._rows_fast is not None  # the default setup takes the compiled rows
    rng = np.random.default_rng(3)
    out = np.empty(N + N_DIAG)
    seen = 0
    for k in range(60):
        q = np.ascontiguousarray(np.clip(Q0 + rng.normal(scale=0.3, size=N), LEFT.lower, LEFT.upper))
        t = 0.05 * k
        ctl.observe(t, (QR + 0.2 * rng.normal(size=N), rng.normal(scale=0.3, size=N)))
        ctl.step_into(q, _ref(q), out)
        fast = R._fast_rows(q)
        assert fast is not None
        G, h, clear, m = fast
        clears = [lim.clearance for lim in R.rows]
        Gs, hs = zip(*(lim.inequalities(LEFT, q, R.params.prev, R.params.dt) for lim in R.rows), strict=True)
        np.testing.assert_array_equal(G, np.concatenate(Gs).reshape(-1, N))
        np.testing.assert_array_equal(h, np.concatenate(hs))
        assert clears == [lim.clearance for lim in R.rows] and clear == min(clears)
        bu = np.concatenate([np.minimum(R._hi, qpmod.BIG), np.minimum(h, qpmod.BIG)])
        bl = np.concatenate([np.maximum(R._lo, -qpmod.BIG), np.full(m, -qpmod.BIG)])
        np.testing.assert_array_equal(R._bu[: N + m], bu)
        np.testing.assert_array_equal(R._bl[: N + m], bl)
        seen += m
    assert seen > 60  # rows on most states


def test_compiled_rows_give_the_python_paths_commands_exactly() -> None:
    model = _model()
    fast = Controller(LEFT, resolver="qp", proximity=model, d_s=0.02, predict=None)
    slow = Controller(LEFT, resolver="qp", proximity=model, d_s=0.02, predict=None)
    slow.resolver._rows_fast = None  # the Python rows path (the dampers' inequalities, qp._daqp)
    q = Q0.copy()
    ref = _ref(Q0)
    a, b = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    for k in range(120):
        other = (QR + 0.1 * np.sin(0.01 * k), np.full(N, 0.1 * np.cos(0.01 * k)))
        for ctl in (fast, slow):
            ctl.observe(0.01 * k, other)
        fast.step_into(q, ref, a)
        slow.step_into(q, ref, b)
        np.testing.assert_array_equal(a, b)
        q = q + 0.01 * a[:N]
    fast.resolver.rows[0].observe(1.0)  # one damper observed on its own: the Python path, same rows
    assert fast.resolver._fast_rows(q) is None


def test_infeasible_steps_fall_back_as_on_the_python_path() -> None:
    """States where the acceleration bound cannot stop in time (random previous commands up to 90 % of
    the speed caps beside a ball): the compiled path's fallback gives the Python path's command."""
    model = _model()
    fast = Controller(LEFT, resolver="qp", proximity=model, d_s=0.02, predict=None)
    slow = Controller(LEFT, resolver="qp", proximity=model, d_s=0.02, predict=None)
    slow.resolver._assemble = slow.resolver._rows_fast = None  # the Python path
    rng = np.random.default_rng(1)
    vmax = np.asarray(LEFT.velocity_limits)
    a, b = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    outcomes = set()
    for _ in range(80):
        q = np.ascontiguousarray(np.clip(Q0 + rng.normal(scale=0.15, size=N), LEFT.lower, LEFT.upper))
        T = LEFT.fk(q)
        ref = pack_reference(T[:3, 3] + rng.normal(scale=0.01, size=3), T[:3, :3], rng.normal(scale=0.1, size=3),
                             [0.0, 0.0, 0.0])  # fmt: skip
        prev = rng.uniform(-0.9, 0.9, N) * vmax
        for ctl in (fast, slow):
            ctl.reset(prev)
            ctl.observe(0.0, (QR, np.zeros(N)))
        fast.step_into(q, ref, a)
        slow.step_into(q, ref, b)
        np.testing.assert_array_equal(a, b)
        assert (fast.resolver.last_status, fast.resolver.last_outcome) == (
            slow.resolver.last_status,
            slow.resolver.last_outcome,
        )
        outcomes.add(fast.resolver.last_outcome)
    assert qpmod.SOLVED_STEP in outcomes and len(outcomes) > 1  # solved and fallen-back steps both seen
