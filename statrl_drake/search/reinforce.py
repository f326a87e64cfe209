"""REINFORCE: likelihood-ratio policy gradients with the optimal baseline (book §7.2).

For a stochastic policy ``pi(a|s, theta)`` and episodes ``h_n`` with returns
``R(h_n) = sum_t gamma^(t-1) r_t``, the gradient of ``J(theta) = E[R(h)]`` is estimated by

    grad J ~ (1/N) sum_n (R(h_n) - xi) g_n,    g_n = sum_t grad log pi(a_{t,n} | s_{t,n}, theta)

(§7.2.1 with the baseline ``xi`` of §7.2.2). ``xi = 0`` is plain REINFORCE (Williams 1992);
the optimal constant baseline of Peters & Schaal (2006) is

    xi* = E[R(h) ||g||^2] / E[||g||^2],

with the expectations replaced by sample averages, as the book does (REINFORCE-OB, §9.2.4).
Estimated from the same episodes it is applied to, ``xi*`` makes the estimator consistent
but biased by ``O(1/N)``, shrinking it toward zero (on the §7.3.2 task with ``T = 5`` and
``N = 20`` we measured about 15%); a constant baseline keeps it unbiased.

Sample reuse (IW-REINFORCE-OB, compared with IW-PGPE-OB in §9.3.3). Episodes drawn by
behaviour policies ``pi'_n`` are re-weighted by ``w_n = prod_t pi(a_t|s_t) / pi'_n(a_t|s_t)``:

    grad J ~ (1/N) sum_n w_n (R_n - xi) g_n,    xi* = E[w^2 R ||g||^2] / E[w^2 ||g||^2].

The book prints this baseline only for PGPE (§9.3.2, Zhao et al. 2013). Ours is the same
derivation with ``g_n`` in place of PGPE's ``grad log p(theta_n | rho)``: the estimator's
trace-variance is ``E[w^2 (R - xi)^2 ||g||^2] - ||grad J||^2``, because the subtracted term
``E[w xi g] = xi E_pi[g] = 0`` leaves the mean unchanged, and setting its derivative in
``xi`` to zero gives the ratio above. With all ``w_n = 1`` it is Peters & Schaal's.

The module also holds the learning driver :func:`reinforce` (vanilla or natural gradient
ascent, on- or off-policy).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from statrl_drake import importance as _iw
from statrl_drake.data import Episodes
from statrl_drake.policies import GaussianLinearPolicy
from statrl_drake.search.common import (
    DEVIATION_RESET,
    GradientEstimate,
    ReuseWindow,
    SearchCallback,
    SearchHistory,
    SearchResult,
    SearchStep,
    ascent_step,
    check_driver_args,
    optimal_baseline,
    positive_int,
    reset_nonpositive,
    scaled_estimate,
    step_scores,
    unscale,
)
from statrl_drake.search.natural import check_estimator, natural_direction, scaled_fisher

__all__ = [
    "optimal_baseline",
    "reinforce",
    "reinforce_gradient",
    "step_scores",
]


def reinforce_gradient(
    episodes: Episodes,
    policy,
    gamma: float,
    baseline: str | float = "none",
    log_weights=None,
) -> GradientEstimate:
    """The REINFORCE gradient estimate (§7.2.1-7.2.2), optionally importance weighted.

    Parameters
    ----------
    episodes : Episodes
        ``N`` episodes; for ``log_weights=None`` they must come from ``policy`` itself.
    policy
        Any policy with ``grad_log_prob(states, actions)`` (rows ``d log pi / d params``),
        e.g. :class:`~statrl_drake.policies.GaussianLinearPolicy` (eq. 7.1), evaluated at
        its current ``params`` (the target).
    gamma : float
        Discount of the returns ``R(h) = sum_t gamma^(t-1) r_t``.
    baseline : {"none", "optimal"} or float
        No baseline (REINFORCE), the (IW) optimal baseline estimated from the same samples
        (REINFORCE-OB, IW-REINFORCE-OB; see the module docstring), or a given constant.
    log_weights : array_like, shape (N,), optional
        Per-episode log importance weights ``log w_n`` of the target against the policy that
        collected episode ``n``, e.g. ``importance.log_episode_weights(
        importance.target_log_probs(policy, episodes), episodes.logp_behavior)``, possibly
        truncated or flattened. ``-inf`` (weight 0) is allowed.

    Returns
    -------
    GradientEstimate
        ``grad = (1/N) sum_n w_n (R_n - xi) g_n`` and the per-episode terms.

    Raises
    ------
    ValueError
        For a bad ``baseline``/``log_weights``, or weights so large the gradient overflows.
    """
    terms, xi, _, _, m, ess = scaled_estimate(episodes, policy, gamma, baseline, log_weights)
    terms = unscale(terms, m, "gradient")
    return GradientEstimate(
        grad=terms.mean(axis=0),
        baseline=xi,
        n_samples=episodes.n_episodes,
        effective_sample_size=ess,
        max_log_weight=0.0 if log_weights is None else m,
        per_episode=terms,
    )


# -------------------------------------------------------------------- driver
_positive_int = positive_int


def _evaluate(env, policy, n: int, horizon: int, gamma: float, rng) -> float:
    return float(np.mean(env.rollout(policy, n, horizon, rng).returns(gamma)))


def _window_log_weights(window: ReuseWindow, policy, truncate, importance: bool):
    """The window's episodes and their log-weights against the current policy.

    The newest batch was collected by the current policy: its weights are exactly 1.
    """
    batches = window.batches
    episodes = Episodes.concatenate(batches) if len(batches) > 1 else batches[0]
    if len(batches) == 1 or not importance:
        return episodes, None
    log_w = _iw.log_episode_weights(_iw.target_log_probs(policy, episodes), episodes.logp_behavior)
    log_w[-batches[-1].n_episodes :] = 0.0
    if truncate is not None:
        log_w = _iw.truncate(log_w, truncate)
    return episodes, log_w


def reinforce(
    env,
    policy,
    *,
    n_iterations: int,
    n_episodes: int,
    horizon: int,
    gamma: float,
    learning_rate: float,
    rng: np.random.Generator,
    baseline: str | float = "optimal",
    natural: bool = False,
    fisher: str = "trajectory",
    fisher_lam: float = 0.0,
    reuse: None | str | int = None,
    importance: bool = True,
    truncate: float | None = None,
    step: str = "normalized",
    sigma_reset: float = DEVIATION_RESET,
    test_episodes: int = 0,
    callback: SearchCallback | None = None,
) -> SearchResult:
    """Policy-gradient ascent with REINFORCE estimates (§7.2) or natural gradients (§7.3).

    Each iteration collects ``n_episodes`` episodes with the current policy
    (``env.rollout(policy, N, T, rng)``), estimates the gradient on the samples of the reuse
    window, and steps the parameters. Variants:

    =========================  ==========================================================
    REINFORCE / REINFORCE-OB   ``baseline="none"`` / ``"optimal"``
    natural gradient           ``natural=True`` (:func:`~statrl_drake.search.natural.
                               natural_gradient`, Fisher estimator ``fisher``)
    IW-REINFORCE-OB            ``reuse="all"`` or ``k`` (the last ``k`` batches, the
                               current one included), weights of the whole episode
    NIW                        ``reuse`` with ``importance=False`` (inconsistent; §9.3.1)
    truncated IW               ``truncate=c``: weights ``min(w, c)`` (§9.3.3.3)
    =========================  ==========================================================

    Step rule. The book's update is ``theta <- theta + eps grad J`` (§7.2.1) or
    ``theta + eps F^-1 grad J`` (§7.3.1), without a value for ``eps`` or a normalisation
    (§7.3.2 and §9.2.4 state none). ``step="plain"`` is that rule. ``step="normalized"``
    (the default, our choice, also PGPE's in this package) moves a distance ``eps`` in the
    metric of the method: ``eps g / ||g||`` for the vanilla gradient and
    ``eps F^-1 g / sqrt(g^T F^-1 g)`` (a fixed KL divergence ``~eps^2``) for the natural
    one; see :func:`~statrl_drake.search.common.ascent_step`.

    Keeping ``sigma > 0``. For a :class:`~statrl_drake.policies.GaussianLinearPolicy` a
    step that makes ``sigma <= 0`` sets it to ``sigma_reset`` (0.05), the rule of §9.2.4.3.
    Other policies' parameters are stepped as they are.

    Parameters
    ----------
    env
        Anything with ``rollout(policy, n_episodes, horizon, rng) -> Episodes`` that fills
        ``Episodes.logp_behavior`` (needed for importance-weighted reuse).
    policy
        The initial policy, with ``grad_log_prob`` and ``log_prob``; copied, not modified.
    n_iterations, n_episodes, horizon
        Updates ``K``, new episodes per update ``N``, episode length ``T``.
    gamma : float
        Discount of the returns.
    learning_rate : float
        ``eps > 0``.
    rng : numpy.random.Generator
        Draws everything; the test episodes use a child generator (``rng.spawn``), so
        turning them on or off does not change the learning run.
    baseline : {"none", "optimal"} or float
    natural : bool
        Natural instead of vanilla gradient.
    fisher : {"trajectory", "per_step"}
        The Fisher estimator (see :func:`~statrl_drake.search.natural.fisher_information`).
    fisher_lam : float
        Ridge ``lam`` of the solve ``(F + lam I)^-1 g``.
    reuse : None, "all" or int
        Which batches each update uses: the current one, all so far, or the last ``k``.
    importance : bool
        Weight reused episodes (IW) or not (NIW).
    truncate : float, optional
        Cap ``c`` of the truncated weights (needs ``importance``).
    step : {"normalized", "plain"}
    sigma_reset : float
        The value a non-positive ``sigma`` is reset to.
    test_episodes : int
        Fresh episodes per evaluation (0: none).
    callback : callable, optional
        ``callback(step)`` after each update, ``step`` a
        :class:`~statrl_drake.search.common.SearchStep` (``step.current`` is the updated
        working copy of the policy; do not modify it). Returning True stops the run.

    Returns
    -------
    SearchResult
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
    window = ReuseWindow(reuse)
    if natural:
        # Imported here: natural.py builds on this module's estimator.
        check_estimator(fisher)
        if not (np.isfinite(fisher_lam) and fisher_lam >= 0):
            raise ValueError(f"fisher_lam must be a finite number >= 0, got {fisher_lam}")

    policy = copy.deepcopy(policy)
    sigma_index = [-1] if isinstance(policy, GaussianLinearPolicy) else []
    test_rng = rng.spawn(1)[0] if test_episodes else None
    history = SearchHistory(
        policy.params,
        _evaluate(env, policy, test_episodes, horizon, gamma, test_rng) if test_rng else None,
    )

    for k in range(k_max):
        batch = env.rollout(policy, n, horizon, rng)
        if batch.n_episodes != n or batch.horizon != horizon:
            raise ValueError(
                f"env.rollout returned {batch.n_episodes} episodes of T={batch.horizon}, "
                f"expected {n} of T={horizon}"
            )
        if window.window != 1 and importance and batch.logp_behavior is None:
            raise ValueError("importance-weighted reuse needs env.rollout to fill logp_behavior")
        window.add(batch)
        episodes, log_w = _window_log_weights(window, policy, truncate, importance)
        terms, xi, per_step, w, m, n_eff = scaled_estimate(episodes, policy, gamma, baseline, log_w)
        grad = terms.mean(axis=0)  # divided by exp(m); m = 0 on-policy
        if natural:
            weights = w if log_w is not None else None
            f = scaled_fisher(per_step.sum(axis=1), per_step, weights, fisher)
            # g and F both carry the factor exp(-m), so F^-1 g is unscaled if lam is scaled too.
            direction = natural_direction(grad, f, fisher_lam * math.exp(-m))
        else:
            direction = grad
        if step == "plain":
            d = direction if natural else unscale(grad, m, "gradient")
            delta = ascent_step(d, grad, learning_rate, "plain")
        elif natural:
            # The length sqrt(g^T F^-1 g) needs the unscaled g = exp(m) grad.
            delta = ascent_step(direction, grad, learning_rate, step) * math.exp(-m / 2)
        else:
            delta = ascent_step(direction, grad, learning_rate, step)
        new_params, n_reset = reset_nonpositive(policy.params + delta, sigma_index, sigma_reset)
        policy.params = new_params

        tested = None
        if test_rng:
            tested = _evaluate(env, policy, test_episodes, horizon, gamma, test_rng)
        history.add(policy.params, float(np.mean(batch.returns(gamma))),
                    float(np.linalg.norm(direction)), max_log_weight=m, baseline=xi,
                    effective_sample_size=n_eff, n_samples=episodes.n_episodes,
                    resets=n_reset, test_return=tested)  # fmt: skip
        if callback is not None:
            estimate = GradientEstimate(direction, xi, episodes.n_episodes, n_eff, m)
            step_info = SearchStep(k, policy, estimate, tested)
            if callback(step_info):
                break

    return history.result()
