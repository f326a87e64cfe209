"""The active-learning criterion J (book §5.1) and active policy iteration (§5.2)."""

import numpy as np
import pytest

from statrl_drake.envs import chain_walk_ch5
from statrl_drake.envs.chain import chain_policy
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.policies import TabularPolicy
from statrl_drake.value import ReuseStore, generalization_error
from statrl_drake.value.active import (
    active_policy_iteration,
    epsilon_candidates,
    estimate_j,
    exact_u,
    ls_operator,
    u_hat,
)


def chain_features():
    kernel = GaussianKernel(np.array([1.0, 3.0, 5.0, 7.0, 9.0]), 1.5)
    return StateActionCopy(FeatureConcat([kernel, ConstantFeature()]), 2)


def _direct_j(features, policy, gamma, batches, k, delta):
    """J of candidate k by the book's formulas, one sample at a time."""
    rows = []  # (s, a, s', weight, batch)
    for b, ep in enumerate(batches):
        logp_pi = np.log(policy.table)
        for n in range(ep.n_episodes):
            log_w = 0.0
            for t in range(ep.horizon):
                s, a, s2 = ep.states[n, t, 0], int(ep.actions[n, t, 0]), ep.states[n, t + 1, 0]
                log_w += logp_pi[int(s) - 1, a] - ep.logp_behavior[n, t]
                rows.append((s, a, s2, np.exp(log_w), b))

    def psi_of(subset):
        out = []
        for s, a, _, _, _ in subset:
            same = [r for r in subset if r[0] == s and r[1] == a]
            nxt = np.zeros(features.n_features)
            for _, _, s2, _, _ in same:
                for a2 in range(2):
                    nxt += policy.table[int(s2) - 1, a2] * features([[s2]], [a2])[0]
            out.append(features([[s]], [a])[0] - gamma * nxt / len(same))
        return np.array(out)

    psi_all = psi_of(rows)
    u = sum(r[3] * np.outer(p, p) for r, p in zip(rows, psi_all, strict=True)) / len(rows)
    mine = [r for r in rows if r[4] == k]
    psi_k = psi_of(mine)
    w = np.diag([r[3] for r in mine])
    big_l = np.linalg.inv(psi_k.T @ w @ psi_k + delta * np.eye(psi_k.shape[1])) @ psi_k.T @ w
    return np.trace(u @ big_l @ big_l.T)


def test_j_equals_its_formula_on_a_tiny_case():
    mdp = chain_walk_ch5()
    features = chain_features()
    policy = TabularPolicy(chain_policy("LLLLRRRRRR", 0.1))
    candidates = [TabularPolicy(chain_policy("LLLLRRRRRR", e)) for e in (0.3, 1.0)]
    rng = np.random.default_rng(3)
    batches = [mdp.rollout(c, 2, 3, rng) for c in candidates]
    result = estimate_j(
        features, policy, candidates, lambda c, k, r: batches[k], mdp.gamma, n_draws=1
    )
    for k in range(2):
        assert result.j[k] == pytest.approx(
            _direct_j(features, policy, mdp.gamma, batches, k, 1e-3)
        )


def test_on_policy_candidate_has_unit_weights():
    mdp = chain_walk_ch5()
    features = chain_features()
    policy = TabularPolicy(chain_policy("RLLLLLRRRR", 0.1))
    store = ReuseStore(features)
    store.add(mdp.rollout(policy, 5, 10, np.random.default_rng(0)))
    assert np.all(store.evaluate(policy).log_w == 0.0)
    other = TabularPolicy(chain_policy("RLLLLLRRRR", 0.5))
    assert np.any(store.evaluate(other).log_w != 0.0)


def test_variance_term_is_sigma2_tr_u_l_lt():
    """E_noise[G(L r)] - G(L E[r]) = sigma^2 tr(U L L^T) for a fixed design (§5.1.2)."""
    mdp = chain_walk_ch5()
    features = chain_features()
    policy = TabularPolicy(chain_policy("LLLLRRRRRR", 0.1))
    sampler = TabularPolicy(chain_policy("LLLLRRRRRR", 0.6))
    store = ReuseStore(features)
    store.add(mdp.rollout(sampler, 10, 10, np.random.default_rng(1)))
    ev = store.evaluate(policy)
    op = ls_operator(store.psi(ev, mdp.gamma), ev.log_w)
    r0 = store.data()["rewards"]
    sigma = 0.3
    u = exact_u(mdp, features, policy, 10)
    g0 = generalization_error(mdp, features, policy, op @ r0, 10)
    rng = np.random.default_rng(2)
    extra = [
        generalization_error(
            mdp, features, policy, op @ (r0 + sigma * rng.standard_normal(r0.size)), 10
        )
        - g0
        for _ in range(3000)
    ]
    predicted = sigma**2 * np.sum((u @ op) * op)
    se = np.std(extra) / np.sqrt(len(extra))
    assert abs(np.mean(extra) - predicted) < 4 * se + 1e-3 * predicted


def test_u_hat_is_unbiased_for_u_under_importance_weights():
    mdp = chain_walk_ch5()
    features = chain_features()
    policy = TabularPolicy(chain_policy("RRRRRRRRRR", 0.1))
    sampler = TabularPolicy(chain_policy("RRRRRRRRRR", 0.7))
    table = policy.table
    phi = features.all_actions(np.arange(1, 11, dtype=float)[:, None])
    psi_table = phi - mdp.gamma * np.einsum(
        "sak,kb->sab", mdp.transitions, np.einsum("sa,sab->sb", table, phi)
    )
    rng = np.random.default_rng(4)
    draws = []
    for _ in range(1500):
        ep = mdp.rollout(sampler, 10, 10, rng)
        s = ep.states[:, :-1, 0].astype(int).ravel() - 1
        a = ep.actions[:, :, 0].ravel()
        logp = np.log(table[s, a]).reshape(10, 10)
        log_w = np.cumsum(logp - ep.logp_behavior, axis=1).ravel()
        draws.append(u_hat(psi_table[s, a], log_w))
    mean = np.mean(draws, axis=0)
    se = np.std(draws, axis=0) / np.sqrt(len(draws))
    exact = exact_u(mdp, features, policy, 10)
    assert np.all(np.abs(mean - exact) < 5 * se + 1e-9)


def test_ls_operator_rejects_bad_input():
    with pytest.raises(ValueError, match="log_w"):
        ls_operator(np.ones((3, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="NaN"):
        ls_operator(np.ones((3, 2)), np.array([0.0, np.nan, 0.0]))
    with pytest.raises(FloatingPointError, match="overflows"):
        ls_operator(np.ones((3, 2)), np.array([0.0, 800.0, 0.0]))
    with pytest.raises(ValueError, match="delta"):
        ls_operator(np.ones((3, 2)), np.zeros(3), delta=0.0)


def test_epsilon_candidates_cap_at_uniform():
    features = chain_features()
    cands = epsilon_candidates(features, np.ones(12), 0.15)
    assert [c.epsilon for c in cands] == pytest.approx([0.15, 0.30, 0.65, 1.0])
    assert np.allclose(cands[-1].probabilities([[3.0]]), 0.5)


def _run(active, seed):
    mdp = chain_walk_ch5()
    features = chain_features()
    rng = np.random.default_rng(seed)
    return active_policy_iteration(
        features,
        mdp.gamma,
        lambda policy, n: mdp.rollout(policy, n, 10, rng),
        [3, 2, 2],
        active=active,
        nus=(0.0, 1.0),
        n_draws=2,
        rng=np.random.default_rng([seed, 1]),
    )


def test_active_policy_iteration_chooses_among_candidates_and_is_deterministic():
    a, b = _run(True, 7), _run(True, 7)
    assert a.chosen == b.chosen
    assert np.array_equal(a.srpi.theta, b.srpi.theta)
    assert len(a.srpi.policies) == 3 and all(j.shape == (4,) for j in a.j)
    for it, (k, eps) in enumerate(zip(a.chosen, a.sampling_epsilon, strict=True), start=1):
        assert eps == pytest.approx(min(1.0, 0.15 / it + (0.0, 0.15, 0.5, 0.85)[k]))
    assert [p.epsilon for p in a.srpi.policies] == pytest.approx([0.15 / 2, 0.15 / 3, 0.15 / 4])
    passive = _run(False, 7)
    assert passive.chosen == [0, 0, 0] and passive.j == [None, None, None]
    assert passive.sampling_epsilon == pytest.approx([0.15, 0.075, 0.05])


def test_active_policy_iteration_rejects_bad_schedule():
    with pytest.raises(ValueError, match="schedule"):
        active_policy_iteration(chain_features(), 0.9, lambda p, n: None, [3, 0])
