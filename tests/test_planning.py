"""Receding-horizon planners (CEM, MPPI) against closed-form LQ optima, and their contracts."""

from __future__ import annotations

import numpy as np
import pytest

from statrl_drake.envs.continuous_chain import ContinuousChainWalk
from statrl_drake.envs.lq import LinearQuadraticTask
from statrl_drake.model_based import ModelEnv, UniformBoxPolicy
from statrl_drake.planning import (
    CEMPlanner,
    DrakePlantReturns,
    ModelEnvReturns,
    MPPIPlanner,
    RecedingHorizonPolicy,
)

TASK = LinearQuadraticTask()  # s' = s + a, r = -(0.5 s^2 + 0.05 a^2), gamma 0.95
H = 10


class _LQModel:
    def sample(self, X, rng):
        return TASK.step(X[:, :1], X[:, 1:], rng)


def lq_env(low=-10.0, high=10.0) -> ModelEnv:
    return ModelEnv(
        _LQModel(), TASK.reward, TASK.sample_initial_states, [low],
        [high],
    )  # fmt: skip


def lq_optimum(s0: float) -> tuple[np.ndarray, float]:
    """The optimal H-step open-loop plan and its return: ``s = s0 1 + L a`` with ``L`` the
    strictly lower-triangular ones, so the return is a concave quadratic in ``a``."""
    q, c, g = TASK.state_cost, TASK.action_cost, TASK.gamma
    lower = np.tril(np.ones((H, H)), -1)
    disc = g ** np.arange(H)
    gd = np.diag(disc)
    a = np.linalg.solve(q * lower.T @ gd @ lower + c * gd, -q * lower.T @ gd @ np.ones(H) * s0)
    s = s0 + lower @ a
    return a, float(-(q * disc @ s**2 + c * disc @ a**2))


PLANNERS = {
    "cem": lambda **kw: CEMPlanner(
        [-10.0],
        [10.0],
        horizon=H,
        population=500,
        elites=50,
        iterations=20,
        init_std=0.3,
        min_std=1e-3,
        **kw,
    ),  # fmt: skip
    "mppi": lambda **kw: MPPIPlanner(
        [-10.0],
        [10.0],
        horizon=H,
        population=200,
        iterations=20,
        temperature=0.01,
        noise_std=0.01,
        **kw,
    ),  # fmt: skip
}


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planners_reach_the_lq_optimum(name):
    """Within 1% of the optimal H-step return (20 iterations; CEM 500 candidates, 50 elites;
    MPPI 200 candidates, its accuracy set by the noise scale 0.1)."""
    planner = PLANNERS[name](gamma=TASK.gamma)
    s0 = np.array([[3.0], [-1.5], [0.7]])
    plan = planner.plan(lq_env(), s0, np.random.default_rng(0))
    model = ModelEnvReturns(lq_env())
    got = model.returns(s0, plan.actions, TASK.gamma, np.random.default_rng(1))
    for i, s in enumerate(s0[:, 0]):
        a_opt, j_opt = lq_optimum(s)
        assert got[i] >= j_opt - 1e-9 - 0.01 * abs(j_opt), (name, s, got[i], j_opt)
        assert got[i] <= j_opt + 1e-9  # nothing beats the optimum
        # the first action, the one MPC applies, is near the optimal one
        assert abs(plan.actions[i, 0, 0] - a_opt[0]) < 0.1 * abs(a_opt[0]) + 0.05


class _Spy:
    """An open-loop model that records every action it is asked to simulate."""

    def __init__(self, low, high) -> None:
        self.action_low, self.action_high = np.array([low]), np.array([high])
        self.seen = []

    def returns(self, states, actions, gamma, rng):
        self.seen.append(np.array(actions))
        return -np.sum((actions[..., 0] - 7.0) ** 2, axis=1)  # wants a = 7, outside the box


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planners_respect_the_action_box(name):
    extra = {"elites": 5} if name == "cem" else {"temperature": 0.5}
    cls = CEMPlanner if name == "cem" else MPPIPlanner
    planner = cls([-1.0], [2.0], horizon=4, population=50, iterations=5, **extra)
    spy = _Spy(-1.0, 2.0)
    plan = planner.plan(spy, np.zeros((2, 1)), np.random.default_rng(0))
    seen = np.concatenate([s.ravel() for s in spy.seen])
    assert seen.min() >= -1.0 and seen.max() <= 2.0
    assert plan.actions.min() >= -1.0 and plan.actions.max() <= 2.0
    assert plan.actions.max() > 1.9  # pressed against the bound nearest the optimum


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planners_are_deterministic_per_seed(name):
    env = ModelEnv.like(ContinuousChainWalk("bimodal"), ContinuousChainWalk("bimodal").true_model())
    cls = CEMPlanner if name == "cem" else MPPIPlanner
    extra = {"elites": 5} if name == "cem" else {}
    planner = cls([-5.0], [5.0], horizon=5, population=40, iterations=2, n_samples=3, **extra)
    s = np.array([[1.0], [8.0]])
    a = planner.plan(env, s, np.random.default_rng(5)).actions
    b = planner.plan(env, s, np.random.default_rng(5)).actions
    c = planner.plan(env, s, np.random.default_rng(6)).actions
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_drake_plant_returns_equal_numpy_returns():
    task = ContinuousChainWalk("bimodal")
    env = ModelEnv.like(task, task.true_model())
    rng = np.random.default_rng(0)
    s = rng.uniform(0, 10, size=(30, 1))
    a = rng.uniform(-6, 6, size=(30, 7, 1))  # beyond the box: both clip
    numpy_r = ModelEnvReturns(env).returns(s, a, 0.99, np.random.default_rng(3))
    drake_r = DrakePlantReturns(env).returns(s, a, 0.99, np.random.default_rng(3))
    np.testing.assert_array_equal(numpy_r, drake_r)
    planner = CEMPlanner(
        [-5.0], [5.0], horizon=4, population=20, elites=4, iterations=2, n_samples=2
    )
    p1 = planner.plan(ModelEnvReturns(env), s[:3], np.random.default_rng(1)).actions
    p2 = planner.plan(DrakePlantReturns(env), s[:3], np.random.default_rng(1)).actions
    np.testing.assert_array_equal(p1, p2)


def test_receding_horizon_on_the_exact_chain_beats_random_actions():
    task = ContinuousChainWalk("gaussian")
    env = ModelEnv.like(task, task.true_model())
    planner = CEMPlanner([-5.0], [5.0], horizon=3, population=40, elites=5, iterations=2,
                         gamma=task.gamma)  # fmt: skip
    policy = RecedingHorizonPolicy(planner, env)
    mpc = task.rollout(policy, 40, 10, np.random.default_rng(0)).returns(task.gamma)
    rand = task.rollout(UniformBoxPolicy(-5, 5), 40, 10, np.random.default_rng(0))
    # random actions stay in [4, 6] about a fifth of the time; planning close to always
    assert mpc.mean() > 7.0 > 3.0 > rand.returns(task.gamma).mean()
    assert policy.stats.decisions == 10 and policy.stats.plans == 400
    assert 0.0 < policy.stats.cpu_seconds_per_decision < 10.0


def test_warm_start_is_the_shifted_plan_and_resets():
    task = ContinuousChainWalk("gaussian")
    env = ModelEnv.like(task, task.true_model())
    planner = CEMPlanner([-5.0], [5.0], horizon=3, population=10, elites=2, iterations=1)
    policy = RecedingHorizonPolicy(planner, env)
    rng = np.random.default_rng(0)
    policy.sample(np.array([[1.0]]), rng)
    assert policy._warm.shape == (1, 3, 1)
    policy.sample(np.array([[1.0], [2.0]]), rng)  # new batch size: no warm start used
    policy.reset()
    assert policy._warm is None
    np.testing.assert_array_equal(planner.shift(np.arange(3.0).reshape(1, 3, 1))[0, :, 0],
                                  [1.0, 2.0, 2.0])  # fmt: skip


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="elites"):
        CEMPlanner([-1.0], [1.0], population=10, elites=11)
    with pytest.raises(ValueError, match="box"):
        MPPIPlanner([1.0], [-1.0])
    with pytest.raises(ValueError, match="temperature"):
        MPPIPlanner([-1.0], [1.0], temperature=0.0)
    planner = CEMPlanner([-1.0], [1.0], horizon=2, population=4, elites=2)
    with pytest.raises(ValueError, match="init"):
        planner.plan(_Spy(-1, 1), np.zeros((1, 1)), np.random.default_rng(0), init=np.zeros(3))
    with pytest.raises(TypeError, match="model"):
        planner.plan(object(), np.zeros((1, 1)), np.random.default_rng(0))


class _NoisyLinear:
    """``s' = 0.9 s + 0.5 a_0 + noise``: a stochastic model for the step-by-step checks."""

    def sample(self, X, rng):
        return 0.9 * X[:, :2] + 0.5 * X[:, 2:3] + 0.3 * rng.standard_normal((X.shape[0], 2))


def _boxed_env() -> ModelEnv:
    return ModelEnv(
        _NoisyLinear(),
        lambda s, a, nxt: -np.sum(nxt**2, axis=1) - 0.1 * a[:, 0] ** 2 + 0.01 * s[:, 1],
        lambda n, rng: np.zeros((n, 2)),
        action_low=[-1.0],
        action_high=[0.5],
        state_low=[-2.0, -np.inf],
        state_high=[2.0, 1.0],
        project=lambda x: np.round(x, 3),
    )


def _returns_by_steps(env: ModelEnv, s, a, gamma, rng) -> np.ndarray:
    """The reference: one ModelEnv.step and one reward call per step."""
    rewards = []
    for t in range(a.shape[1]):
        at = env.clip_actions(a[:, t])
        nxt = env.step(s, at, rng)
        rewards.append(env.reward(s, at, nxt))
        s = nxt
    return np.stack(rewards, axis=1) @ (gamma ** np.arange(a.shape[1]))


def test_model_env_returns_equal_stepping_the_env():
    """Bit for bit, with action and state boxes, a projection and a stochastic model; the
    buffer kept between calls of one size does not leak into a call of another."""
    env = _boxed_env()
    model = ModelEnvReturns(env)
    rng = np.random.default_rng(0)
    for m, h in ((40, 6), (40, 6), (7, 3), (40, 6)):
        s = rng.uniform(-3, 3, size=(m, 2))
        a = rng.uniform(-2, 2, size=(m, h, 1))  # beyond the box: both clip
        got = model.returns(s, a, 0.9, np.random.default_rng(m + h))
        want = _returns_by_steps(env, s, a, 0.9, np.random.default_rng(m + h))
        np.testing.assert_array_equal(got, want)


def test_model_env_returns_refuse_non_finite_draws():
    class _Bad:
        def sample(self, X, rng):
            out = X[:, :1].copy()
            out[0] = np.nan
            return out

    env = ModelEnv(_Bad(), lambda s, a, nxt: nxt[:, 0], lambda n, rng: np.zeros((n, 1)))
    with pytest.raises(ValueError, match="NaN or inf"):
        ModelEnvReturns(env).returns(np.zeros((3, 1)), np.zeros((3, 2, 1)), 1.0, None)


def test_box_clip_is_np_clip():
    from statrl_drake.planning.models import BoxClip

    rng = np.random.default_rng(0)
    x = rng.normal(size=(3, 5, 4, 2)) * 3
    low, high = np.array([-1.0, 0.0]), np.array([2.0, 0.5])
    np.testing.assert_array_equal(BoxClip(low, high)(x), np.clip(x, low, high))
    np.testing.assert_array_equal(BoxClip(None, high)(x), np.clip(x, None, high))
    out = x.copy()
    BoxClip(low, None)(out, out=out)
    np.testing.assert_array_equal(out, np.clip(x, low, None))
    assert not BoxClip(None, None).active


def test_mppi_weights_are_the_softmax_of_the_returns():
    """Equal to scipy's ``exp(l - logsumexp(l))`` to the last bit (ties of the maximum
    included) and to the plain softmax formula to rounding."""
    from scipy.special import logsumexp

    from statrl_drake.planning.mppi import softmax_weights

    rng = np.random.default_rng(0)
    for scale in (1e-3, 1.0, 50.0, 1e4):
        logw = rng.normal(size=(4, 300)) * scale
        logw[1, :5] = logw[1].max() + 1.0  # five tied maxima
        w = softmax_weights(logw)
        np.testing.assert_array_equal(w, np.exp(logw - logsumexp(logw, axis=1, keepdims=True)))
        # exp(l - lse) carries the rounding of lse: a relative error ~ eps |lse| per weight
        tol = (2.0 * np.abs(logw).max() + logw.shape[1]) * np.finfo(float).eps
        e = np.exp(logw - logw.max(axis=1, keepdims=True))
        np.testing.assert_allclose(w, e / e.sum(axis=1, keepdims=True), rtol=tol, atol=1e-300)
        np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=tol)


def test_mppi_update_is_the_weighted_perturbation():
    """One MPPI iteration against its formula, with the noise drawn from the same stream:
    ``u + sum_j w_j (clip(u + sd eps_j) - u)``, ``w = softmax(R / lambda)``."""
    planner = MPPIPlanner([-1.0, 0.0], [2.0, 0.5], horizon=3, population=64, temperature=0.3,
                          noise_std=0.4)  # fmt: skip
    spy = _Spy(-1.0, 2.0)
    u0 = np.full((2, 3, 2), 0.25)
    plan = planner.plan(spy, np.zeros((2, 1)), np.random.default_rng(4), init=u0)
    rng = np.random.default_rng(4)
    sd = 0.4 * 0.5 * np.array([3.0, 0.5])
    cand = np.clip(u0[:, None] + sd * rng.standard_normal((2, 64, 3, 2)), [-1.0, 0.0], [2.0, 0.5])
    score = -np.sum((cand[..., 0] - 7.0) ** 2, axis=2)  # what _Spy returns
    w = np.exp(score / 0.3 - (score / 0.3).max(axis=1, keepdims=True))
    w /= w.sum(axis=1, keepdims=True)
    want = u0 + np.einsum("np,nphd->nhd", w, cand - u0[:, None])
    np.testing.assert_allclose(plan.actions, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plan.expected_return, np.sum(w * score, axis=1), rtol=1e-12)


def test_cem_elite_moments_are_numpys():
    """The elites' mean and standard deviation, bit for bit those of ``np.mean``/``np.std``."""
    from statrl_drake.planning.cem import _mean_std

    rng = np.random.default_rng(0)
    for shape in ((1, 50, 10, 2), (3, 7, 4, 1), (2, 1, 3, 3)):
        x = rng.normal(size=shape) * 10.0 ** rng.uniform(-3, 3) + rng.uniform(-5, 5)
        mean, std = _mean_std(x)
        np.testing.assert_array_equal(mean, x.mean(axis=1))
        np.testing.assert_array_equal(std, x.std(axis=1))


def test_cem_finds_the_optimum_of_a_known_quadratic():
    """Returns ``-|a - c|^2`` summed over the horizon, optimum ``c`` inside the box: CEM's
    plan converges to ``c``, to within its standard-deviation floor."""
    c = np.array([0.3, -0.6])

    class Quadratic:
        action_low, action_high = np.array([-1.0, -1.0]), np.array([1.0, 1.0])

        def returns(self, states, actions, gamma, rng):
            return -np.sum((actions - c) ** 2, axis=(1, 2))

    planner = CEMPlanner([-1.0, -1.0], [1.0, 1.0], horizon=4, population=200, elites=20,
                         iterations=15, min_std=1e-4)  # fmt: skip
    plan = planner.plan(Quadratic(), np.zeros((2, 1)), np.random.default_rng(0))
    np.testing.assert_allclose(plan.actions, np.broadcast_to(c, plan.actions.shape), atol=1e-3)
    assert np.all(plan.expected_return <= 0.0) and np.all(plan.expected_return > -1e-5)
