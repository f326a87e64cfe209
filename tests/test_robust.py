"""The losses of book ch. 6 against independent solvers, and LAPI against LSPI."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize

from statrl_drake.data import Episodes
from statrl_drake.features import GaussianKernel, StateActionCopy
from statrl_drake.value import fit_q, lapi, policy_iteration, solve_q
from statrl_drake.value.lspi import BellmanDesign
from statrl_drake.value.robust import (
    LossProgramError,
    check_loss,
    loss_value,
    solve_loss,
)


def problem(seed: int, n: int = 40, b: int = 4, outliers: bool = True):
    rng = np.random.default_rng(seed)
    psi = rng.normal(size=(n, b))
    r = psi @ rng.normal(size=b) + rng.normal(scale=0.3, size=n)
    if outliers:
        r[rng.choice(n, 3, replace=False)] += rng.choice([-1, 1], 3) * 20.0
    return psi, r


def linprog_fit(psi, r, loss, p=None, lasso=0.0, weights=None):
    """The same LP as a dense scipy.optimize.linprog (HiGHS) with its own variables."""
    n, b = psi.shape
    w = np.ones(n) if weights is None else weights
    eye = np.eye(n)
    if loss == "chebyshev":
        # x = (theta, t): min t, |e| <= t.
        c = np.r_[np.zeros(b), 1.0]
        a = np.block([[psi, -np.ones((n, 1))], [-psi, -np.ones((n, 1))]])
        res = optimize.linprog(c, a, np.r_[r, -r], bounds=[(None, None)] * (b + 1))
        return res.x[:b], res.fun
    # x = (theta+, theta-, u, v) with e = u - v, u, v >= 0: a different LP from the module's.
    if loss == "absolute":
        cu, cv = np.ones(n), np.ones(n)
        eps = 0.0
    elif loss == "pinball":
        cu, cv = np.full(n, 2 * p["tau"]), np.full(n, 2 * (1 - p["tau"]))
        eps = 0.0
    else:  # deadzone: e = u - v + z, |z| <= eps
        cu, cv = np.ones(n), np.ones(n)
        eps = p["epsilon"]
    c = np.r_[np.full(2 * b, lasso), w * cu / n, w * cv / n, np.zeros(n)]
    a_eq = np.hstack([psi, -psi, -eye, eye, -eye])
    bounds = [(0, None)] * (2 * b + 2 * n) + [(-eps, eps)] * n
    res = optimize.linprog(c, A_eq=a_eq, b_eq=r, bounds=bounds)
    assert res.status == 0
    theta = res.x[:b] - res.x[b : 2 * b]
    return theta, res.fun


@pytest.mark.parametrize(
    ("loss", "params"),
    [
        ("absolute", None),
        ("pinball", {"tau": 0.3}),
        ("pinball", {"tau": 0.85}),
        ("deadzone", {"epsilon": 0.5}),
        ("chebyshev", None),
    ],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("solver", ["auto", "clarabel"])
def test_lp_losses_match_linprog(loss, params, seed, solver):
    psi, r = problem(seed)
    fit = solve_loss(psi, r, loss, params, solver=solver)
    theta_ref, obj_ref = linprog_fit(psi, r, loss, params)
    assert fit.objective == pytest.approx(obj_ref, rel=1e-6, abs=1e-8)
    assert loss_value(psi @ theta_ref - r, loss, params) == pytest.approx(obj_ref, rel=1e-6)
    if loss != "deadzone":  # the deadzone optimum can be a face; the others are vertices
        np.testing.assert_allclose(fit.theta, theta_ref, atol=1e-5)


@pytest.mark.parametrize("solver", ["frisch_newton", "clarabel"])
def test_lasso_absolute_matches_linprog(solver):
    psi, r = problem(3)
    fit = solve_loss(psi, r, "absolute", regularizer="lasso", lam=0.05, solver=solver)
    theta_ref, obj_ref = linprog_fit(psi, r, "absolute", lasso=0.05)
    assert fit.objective == pytest.approx(obj_ref, rel=1e-6)
    np.testing.assert_allclose(fit.theta, theta_ref, atol=1e-5)


@pytest.mark.parametrize(("loss", "params"), [("absolute", None), ("pinball", {"tau": 0.3}),
                                              ("pinball", {"tau": 0.9})])  # fmt: skip
@pytest.mark.parametrize("regularizer", ["none", "ridge", "lasso"])
@pytest.mark.parametrize("seed", [12, 13])
def test_frisch_newton_matches_clarabel_and_linprog(loss, params, regularizer, seed):
    """The default solver of these two losses against Clarabel (every regularisation) and
    HiGHS (without ridge, which makes the program a QP), with row weights and rows of 0."""
    psi, r = problem(seed, n=60, b=6)
    w = np.random.default_rng(seed).uniform(0.1, 3.0, 60)
    w[:4] = 0.0
    lam = {"none": 0.0, "ridge": 0.05, "lasso": 0.02}[regularizer]
    kw = dict(weights=w, regularizer=regularizer, lam=lam)
    fn = solve_loss(psi, r, loss, params, solver="frisch_newton", **kw)
    ref = solve_loss(psi, r, loss, params, solver="clarabel", **kw)
    assert fn.status == "Solved" and 0 < fn.iterations < 60
    assert fn.objective == pytest.approx(ref.objective, rel=1e-7)
    np.testing.assert_allclose(fn.theta, ref.theta, atol=1e-5)
    if regularizer != "ridge":
        theta_lp, obj_lp = linprog_fit(psi, r, loss, params, lasso=lam, weights=w)
        assert fn.objective == pytest.approx(obj_lp, rel=1e-7)
        np.testing.assert_allclose(fn.theta, theta_lp, atol=1e-5)


def test_frisch_newton_on_an_ill_conditioned_kernel_design():
    """Nearly collinear Gaussian kernels (condition number ~1e9): the same optimum as
    Clarabel's program in the orthonormal basis, in fewer iterations."""
    rng = np.random.default_rng(14)
    s = rng.uniform(0, 1, 400)
    psi = np.exp(-((s[:, None] - np.linspace(0, 1, 15)[None]) ** 2) / (2 * 0.3**2))
    r = np.sin(6 * s) + rng.laplace(scale=0.3, size=400)
    fn = solve_loss(psi, r, "absolute", solver="frisch_newton")
    ref = solve_loss(psi, r, "absolute", solver="clarabel")
    assert np.linalg.cond(psi) > 1e8
    assert fn.objective == pytest.approx(ref.objective, rel=1e-7)
    np.testing.assert_allclose(psi @ fn.theta, psi @ ref.theta, atol=1e-5)


def test_solver_option_is_checked():
    psi, r = problem(0, n=10)
    with pytest.raises(ValueError, match="solver must be"):
        solve_loss(psi, r, "absolute", solver="highs")
    with pytest.raises(ValueError, match="absolute and pinball"):
        solve_loss(psi, r, "huber", {"kappa": 1.0}, solver="frisch_newton")
    with pytest.raises(ValueError, match="Clarabel program"):
        solve_loss(psi, r, "absolute", form="dual", solver="frisch_newton")


@pytest.mark.parametrize("kappa", [0.3, 1.0, 5.0])
@pytest.mark.parametrize("regularizer", ["none", "ridge"])
def test_huber_matches_a_smooth_optimiser(kappa, regularizer):
    psi, r = problem(4)
    lam = 0.01 if regularizer == "ridge" else 0.0
    fit = solve_loss(psi, r, "huber", {"kappa": kappa}, regularizer=regularizer, lam=lam)

    def objective(theta):
        e = psi @ theta - r
        a = np.abs(e)
        value = np.mean(np.where(a <= kappa, 0.5 * e**2, kappa * a - 0.5 * kappa**2))
        grad = psi.T @ np.clip(e, -kappa, kappa) / len(r)
        return value + lam * theta @ theta, grad + 2 * lam * theta

    ref = optimize.minimize(objective, np.zeros(psi.shape[1]), jac=True, method="BFGS",
                            options={"gtol": 1e-12})  # fmt: skip
    np.testing.assert_allclose(fit.theta, ref.x, atol=1e-5)
    assert fit.objective == pytest.approx(ref.fun, rel=1e-7)


def test_huber_bridges_squared_and_absolute():
    psi, r = problem(5)
    theta_ls = np.linalg.lstsq(psi, r, rcond=None)[0]
    big = solve_loss(psi, r, "huber", {"kappa": 1e3})
    np.testing.assert_allclose(big.theta, theta_ls, atol=1e-5)
    small = solve_loss(psi, r, "huber", {"kappa": 1e-4})
    lad = solve_loss(psi, r, "absolute")
    np.testing.assert_allclose(small.theta, lad.theta, atol=1e-3)


def test_cvar_between_absolute_and_chebyshev():
    psi, r = problem(6, n=30)
    lad = solve_loss(psi, r, "absolute")
    cvar0 = solve_loss(psi, r, "cvar", {"beta": 0.0})
    assert cvar0.objective == pytest.approx(lad.objective, rel=1e-6)
    np.testing.assert_allclose(cvar0.theta, lad.theta, atol=1e-5)
    cheb = solve_loss(psi, r, "chebyshev")
    # With T = 30 rows, beta > 1 - 1/30 leaves one row in the tail: the worst residual.
    cvar1 = solve_loss(psi, r, "cvar", {"beta": 0.99})
    assert cvar1.objective == pytest.approx(cheb.objective, rel=1e-6)
    values = [solve_loss(psi, r, "cvar", {"beta": b}).objective for b in (0.0, 0.5, 0.9, 0.99)]
    assert np.all(np.diff(values) >= -1e-8)  # the tail mean grows with beta
    # The program's optimum is the CVaR computed from its definition.
    mid = solve_loss(psi, r, "cvar", {"beta": 0.7})
    assert loss_value(psi @ mid.theta - r, "cvar", {"beta": 0.7}) == pytest.approx(
        mid.objective, rel=1e-9
    )


def test_intercept_only_gives_mean_median_quantile():
    rng = np.random.default_rng(7)
    r = rng.standard_t(2, size=201)
    psi = np.ones((201, 1))
    assert solve_loss(psi, r, "absolute").theta[0] == pytest.approx(np.median(r), abs=1e-6)
    # The book's pinball (residual = prediction - reward) gives the 1 - tau quantile.
    q = solve_loss(psi, r, "pinball", {"tau": 0.2}).theta[0]
    assert np.mean(r <= q + 1e-7) >= 0.8 and np.mean(r < q - 1e-7) <= 0.8
    mid = solve_loss(psi, r, "chebyshev").theta[0]
    assert mid == pytest.approx((r.max() + r.min()) / 2, abs=1e-6)


def test_weights_equal_repeated_rows():
    psi, r = problem(8, n=20)
    counts = np.random.default_rng(8).integers(1, 4, size=20)
    rep = solve_loss(np.repeat(psi, counts, axis=0), np.repeat(r, counts), "absolute")
    weighted = solve_loss(psi, r, "absolute", weights=counts * 20 / counts.sum())
    np.testing.assert_allclose(weighted.theta, rep.theta, atol=1e-5)


@pytest.mark.parametrize(
    ("loss", "params", "match"),
    [
        ("pinball", {"tau": 0.0}, "tau must be in"),
        ("pinball", {"tau": 1.0}, "tau must be in"),
        ("cvar", {"beta": 1.0}, r"beta must be in \[0, 1\)"),
        ("cvar", {"beta": -0.1}, "beta must be in"),
        ("huber", {"kappa": 0.0}, "kappa must be > 0"),
        ("deadzone", {"epsilon": -1.0}, "epsilon must be >= 0"),
        ("huber", {}, "needs parameter"),
        ("absolute", {"tau": 0.5}, "unexpected"),
        ("l3", None, "loss must be one of"),
        ("pinball", {"tau": float("nan")}, "finite"),
    ],
)
def test_bad_parameters_are_clear_errors(loss, params, match):
    psi, r = problem(0, n=10)
    with pytest.raises(ValueError, match=match):
        solve_loss(psi, r, loss, params)
    with pytest.raises(ValueError, match=match):
        check_loss(loss, params)


def test_bad_inputs_and_solver_failure():
    psi, r = problem(0, n=10)
    with pytest.raises(ValueError, match="expected"):
        solve_loss(psi, r[:-1], "absolute")
    bad = r.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        solve_loss(psi, bad, "absolute")
    with pytest.raises(ValueError, match="regularizer"):
        solve_loss(psi, r, "absolute", regularizer="elastic")
    for solver in ("frisch_newton", "clarabel"):
        with pytest.raises(LossProgramError, match="MaxIterations") as info:
            solve_loss(psi, r, "absolute", max_iter=1, solver=solver)
        assert info.value.status == "MaxIterations"


# ------------------------------------------------------------ inside LSPI / LAPI
S, A, GAMMA = 6, 2, 0.9


def deterministic_chain_samples():
    """Every (s, a) of a deterministic 6-state chain once; reward 1 on reaching the ends."""
    states, actions, rewards = [], [], []
    for s in range(S):
        for a in range(A):
            nxt = max(s - 1, 0) if a == 0 else min(s + 1, S - 1)
            states.append([s + 1.0, nxt + 1.0])
            actions.append([a])
            rewards.append([1.0 if nxt in (0, S - 1) else 0.0])
    return Episodes(np.array(states)[:, :, None], np.array(actions), np.array(rewards), n_actions=A)


def test_lapi_equals_lspi_where_both_are_exact():
    features = StateActionCopy(GaussianKernel(np.arange(1.0, S + 1), sigma=0.05), A)
    data = deterministic_chain_samples()
    ls = policy_iteration(features, GAMMA, episodes=data, rule="greedy", max_iterations=20)
    la = lapi(features, GAMMA, episodes=data, rule="greedy", max_iterations=20)
    np.testing.assert_allclose(la.theta, ls.theta, atol=1e-6)
    labels = np.arange(1.0, S + 1)[:, None]
    np.testing.assert_array_equal(la.policy.sample(labels), ls.policy.sample(labels))
    assert la.fits[-1].loss == "absolute" and la.fits[-1].solver.status == "Solved"


def test_solve_q_dispatches_and_checks_estimator():
    psi, r = problem(9, n=30)
    design = BellmanDesign(psi, psi, r, np.zeros(30, dtype=int))
    fit = solve_q(design, loss="pinball", loss_params={"tau": 0.4})
    np.testing.assert_allclose(fit.theta, solve_loss(psi, r, "pinball", {"tau": 0.4}).theta)
    with pytest.raises(ValueError, match="bellman_residual"):
        solve_q(design, estimator="fixed_point", loss="absolute")
    features = StateActionCopy(GaussianKernel(np.arange(1.0, S + 1), sigma=0.05), A)
    with pytest.raises(ValueError, match="tau must be in"):
        policy_iteration(
            features, GAMMA, episodes=deterministic_chain_samples(), loss="pinball",
            loss_params={"tau": 2.0},
        )  # fmt: skip
    fit = fit_q(deterministic_chain_samples(), features, la_policy(features), GAMMA,
                loss="absolute")  # fmt: skip
    assert fit.solver.iterations > 0


def la_policy(features):
    from statrl_drake.policies import GibbsPolicy

    return GibbsPolicy(features, np.zeros(features.n_features), tau=1.0)


@pytest.mark.parametrize(("loss", "params"), [("absolute", None), ("pinball", {"tau": 0.2})])
def test_dual_form_equals_the_books_primal(loss, params):
    psi, r = problem(10, n=50)
    w = np.random.default_rng(10).uniform(0.2, 2.0, 50)
    primal = solve_loss(psi, r, loss, params, weights=w, form="primal", solver="clarabel")
    dual = solve_loss(psi, r, loss, params, weights=w, form="dual")
    np.testing.assert_allclose(dual.theta, primal.theta, atol=1e-6)
    assert dual.objective == pytest.approx(primal.objective, rel=1e-8)
    ridge = solve_loss(psi, r, loss, params, regularizer="ridge", lam=0.1)  # primal: no dual
    assert ridge.objective > solve_loss(psi, r, loss, params).objective
    with pytest.raises(ValueError, match="form='dual'"):
        solve_loss(psi, r, "huber", {"kappa": 1.0}, form="dual")


def test_rank_deficient_design_gives_an_optimal_theta():
    psi, r = problem(11, n=40, b=3)
    psi = np.column_stack([psi, psi[:, 0] + psi[:, 1], np.zeros(40)])  # rank 3 of 5 columns
    _, obj_ref = linprog_fit(psi[:, :3], r, "absolute")
    for solver in ("frisch_newton", "clarabel"):
        fit = solve_loss(psi, r, "absolute", solver=solver)
        assert fit.objective == pytest.approx(obj_ref, rel=1e-6)
        assert fit.theta[4] == 0.0  # the null direction is left at zero (minimum norm)
        zero = solve_loss(np.zeros((5, 2)), np.arange(5.0), "absolute", solver=solver)
        assert zero.objective == pytest.approx(np.mean(np.abs(np.arange(5.0))))
