"""The compiled users of a ProximityModel's pairs (control/_pair_kernels.py, _resolver_kernels.mk_pairs_step) against numpy.

The clearance soft-min, the dampers' pairs and rows and the Maciejewski-Klein step are compiled on a
real ``geometry.ProximityModel`` and fall back to the Python reference on any other (duck-typed) model.
Here both are compared on random states of a model with every pair kind (scene obstacles, one of them
moving, Baxter's body, own links, the other arm moving): the soft-min and the rows with a straightforward
numpy formula from ``ProximityModel.compute``, the controllers' commands step by step with the same
controller on a duck-typed wrapper of the same model (the Python path), to 1e-12 rad/s.
"""

from __future__ import annotations

import numpy as np
import pytest

import baxter_redundancy as br
from baxter_redundancy import testing
from baxter_redundancy.control import Clearance, Controller, _pair_kernels, pack_reference
from baxter_redundancy.control.limits import ObstacleDamper, SelfCollisionDamper
from baxter_redundancy.control.resolvers import N_DIAG
from baxter_redundancy.control.resolvers import buffer as B
from baxter_redundancy.errors import InputError
from baxter_redundancy.geometry import Box, Capsule, Obstacle, ProximityModel, Scene, Sphere, link_capsules

LEFT, RIGHT = br.baxter.left_arm(), br.baxter.right_arm()
N = LEFT.n
Q0 = LEFT.pose("thesis_start")
QR = RIGHT.pose("thesis_start")


def _scene() -> Scene:
    caps = link_capsules(LEFT, Q0, frame="body")
    elbow, wrist = caps.b[2], caps.b[4]
    return Scene(
        [
            Obstacle("ball", Sphere(elbow + [0.0, 0.1, 0.08], 0.06)),
            Obstacle("moving", Sphere(elbow - [0.0, 0.25, 0.0], 0.05), velocity=[0.0, 0.2, 0.0]),
            Obstacle("bar", Capsule(wrist + [0.1, 0.0, -0.15], wrist + [-0.1, 0.05, -0.15], 0.03)),
            Obstacle("box", Box(elbow + [0.0, 0.0, -0.25], [0.05, 0.08, 0.04])),
        ]
    )


def _model(other: bool = True) -> ProximityModel:
    return ProximityModel(LEFT, _scene(), other_arm=RIGHT if other else None, influence=0.3)


class DuckModel:
    """The same model seen through ``compute`` only (not a ProximityModel): the Python reference path."""

    def __init__(self, model: ProximityModel) -> None:
        self.model, self.influence, self.calls = model, model.influence, 0

    def compute(self, q, t=0.0, q_other=None, qdot_other=None):
        self.calls += 1
        return self.model.compute(q, t, q_other, qdot_other)


def _states(k: int, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(k):
        q = np.clip(Q0 + rng.normal(scale=0.25, size=N), LEFT.lower, LEFT.upper)
        qo = np.clip(QR + rng.normal(scale=0.25, size=N), RIGHT.lower, RIGHT.upper)
        yield q, float(rng.uniform(0.0, 2.0)), qo, rng.normal(scale=0.5, size=N)


def _soft_min(prox, beta: float, D: float, kinds) -> tuple[float, np.ndarray]:
    d, g = prox.d, prox.grad
    if kinds is not None:
        sel = np.isin(prox.kind, kinds)
        d, g = d[sel], g[sel]
    u = np.minimum(beta * (D - d), 700.0)
    e = np.expm1(u)
    S = 1.0 + np.sum(e - u)
    return D - np.log(S) / beta, ((e / S) @ g if d.size else np.zeros(N))


def _compiled_clearance(obj: Clearance, q: np.ndarray, weight: float = 1.0) -> np.ndarray:
    out = np.zeros(N + 1)
    obj.add_to(LEFT, np.ascontiguousarray(q), weight, out)
    return out


@pytest.mark.parametrize("kinds", [None, (0,), (1, 2, 3)])
def test_compiled_clearance_is_the_numpy_soft_min(kinds) -> None:
    model = _model()
    obj = Clearance(model, beta=50.0, kinds=kinds)
    seen = 0
    for q, t, qo, qdo in _states(60, 1):
        obj.observe(t, (qo, qdo))
        prox = model.compute(q, t, qo, qdo)
        val, grad = _soft_min(prox, 50.0, 0.3, kinds)
        out = _compiled_clearance(obj, q, 0.7)
        np.testing.assert_allclose(out[:N], 0.7 * grad, rtol=0.0, atol=1e-12)
        assert out[N] == pytest.approx(0.7 * val, abs=1e-12)
        ref_val, ref_grad = obj._one(LEFT, q)  # the documented Python fallback agrees too
        assert out[N] == pytest.approx(0.7 * ref_val, abs=1e-12)
        np.testing.assert_allclose(out[:N], 0.7 * ref_grad, rtol=0.0, atol=1e-12)
        seen += int(prox.d.size > 3)
    assert seen > 30  # most states have several pairs within the influence


def test_compiled_clearance_gradient_is_the_derivative_of_its_value() -> None:
    model = _model(other=False)
    obj = Clearance(model, beta=50.0)
    qs = np.array([q for q, *_ in _states(10, 2)])

    def value(Q):
        return np.array([_compiled_clearance(obj, x)[N] for x in Q.reshape(-1, N)]).reshape(Q.shape[:-1])

    fd = testing.numjac(value, qs)  # (10, 7)
    grad = np.array([_compiled_clearance(obj, x)[:N] for x in qs])
    assert np.abs(grad).max() > 0.05
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("cls", [ObstacleDamper, SelfCollisionDamper])
def test_compiled_damper_pairs_and_rows_are_numpy_selections(cls) -> None:
    model = _model()
    dmp = cls(model, d_i=0.25, d_s=0.02, xi=0.8)
    rows = 0
    for q, t, qo, qdo in _states(40, 3):
        dmp.observe(t, (qo, qdo))
        prox = model.compute(q, t, qo, qdo)
        mine = np.isin(prox.kind, dmp.kinds)
        sel = mine & (prox.d < 0.25)
        d, g, ddt = dmp.pairs(LEFT, q)
        np.testing.assert_array_equal(d, prox.d[sel])
        np.testing.assert_array_equal(g, prox.grad[sel])
        np.testing.assert_array_equal(ddt, prox.ddt[sel])
        assert dmp.clearance == (prox.d[mine].min() if mine.any() else np.inf)
        G, h = dmp.inequalities(LEFT, q, np.zeros(N), 0.01)
        np.testing.assert_array_equal(G, -prox.grad[sel])
        h_ref = 0.8 * np.maximum(prox.d[sel] - 0.02, 0.0) / (0.25 - 0.02) + prox.ddt[sel]
        np.testing.assert_allclose(h, h_ref, rtol=0.0, atol=1e-15)
        rows += len(h)
    assert rows > 40


def _hold_ref(q):
    T = LEFT.fk(q)
    return pack_reference(T[:3, 3], T[:3, :3], [0.0, 0.03, -0.02], [0.0, 0.0, 0.0])


CASES = [
    ("closed_form", True),
    ("mk", False),
    ("mk", True),
    ("qp", False),
    ("qp", True),
]


@pytest.mark.parametrize(("resolver", "clearance"), CASES)
def test_compiled_commands_equal_the_python_path(resolver: str, clearance: bool) -> None:
    model = _model()
    duck = DuckModel(_model())

    def make(prox):
        kw = {} if resolver == "closed_form" else {"resolver": resolver, "proximity": prox, "d_s": 0.02}
        if resolver == "qp":  # the predictive rows have one (Python) path and need the model's scene,
            kw["predict"] = None  # which the duck does not show
        obj = Clearance(prox, beta=50.0) if clearance else None
        return Controller(LEFT, obj, k1=20.0 if clearance else 0.0, kp=5.0, ko=5.0, **kw)

    fast, slow = make(model), make(duck)
    ref = _hold_ref(Q0)
    q = Q0.copy()
    a, b = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    worst, active = 0.0, 0
    for k in range(150):
        t = 0.01 * k
        other = (QR + 0.1 * np.sin(t), np.full(N, 0.1 * np.cos(t)))
        fast.observe(t, other)
        slow.observe(t, other)
        fast.step_into(q, ref, a)
        slow.step_into(q, ref, b)
        worst = max(worst, float(np.abs(a[:N] - b[:N]).max()))
        assert a[N + B.CLEARANCE] == b[N + B.CLEARANCE] and a[N + B.SOLVER] == b[N + B.SOLVER]
        active += int(a[N + B.CLEARANCE] < 0.3)
        q = q + 0.01 * a[:N]
    assert worst <= 1e-12
    assert duck.calls >= 150 and model._key[0] == 1.0  # the slow one took the Python path, the fast one not
    if resolver != "closed_form":
        assert active > 100  # the dampers saw pairs within their influence on most steps


def test_one_geometry_call_per_state_for_every_user_of_the_model() -> None:
    model = _model(other=False)
    obj, dmp = Clearance(model), ObstacleDamper(model)
    q = Q0.copy()
    obj.observe(0.5)
    dmp.observe(0.5)
    first = _compiled_clearance(obj, q)
    d_true = model.compute(q, 0.5).d
    model._rows[:, 0] += 1.0  # the rows of this state are read, not computed again, by the damper
    d, _, _ = dmp.pairs(LEFT, q)
    kind0 = model.compute(q, 0.5).kind == 0
    np.testing.assert_array_equal(d, (d_true + 1.0)[kind0 & (d_true + 1.0 < dmp.d_i)])
    dmp.observe(0.6)  # another time: the moving obstacle moved, the rows are computed again
    d6, _, _ = dmp.pairs(LEFT, q)
    p6 = model.compute(q, 0.6)
    np.testing.assert_array_equal(d6, p6.d[(p6.kind == 0) & (p6.d < dmp.d_i)])
    np.testing.assert_array_equal(_compiled_clearance(obj, q + 0.0), first)  # back at t = 0.5: recomputed


def test_pairwise_sum_is_numpys_sum() -> None:
    rng = np.random.default_rng(4)
    for n in [*range(0, 260), 511, 1000, 1025, 4099]:
        a = rng.normal(size=n + 2) * 10.0 ** rng.uniform(-4, 4, n + 2)
        assert _pair_kernels.pairwise_sum(a, 2, n) == np.sum(a[2:])


def test_compiled_paths_raise_the_models_errors() -> None:
    model = _model()
    ctl = Controller(LEFT, resolver="mk", proximity=model)
    out = np.empty(N + N_DIAG)
    with pytest.raises(InputError, match="q_other is required"):
        ctl.observe(0.0)
        ctl.step_into(Q0.copy(), _hold_ref(Q0), out)
    bad = Q0.copy()
    bad[3] = np.nan
    ctl.observe(0.0, (QR, np.zeros(N)))
    with pytest.raises(InputError, match=r"^q must be finite"):
        ctl.step_into(bad, _hold_ref(Q0), out)
    obj = Clearance(model)
    obj.observe(0.0, (QR, np.full(N, np.inf)))
    with pytest.raises(InputError, match=r"^qdot_other must be finite"):
        obj.add_to(LEFT, Q0.copy(), 1.0, np.zeros(N + 1))
    dmp = ObstacleDamper(model)
    dmp.observe(0.0, (QR[:3], np.zeros(N)))
    with pytest.raises(InputError, match="q_other must be 7 joint values"):
        dmp.pairs(LEFT, Q0)


def test_a_damper_observed_on_its_own_keeps_the_reference_semantics() -> None:
    """M-K's compiled path holds the dampers' common state; a damper observed alone since (another
    time) sends the step to the Python path, where each damper uses its own time, as before."""
    model = _model(other=False)
    duck = DuckModel(_model(other=False))
    fast = Controller(LEFT, resolver="mk", proximity=model, d_s=0.02)
    slow = Controller(LEFT, resolver="mk", proximity=duck, d_s=0.02)
    q, ref = Q0.copy(), _hold_ref(Q0)
    a, b = np.empty(N + N_DIAG), np.empty(N + N_DIAG)
    for ctl in (fast, slow):
        ctl.observe(0.2)
        ctl.resolver.dampers[0].observe(1.5)  # the obstacle damper alone: the moving ball at 1.5 s
    calls = duck.calls
    fast.step_into(q, ref, a)
    slow.step_into(q, ref, b)
    np.testing.assert_array_equal(a, b)
    assert fast.resolver._current() is False and duck.calls > calls
    at15, at02 = model.compute(q, 1.5), model.compute(q, 0.2)
    expect = min(at15.d[at15.kind == 0].min(), at02.d[at02.kind != 0].min())  # each damper at its own time
    assert a[N + B.CLEARANCE] == expect
    fast.observe(0.3)  # observed together again: the compiled path
    assert fast.resolver._current() is True
