"""PGPE: policy-prior gradients, the optimal baseline, and importance-weighted sample reuse (ch. 9).

PGPE (Sehnke et al. 2010) keeps the policy deterministic, ``a = theta^T phi(s)``, and draws
``theta`` once per episode from a prior ``p(theta | rho)``. It climbs the expected return
``J(rho) = E_{p(h|theta) p(theta|rho)}[R(h)]`` (§9.1) along

- eq. (9.1): ``grad J(rho) ~ 1/N sum_n grad_rho log p(theta_n|rho) R(h_n)``;
- §9.2.2: with a baseline, ``1/N sum_n (R(h_n) - xi) grad_rho log p(theta_n|rho)``, where the
  variance-minimising ``xi* = E[R ||grad log p||^2] / E[||grad log p||^2]`` (Zhao et al.
  2012), both expectations replaced by averages over the same samples;
- §9.3.1: off-policy, samples ``(theta'_n, h'_n)`` drawn under other hyper-parameters
  ``rho'`` are re-weighted by ``w(theta') = p(theta'|rho) / p(theta'|rho')`` (IW-PGPE);
- §9.3.2: the importance-weighted optimal baseline ``xi* = E[R w^2 ||grad log p||^2] /
  E[w^2 ||grad log p||^2]`` (Zhao et al. 2013) (IW-PGPE-OB);
- §9.3.3.3: truncated weights ``w = min(w, c)`` (Wawrzynski 2009).

:func:`pgpe_gradient` is the estimator as a pure function of returns, drawn parameters and
the prior; :func:`pgpe` is the loop driver (collect, then weight, estimate and step once or,
with ``updates_per_batch``, several times per batch, §10.3.1.3). Weights are
handled in log space through :mod:`statrl_drake.importance`, so a prior over the humanoid's
162 parameters, whose density ratios overflow a float, is no problem. Everything is
vectorised over samples, and the driver's update (:func:`_window_gradient`) never forms the
``N x 2B`` score matrix: one update that reuses all 1,200 episodes of 400 iterations of the
9-joint humanoid (162 parameters) costs about a millisecond (``bench_pgpe.py``).
"""

from __future__ import annotations

import math

import numpy as np

from statrl_drake import importance as _iw
from statrl_drake.policies import GaussianPrior
from statrl_drake.search.common import (
    DEVIATION_RESET,
    GradientEstimate,
    SearchCallback,
    SearchHistory,
    SearchResult,
    SearchStep,
    ascent_step,
    check_baseline,
    check_driver_args,
    check_reuse,
    positive_int,
    reset_nonpositive,
)

__all__ = ["iw_pgpe_schedule", "pgpe", "pgpe_gradient"]

_BASELINES = ("none", "optimal")


# ----------------------------------------------------------------- estimator
def _check_inputs(returns, thetas, prior, log_weights):
    if not isinstance(prior, GaussianPrior):
        raise TypeError(f"prior must be a GaussianPrior, got {type(prior).__name__}")
    r = np.asarray(returns, dtype=float)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"returns has shape {r.shape}, expected (N,) with N >= 1")
    if not np.all(np.isfinite(r)):
        raise ValueError("returns contains NaN or inf")
    th = np.asarray(thetas, dtype=float)
    if th.ndim == 1 and prior.n_dim == 1:
        th = th[:, None]
    if th.shape != (r.size, prior.n_dim):
        raise ValueError(
            f"thetas has shape {np.shape(thetas)}, expected ({r.size}, {prior.n_dim}) to match "
            f"returns ({r.size},) and the prior's B = {prior.n_dim}"
        )
    if not np.all(np.isfinite(th)):
        raise ValueError("thetas contains NaN or inf")
    lw = None
    if log_weights is not None:
        lw = np.asarray(log_weights, dtype=float)
        if lw.shape != r.shape:
            raise ValueError(f"log_weights has shape {lw.shape}, expected ({r.size},)")
        bad = np.isnan(lw) | (lw == np.inf)
        if np.any(bad):
            raise ValueError(
                f"log_weights contains NaN or +inf (first at index {int(np.argmax(bad))})"
            )
    return r, th, lw


_check_baseline = check_baseline


def _scaled_terms(returns, thetas, prior, baseline, log_weights):
    """The per-sample terms divided by ``exp(m)``, ``m`` the largest log-weight.

    Returns ``(terms (N, 2B), xi, ess, m)``. Dividing every weight by ``exp(m)`` keeps them
    in ``[0, 1]``; the optimal baseline is a ratio of weighted sums and does not change, and
    the terms scale by ``exp(-m)``. ``m = 0`` without weights.
    """
    _check_baseline(baseline)
    r, th, lw = _check_inputs(returns, thetas, prior, log_weights)
    n = r.size
    scores = prior.grad_log_prob(th)  # (N, 2B): the target prior's score, eq. (9.2)'s
    if lw is None:
        m, w, ess = 0.0, np.ones(n), float(n)
    else:
        m = float(np.max(lw))
        if m == -np.inf:  # every weight is zero: the samples say nothing about this prior
            return np.zeros((n, prior.n_params)), 0.0, 0.0, m
        w = np.exp(lw - m)
        ess = _iw.effective_sample_size(lw)
    if baseline == "none":
        xi = 0.0
    elif baseline == "optimal":
        # §9.2.2 / §9.3.2: xi* = sum R w^2 ||score||^2 / sum w^2 ||score||^2.
        c = w * w * np.einsum("nk,nk->n", scores, scores)
        total = float(np.sum(c))
        xi = float(c @ r / total) if total > 0 else 0.0
    else:
        xi = float(baseline)
    return (w * (r - xi))[:, None] * scores, xi, ess, m


def _unscale(array: np.ndarray, m: float) -> np.ndarray:
    if m == 0.0 or m == -np.inf:
        return array
    if m >= 709.0 or not np.all(np.isfinite(array * math.exp(m))):
        raise ValueError(
            f"the importance-weighted gradient overflows (largest log-weight {m:.4g}); "
            "truncate the weights (importance.truncate) or use a smaller reuse window"
        )
    return array * math.exp(m)


def pgpe_gradient(
    returns: np.ndarray,
    thetas: np.ndarray,
    prior: GaussianPrior,
    baseline: str | float = "none",
    log_weights: np.ndarray | None = None,
) -> GradientEstimate:
    """The PGPE gradient of the expected return with respect to ``rho = (eta, tau)``.

    ``1/N sum_n w_n (R(h_n) - xi) grad_rho log p(theta_n | rho)``: eq. (9.1) with ``w = 1``
    and ``xi = 0``; PGPE-OB (§9.2.2) with ``baseline="optimal"``; IW-PGPE (§9.3.1) with
    ``log_weights``; IW-PGPE-OB (§9.3.2) with both. The score is always that of the *target*
    prior ``prior``, whatever prior drew the samples.

    Parameters
    ----------
    returns : array_like, shape (N,)
        Discounted returns ``R(h_n)`` (``Episodes.returns(gamma)``).
    thetas : array_like, shape (N, B)
        The policy parameters each episode ran (``Episodes.policy_params``).
    prior : GaussianPrior
        The target prior ``p(theta | rho)`` whose gradient is estimated.
    baseline : {"none", "optimal"} or float
        No baseline, the (importance-weighted) optimal baseline estimated from the same
        samples, or a fixed number.
    log_weights : array_like, shape (N,), optional
        ``log w(theta_n)``, e.g. ``importance.log_prior_ratio(prior.log_prob(thetas),
        log_p_behavior)``, possibly truncated (``importance.truncate``). ``-inf`` (weight 0)
        is allowed. ``None`` means on-policy samples (all weights 1).

    Returns
    -------
    GradientEstimate
        ``grad`` of shape ``(2 B,)`` in the order of ``prior.params`` (``d/d eta`` then
        ``d/d tau``), and the per-sample terms ``w_n (R_n - xi) grad log p(theta_n|rho)``.

    Raises
    ------
    ValueError
        On inconsistent shapes, non-finite inputs, an unknown baseline, or when the
        weighted estimate overflows a float (truncate the weights, or use :func:`pgpe` with
        the normalised step, which only needs the direction).
    """
    terms, xi, ess, m = _scaled_terms(returns, thetas, prior, baseline, log_weights)
    terms = _unscale(terms, m)
    return GradientEstimate(
        grad=terms.mean(axis=0),
        baseline=xi,
        n_samples=terms.shape[0],
        effective_sample_size=ess,
        max_log_weight=0.0 if log_weights is None else m,
        per_episode=terms,
    )


def _window_gradient(returns, thetas, prior, baseline, log_behavior, newest, truncate):
    """The driver's estimate over the reuse window, without the ``(N, 2B)`` score matrix.

    The same numbers as :func:`_scaled_terms` (``(grad / exp(m), xi, ess, m)``), from
    ``z = (theta - eta) / tau``: with ``u = z^2``, the score is ``(z / tau, (u - 1) / tau)``,
    so ``grad_eta = z^T c / tau``, ``grad_tau = (u^T c - sum c) / tau`` with ``c = w (R -
    xi) / N``, ``||score||^2 = (u^2 - u) @ tau^-2 + sum tau^-2``, and ``log p(theta | rho) =
    -u.sum() / 2 + const``. That is a few passes over ``N x B`` numbers instead of building
    and reducing ``N x 2B`` ones (at 1,200 x 162 about 1 ms instead of 4; the passes are
    memory-bound). ``log_behavior`` is ``None`` for no weighting; otherwise the log prior
    densities at collection, and the rows ``newest`` (the batch just drawn from ``prior``)
    get weight exactly 1.
    """
    n = returns.size
    inv_tau = 1.0 / prior.tau
    inv_tau2 = inv_tau * inv_tau
    z = thetas - prior.eta
    z *= inv_tau
    u = z * z
    if log_behavior is None:
        m, w, ess = 0.0, None, float(n)
    else:
        log_norm = np.sum(np.log(prior.tau)) + 0.5 * prior.n_dim * math.log(2.0 * math.pi)
        log_target = -0.5 * u.sum(axis=1) - log_norm
        log_w = _iw.log_prior_ratio(log_target, log_behavior)
        log_w[newest] = 0.0
        if truncate is not None:
            log_w = _iw.truncate(log_w, truncate)
        m = float(np.max(log_w))
        w = np.exp(log_w - m)
        ess = _iw.effective_sample_size(log_w)
    if baseline == "none":
        xi = 0.0
    elif baseline == "optimal":
        sq = (u * u - u) @ inv_tau2 + np.sum(inv_tau2)
        c = sq if w is None else w * w * sq
        total = float(np.sum(c))
        xi = float(c @ returns / total) if total > 0 else 0.0
    else:
        xi = float(baseline)
    c = returns - xi if w is None else w * (returns - xi)
    c = c / n
    grad = np.concatenate([(z.T @ c) * inv_tau, (u.T @ c - np.sum(c)) * inv_tau])
    return grad, xi, ess, m


def _scores_gradient(returns, thetas, prior, baseline, log_behavior, truncate):
    """:func:`pgpe_gradient` over the window, as ``(grad, xi, ess, m)`` with ``grad``
    *not* divided by ``exp(m)`` (the driver's ``gradient="scores"``)."""
    log_w = None
    if log_behavior is not None:
        log_w = _iw.log_prior_ratio(prior.log_prob(thetas), log_behavior)
        if truncate is not None:
            log_w = _iw.truncate(log_w, truncate)
    estimate = pgpe_gradient(returns, thetas, prior, baseline, log_w)
    m = estimate.max_log_weight
    return estimate.grad, estimate.baseline, estimate.effective_sample_size, m


# -------------------------------------------------------------------- driver
_GRADIENTS = ("window", "scores")
_positive_int = positive_int
_NOTHING = slice(0, 0)  # no rows forced to weight 1


def _evaluate(env, policy, prior, n, horizon, gamma, rng) -> float:
    episodes = env.rollout(policy, n, horizon, rng, param_sampler=prior.copy())
    return float(np.mean(episodes.returns(gamma)))


class _SampleStore:
    """The reuse window as preallocated arrays: ``theta``, ``R`` and ``log p(theta | rho')``.

    A ring buffer of the last ``k`` batches (or a growing store of all of them), so an
    update over 400 x 3 past episodes reads three contiguous arrays instead of concatenating
    400 Episodes objects.
    """

    def __init__(self, window: int | None, n_iterations: int, n: int, b: int) -> None:
        self.n = n
        self.capacity = n * (n_iterations if window is None else min(window, n_iterations))
        self.thetas = np.empty((self.capacity, b))
        self.returns = np.empty(self.capacity)
        self.log_behavior = np.empty(self.capacity)
        self.stored = 0

    @property
    def slot(self) -> int:
        """Where the next batch goes."""
        return self.stored % self.capacity

    def add(self, thetas, returns, log_behavior) -> None:
        slot = self.slot
        self.thetas[slot : slot + self.n] = thetas
        self.returns[slot : slot + self.n] = returns
        self.log_behavior[slot : slot + self.n] = log_behavior
        self.stored += self.n

    @property
    def size(self) -> int:
        return min(self.stored, self.capacity)


def pgpe(
    env,
    policy,
    prior: GaussianPrior,
    *,
    n_iterations: int,
    n_episodes: int,
    horizon: int,
    gamma: float,
    learning_rate: float,
    rng: np.random.Generator,
    baseline: str | float = "optimal",
    reuse: None | str | int = None,
    importance: bool = True,
    truncate: float | None = None,
    step: str = "normalized",
    tau_reset: float = DEVIATION_RESET,
    test_episodes: int = 0,
    callback: SearchCallback | None = None,
    updates_per_batch: int = 1,
    gradient: str = "window",
) -> SearchResult:
    """Run PGPE and its sample-reuse variants (§9.2, §9.3).

    Each iteration draws ``n_episodes`` parameters ``theta_n ~ p(theta | rho)``, runs one
    episode with each (``env.rollout(policy, N, T, rng, param_sampler=prior)``), then makes
    ``updates_per_batch`` (``U``, default 1) steps of ``rho = (eta, tau)``, each along the
    gradient estimated with :func:`pgpe_gradient` on the samples in the reuse window. The
    variants of §9.2.4 and §9.3.3.1:

    ====================  ==================================================================
    PGPE / PGPE-OB        ``reuse=None``, ``baseline="none"`` / ``"optimal"``
    NIW-PGPE-OB           ``reuse="all"`` (or ``k``), ``importance=False``: old samples used
                          as if drawn from the current prior (inconsistent, §9.3.1)
    IW-PGPE-OB            ``reuse="all"`` (or ``k``), ``importance=True``
    truncated IW-PGPE-OB  IW-PGPE-OB with ``truncate=2`` and ``reuse=5`` (§9.3.3.3)
    sampling schedule     IW-PGPE-OB with ``reuse="all"``, ``n_iterations = budget / k``,
                          ``n_episodes=k``, ``updates_per_batch=100`` (§10.3.1.3, Figures
                          10.6-10.7: ``k`` trajectories gathered ``budget / k`` times)
    ====================  ==================================================================

    Each stored sample keeps ``log p(theta'_n | rho'_n)`` of the prior that drew it, so its
    weight against the current prior, ``log p(theta'|rho) - log p(theta'|rho')``, is
    recomputed for the whole window in one vectorised call per update. The newest batch was
    drawn from the current prior and gets weight exactly 1 at the first update after it was
    drawn; at the following ``U - 1`` updates the prior has moved, so it is weighted like
    every other batch (with ``importance=False`` nothing is weighted: NIW).

    Several updates per batch. §10.3.1.3 spends a fixed budget of real trajectories in
    batches of ``k`` and updates the prior 100 times after each batch, which the book found
    better than one update per batch. We make that a keyword of this driver rather than a
    second function because everything else (the reuse window, the weights, the step and
    reset rules, the history) is shared; with ``U = 1`` the run is exactly the one-update
    driver. The real episodes spent are ``n_iterations * n_episodes`` whatever ``U``.

    Step rule. The book gives ``rho <- rho + eps grad J(rho)`` (§9.2.1) and states neither
    ``eps`` nor a normalisation for its experiments (§9.2.4, §9.3.3). ``step="normalized"``
    (the default, our choice, shared with :func:`~statrl_drake.search.reinforce.reinforce`)
    moves the distance ``eps`` along the estimate, ``rho <- rho + eps g / ||g||``
    (:func:`~statrl_drake.search.common.ascent_step`): one learning rate then serves every
    estimator compared in §9.2.4, whose gradient magnitudes differ by orders of magnitude
    (Table 9.1), and only the direction of an importance-weighted estimate is needed, whose
    scale can overflow. ``step="plain"`` is the book's unnormalised rule.

    Deviations. After each step every ``tau_b <= 0`` is set to ``tau_reset`` = 0.05: §9.2.4.3
    sets a deviation that "takes a negative value" to 0.05 (``tau_b = 0`` is treated alike).

    Parameters
    ----------
    env
        Anything with ``rollout(policy, n_episodes, horizon, rng, param_sampler=...)``
        returning :class:`~statrl_drake.data.Episodes` with ``policy_params``; the sampler
        passed is a copy of the current prior (the :class:`~statrl_drake.rollout.Sampler`
        protocol, ``sample(n, rng) -> (n, B)``).
    policy
        The deterministic policy the drawn parameters are plugged into (``n_params == B``).
    prior : GaussianPrior
        The initial prior; copied, not modified.
    n_iterations, n_episodes, horizon
        Batches ``K`` (one per iteration), new episodes per batch ``N``, episode length
        ``T``. There are ``K * U`` updates in all.
    gamma : float
        Discount of the returns.
    learning_rate : float
        ``eps > 0``.
    rng : numpy.random.Generator
        Draws everything; the test episodes use a child generator (``rng.spawn``), so
        turning them on or off does not change the learning run.
    baseline : {"none", "optimal"} or float
    reuse : None, "all" or int
        Which batches each update uses: the current one, all so far, or the last ``k``
        (the current one included; §9.3.3.3 uses the last 5).
    importance : bool
        Weight reused samples by the prior ratio (IW) or not (NIW).
    truncate : float, optional
        Cap ``c`` of the truncated weights ``min(w, c)``; needs ``importance``.
    step : {"normalized", "plain"}
    tau_reset : float
        The value a non-positive deviation is reset to (book: 0.05).
    test_episodes : int
        Fresh episodes (parameters drawn from the prior, never used for learning) per
        evaluation of ``J(rho)``, done for the initial prior and after every update; 0 for
        none. With ``U`` in the hundreds that is many evaluations: to test only after each
        batch, leave this 0 and evaluate the rows ``params[U * (k + 1)]`` yourself.
    callback : callable, optional
        ``callback(step)`` after each update, ``step`` a
        :class:`~statrl_drake.search.common.SearchStep`: ``step.iteration`` counts all
        updates from 0 (batch ``iteration // U``; ``iteration % U == 0`` right after a new
        batch), ``step.current`` is the updated working copy of the prior (do not modify
        it); ``step.estimate.grad`` is divided by ``exp(estimate.max_log_weight)``, like
        ``SearchResult.gradient_norms``. Returning True stops the run (the remaining
        updates and batches are skipped).
    updates_per_batch : int
        ``U >= 1``: updates after each new batch (the book's schedules: 100).
    gradient : {"window", "scores"}
        How each update's estimate is computed. ``"window"`` (the default): from the
        standardised parameters, without the ``N x 2B`` score matrix, stepping along the
        estimate divided by the largest weight. ``"scores"``: :func:`pgpe_gradient` on the
        window with the log-weights ``log p(theta'|rho) - log p(theta'|rho')`` (newest batch
        included, exactly 0 at its first update), stepping along the unscaled estimate. Both
        are the same estimate up to rounding; ``"scores"`` is slower on large windows. The
        rounding matters where the weights collapse: one batch of 20 episodes reused for 100
        updates (the fixed budget of §10.3.1.2, Figures 10.2-10.5) has an effective sample
        size near 1 and resets deviations at most updates, so the two end on visibly
        different curves for about half of the seeds; the stored runs of those figures were
        made with ``"scores"``.

    Returns
    -------
    SearchResult
        One row per *update* (``K * U`` rows, ``params`` one more): row ``j`` is update
        ``j``, made after batch ``j // U`` was drawn, and rows ``j`` with ``j % U == 0`` are
        the first update on a new batch. ``params`` rows are ``(eta, tau)``
        (``GaussianPrior.from_params`` rebuilds a prior); ``params[U * k]`` drew batch ``k``.
        ``returns[j]`` is the mean return of batch ``j // U`` (the same value for its ``U``
        rows; average ``returns[::U]`` to weight every batch once). ``n_samples[j]`` is the
        size of the reuse window, ``resets[j]`` the deviations reset by update ``j``.
    """
    k_max, n, horizon = check_driver_args(
        rng=rng,
        n_iterations=n_iterations,
        n_episodes=n_episodes,
        horizon=horizon,
        gamma=gamma,
        learning_rate=learning_rate,
        baseline=baseline,
        step=step,
        truncate=truncate,
        importance=importance,
        test_episodes=test_episodes,
    )
    if not isinstance(prior, GaussianPrior):
        raise TypeError(f"prior must be a GaussianPrior, got {type(prior).__name__}")
    if getattr(policy, "n_params", prior.n_dim) != prior.n_dim:
        raise ValueError(
            f"the prior is over {prior.n_dim} parameters but the policy has {policy.n_params}"
        )
    window = check_reuse(reuse)
    n_updates = _positive_int("updates_per_batch", updates_per_batch)
    if gradient not in _GRADIENTS:
        raise ValueError(f"gradient must be one of {_GRADIENTS}, got {gradient!r}")
    if not (np.isfinite(tau_reset) and tau_reset > 0):
        raise ValueError(f"tau_reset must be positive, got {tau_reset}")

    prior = prior.copy()
    b = prior.n_dim
    tau_index = slice(b, 2 * b)
    store = _SampleStore(window, k_max, n, b)
    test_rng = rng.spawn(1)[0] if test_episodes else None
    history = SearchHistory(
        prior.params,
        None
        if test_rng is None
        else _evaluate(env, policy, prior, int(test_episodes), horizon, gamma, test_rng),
    )

    for k in range(k_max):
        episodes = env.rollout(policy, n, horizon, rng, param_sampler=prior.copy())
        thetas = episodes.policy_params
        if thetas is None or thetas.shape != (n, b) or episodes.horizon != horizon:
            raise ValueError(
                f"env.rollout returned T={episodes.horizon} and policy_params of shape "
                f"{None if thetas is None else thetas.shape}, expected T={horizon}, ({n}, {b})"
            )
        batch_returns = episodes.returns(gamma)
        batch_mean = float(np.mean(batch_returns))
        newest = slice(store.slot, store.slot + n)
        store.add(thetas, batch_returns, prior.log_prob(thetas))
        used = store.size
        stop = False
        for u in range(n_updates):
            # Weights are needed once the window holds older batches or, after the first
            # update on this batch, once the prior has moved away from the one that drew it.
            weighted = importance and (used > n or u > 0)
            log_q = store.log_behavior[:used] if weighted else None
            window_rows = (store.returns[:used], store.thetas[:used], prior, baseline, log_q)
            if gradient == "scores":
                grad, xi, n_eff, m = _scores_gradient(*window_rows, truncate)
            else:
                grad, xi, n_eff, m = _window_gradient(
                    *window_rows, newest if u == 0 else _NOTHING, truncate
                )  # grad is divided by exp(m); m = 0 on-policy
            if gradient == "scores":
                delta = ascent_step(grad, grad, learning_rate, step)
                grad = grad if m in (0.0, -np.inf) else grad * math.exp(-m)
            elif step == "plain":
                delta = ascent_step(_unscale(grad, m), grad, learning_rate, "plain")
            else:
                delta = ascent_step(grad, grad, learning_rate, step)
            new_params, n_reset = reset_nonpositive(prior.params + delta, tau_index, tau_reset)
            prior.params = new_params

            tested = None
            if test_rng is not None:
                tested = _evaluate(env, policy, prior, int(test_episodes), horizon, gamma, test_rng)
            history.add(prior.params, batch_mean, float(np.linalg.norm(grad)), max_log_weight=m,
                        baseline=xi, effective_sample_size=n_eff, n_samples=used,
                        resets=n_reset, test_return=tested)  # fmt: skip
            if callback is not None:
                row = k * n_updates + u
                estimate = GradientEstimate(grad, xi, used, n_eff, m)
                if callback(SearchStep(row, prior, estimate, tested)):
                    stop = True
                    break
        if stop:
            break

    return history.result()


def iw_pgpe_schedule(
    env,
    policy,
    prior: GaussianPrior,
    *,
    budget: int,
    batch_size: int,
    horizon: int,
    gamma: float,
    learning_rate: float,
    rng: np.random.Generator,
    updates_per_batch: int = 100,
    **kwargs,
) -> SearchResult:
    """IW-PGPE-OB spending a fixed budget of real episodes by a sampling schedule (§10.3.1.3).

    ``batch_size`` (``k``) episodes are gathered from the current prior ``budget / k``
    times; after each batch, ``updates_per_batch`` importance-weighted PGPE-OB updates use
    every episode gathered so far (the book: 100). This is :func:`pgpe` with
    ``n_iterations = budget / k``, ``n_episodes = k``, ``reuse="all"``, ``importance=True``,
    ``baseline="optimal"``; other keywords go to :func:`pgpe`. The result's rows are
    :func:`pgpe`'s: ``params[updates_per_batch * b]`` is the prior that drew batch ``b``,
    and the prior after the updates on batch ``b`` is ``params[updates_per_batch * (b + 1)]``.
    """
    budget = _positive_int("budget", budget)
    k = _positive_int("batch_size", batch_size)
    if budget % k:
        raise ValueError(f"batch_size {k} does not divide the budget {budget}")
    return pgpe(
        env,
        policy,
        prior,
        n_iterations=budget // k,
        n_episodes=k,
        horizon=horizon,
        gamma=gamma,
        learning_rate=learning_rate,
        rng=rng,
        baseline="optimal",
        reuse="all",
        importance=True,
        updates_per_batch=updates_per_batch,
        **kwargs,
    )
