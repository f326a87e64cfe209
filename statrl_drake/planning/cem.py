"""The cross-entropy method over action sequences (Rubinstein 1999; as MPC: PETS, Chua et
al. 2018)."""

from __future__ import annotations

import numpy as np

from statrl_drake.planning.base import Plan, SequencePlanner, check_integer, check_positive

__all__ = ["CEMPlanner"]


class CEMPlanner(SequencePlanner):
    """Cross-entropy method: refit a diagonal Gaussian over sequences to the best candidates.

    Per start state and iteration: draw ``population`` sequences from ``N(mean, std^2)``
    (per step and action coordinate), clip them into the action box, score each by its mean
    return over ``n_samples`` model trajectories, and set ``mean``/``std`` to the mean and
    standard deviation of the ``elites`` best (``std`` floored at ``min_std`` times the
    box's half-width). The plan is the last mean (PETS' choice; it is the elites' average,
    a point the model did not score itself). ``mean`` starts at ``init`` (a receding-horizon
    controller passes the shifted previous plan), ``std`` at ``init_std`` times the box's
    half-width at every decision.

    Parameters (besides those of :class:`~statrl_drake.planning.base.SequencePlanner`)
    -----------------------------------------------------------------------------------
    elites : int
        Candidates kept per iteration (``<= population``).
    init_std : float
        Initial standard deviation, as a fraction of the box's half-width (0.5 default).
    min_std : float
        Floor of the standard deviation, same units.
    smoothing : float
        ``alpha`` in ``mean <- alpha mean + (1 - alpha) elite mean`` (and the same for
        ``std``): PETS uses 0.1; 0 refits outright. It slows the collapse of ``std`` that
        otherwise stops CEM short of the optimum in many dimensions.
    """

    def __init__(
        self,
        action_low,
        action_high,
        *,
        horizon: int = 10,
        population: int = 500,
        elites: int = 50,
        iterations: int = 3,
        n_samples: int = 1,
        gamma: float = 1.0,
        init_std: float = 0.5,
        min_std: float = 0.01,
        smoothing: float = 0.0,
    ) -> None:
        super().__init__(
            action_low,
            action_high,
            horizon=horizon,
            population=population,
            iterations=iterations,
            n_samples=n_samples,
            gamma=gamma,
        )
        self.elites = check_integer("elites", elites)
        if self.elites > self.population:
            raise ValueError(f"elites ({elites}) must be <= population ({population})")
        self.init_std = check_positive("init_std", init_std)
        if not (0 <= min_std <= self.init_std):
            raise ValueError(f"min_std must be in [0, init_std], got {min_std}")
        self.min_std = float(min_std)
        if not 0.0 <= smoothing < 1.0:
            raise ValueError(f"smoothing must be in [0, 1), got {smoothing}")
        self.smoothing = float(smoothing)

    def _plan(self, model, states, mean, rng) -> Plan:
        n, h, da = mean.shape
        half = 0.5 * (self.action_high - self.action_low)
        std = np.broadcast_to(self.init_std * half, mean.shape).copy()
        floor = self.min_std * half
        rows = np.arange(n)[:, None]
        keep = self.smoothing
        for _ in range(self.iterations):
            # clip(mean + std eps), computed in place in the noise's buffer
            cand = rng.standard_normal((n, self.population, h, da))
            np.multiply(cand, std[:, None], out=cand)
            np.add(cand, mean[:, None], out=cand)
            self.clip(cand, out=cand)
            score = self.scores(model, states, cand, rng)
            best = np.argsort(-score, axis=1, kind="stable")[:, : self.elites]
            elite_mean, elite_std = _mean_std(cand[rows, best])  # over (N, E, H, da)'s E
            if keep:
                elite_mean = keep * mean + (1.0 - keep) * elite_mean
                elite_std = keep * std + (1.0 - keep) * elite_std
            mean, std = elite_mean, np.maximum(elite_std, floor)
            value = score[rows, best].mean(axis=1)
        calls = n * self.population * self.n_samples * self.iterations
        return Plan(self.clip(mean), value, calls)


def _mean_std(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x.mean(axis=1)`` and ``x.std(axis=1)`` with the operations numpy uses for them (the
    same numbers), sharing the mean and skipping their Python wrappers."""
    n = x.shape[1]
    mean = x.sum(axis=1) / n
    dev = x - mean[:, None]
    np.multiply(dev, dev, out=dev)
    return mean, np.sqrt(dev.sum(axis=1) / n)
