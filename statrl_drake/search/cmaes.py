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

from dataclasses import dataclass

import numpy as np

from statrl_drake.rollout import FixedSamples

__all__ = ["CMAESResult", "cma_es"]


@dataclass(frozen=True)
class CMAESResult:
    """One CMA-ES run, a row per generation.

    ``means (K + 1, B)`` are the distribution means before the first generation and after
    each; ``episodes (K,)`` the cumulative number of episodes spent; ``returns (K,)`` the
    mean return of each generation's candidates; ``test_returns (K + 1,)`` the mean return
    of fresh test episodes of each mean (``None`` without test episodes).
    """

    means: np.ndarray
    episodes: np.ndarray
    returns: np.ndarray
    sigmas: np.ndarray
    test_returns: np.ndarray | None

    def to_dict(self) -> dict:
        out = {
            "means": self.means.tolist(),
            "episodes": self.episodes.tolist(),
            "returns": self.returns.tolist(),
            "sigmas": self.sigmas.tolist(),
        }
        if self.test_returns is not None:
            out["test_returns"] = self.test_returns.tolist()
        return out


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
) -> CMAESResult:
    """Maximise the one-episode return over ``policy.params`` with CMA-ES.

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
    means, episodes, returns, sigmas = [x0.copy()], [], [], []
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
        episodes.append(used)
        returns.append(float(np.mean(scores)))
        sigmas.append(float(es.sigma))
        if test_episodes:
            tiled = np.tile(means[-1], (test_episodes, 1))
            tests.append(float(np.mean(_evaluate(env, policy, tiled, horizon, gamma, rng))))
    return CMAESResult(
        np.array(means),
        np.array(episodes),
        np.array(returns),
        np.array(sigmas),
        np.array(tests) if test_episodes else None,
    )
