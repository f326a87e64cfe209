"""CMA-ES on the parameters of a deterministic policy: the outside baseline for ch. 9.

Not a method of the book. It is what a practitioner would try instead of PGPE on a
reaching task: the covariance matrix adaptation evolution strategy (Hansen & Ostermeier
2001) from the ``cma`` package (an optional extra, ``pip install statrl_drake[cma]``),
searching the same parameter vector PGPE's prior is placed on, with the same budget of
episodes. Each candidate is scored by the discounted return of one episode, the same
return PGPE's gradient uses.

Randomness: ``cma`` draws from numpy's global generator, seeded through its ``seed`` option;
we pass a seed drawn from the caller's Generator, so the same seed gives the same run, but
the global numpy state is changed as a side effect (the package offers no other way).
"""

from __future__ import annotations

import numpy as np

from statrl_drake.rollout import FixedSamples
from statrl_drake.search.common import SearchCallback, SearchResult, SearchStep

__all__ = ["cma_es"]


def _import_cma():
    try:
        import cma
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise ImportError(
            "CMA-ES needs the optional 'cma' package: pip install 'statrl_drake[cma]'"
        ) from err
    return cma


def _evaluate(env, policy, params: np.ndarray, horizon: int, gamma: float, rng) -> np.ndarray:
    # One candidate per episode, in order, through the one sampler protocol.
    sampler = FixedSamples(params)
    episodes = env.rollout(policy, params.shape[0], horizon, rng, param_sampler=sampler)
    return episodes.returns(gamma)


def cma_es(
    env,
    policy,
    *,
    x0: np.ndarray,
    sigma0: float,
    episode_budget: int,
    horizon: int,
    gamma: float,
    rng: np.random.Generator,
    popsize: int | None = None,
    test_episodes: int = 0,
    callback: SearchCallback | None = None,
) -> SearchResult:
    """Maximise the one-episode return over ``policy.params`` with CMA-ES.

    Returns the :class:`~statrl_drake.search.common.SearchResult` of the other search
    drivers, one row per generation: ``params (K + 1, B)`` the distribution means before the
    first generation and after each; ``returns`` the mean return of each generation's
    candidates; ``n_samples`` the candidates of each generation (their cumulative sum is
    the episodes spent); ``gradient_norms`` the length of each move of the mean (CMA-ES has
    no gradient; RWR reports its update the same way); ``effective_sample_sizes`` CMA-ES's
    variance-effective selection mass ``mu_eff``; ``baselines``, ``max_log_weights`` and
    ``resets`` zero (none is used); ``test_returns`` the test returns of every mean.

    Parameters
    ----------
    env:
        Any task with ``rollout(policy, n, horizon, rng, param_sampler=...)``.
    policy:
        A deterministic policy whose ``params`` are searched (e.g.
        :class:`~statrl_drake.policies.DeterministicLinearPolicy`).
    x0, sigma0:
        Initial mean and step size (PGPE's initial prior mean and deviation are the natural
        match).
    episode_budget:
        Total training episodes; the last generation may be cut short of it.
    popsize:
        Candidates per generation; ``None`` uses the package default ``4 + 3 ln B``.
    test_episodes:
        Fresh episodes to score each generation's mean (never used for learning).
    callback:
        ``callback(step)`` after every generation, ``step`` a
        :class:`~statrl_drake.search.common.SearchStep` (``current`` the new mean,
        ``estimate`` None, ``test_return`` this generation's test return if any, ``info``
        the step size ``sigma`` and the episodes spent); a true return stops the run.
    """
    cma = _import_cma()
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (policy.n_params,):
        raise ValueError(f"x0 has shape {x0.shape}, expected ({policy.n_params},)")
    if not (sigma0 > 0 and episode_budget >= 1):
        raise ValueError("sigma0 must be positive and episode_budget at least 1")
    options = {"seed": int(rng.integers(1, 2**31 - 1)), "verbose": -9}
    if popsize is not None:
        options["popsize"] = int(popsize)
    es = cma.CMAEvolutionStrategy(x0, float(sigma0), options)
    means, counts, returns = [x0.copy()], [], []
    tests = []
    if test_episodes:
        tests.append(
            float(
                np.mean(
                    _evaluate(env, policy, np.tile(x0, (test_episodes, 1)), horizon, gamma, rng)
                )
            )
        )
    used = 0
    while used < episode_budget:
        candidates = np.asarray(es.ask())
        candidates = candidates[: episode_budget - used]
        scores = _evaluate(env, policy, candidates, horizon, gamma, rng)
        if candidates.shape[0] < es.popsize:
            # A partial last generation: CMA-ES cannot be told fewer candidates; stop here.
            best = candidates[np.argmax(scores)]
            mean = best
        else:
            es.tell(list(candidates), list(-scores))
            mean = np.asarray(es.mean)
        used += candidates.shape[0]
        means.append(np.array(mean, dtype=float))
        counts.append(int(candidates.shape[0]))
        returns.append(float(np.mean(scores)))
        score = None
        if test_episodes:
            tiled = np.tile(means[-1], (test_episodes, 1))
            score = float(np.mean(_evaluate(env, policy, tiled, horizon, gamma, rng)))
            tests.append(score)
        if callback is not None:
            info = {"sigma": float(es.sigma), "episodes": used}
            if callback(SearchStep(len(returns) - 1, means[-1].copy(), None, score, info)):
                break
    k = len(returns)
    params = np.array(means)
    return SearchResult(
        params=params,
        returns=np.array(returns),
        gradient_norms=np.linalg.norm(np.diff(params, axis=0), axis=1),
        max_log_weights=np.zeros(k),
        baselines=np.zeros(k),
        effective_sample_sizes=np.full(k, float(es.sp.weights.mueff)),
        n_samples=np.array(counts, dtype=np.int64),
        resets=np.zeros(k, dtype=np.int64),
        test_returns=np.array(tests) if test_episodes else None,
    )
