"""Model-predictive path integral control, MPPI (Williams et al. 2017, information-theoretic
MPC), over open-loop action sequences."""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from statrl_drake.planning.base import Plan, SequencePlanner, _positive

__all__ = ["MPPIPlanner"]


class MPPIPlanner(SequencePlanner):
    """MPPI: move the nominal sequence by the return-weighted average of its perturbations.

    Per start state and iteration: perturb the nominal sequence ``u`` by ``eps ~ N(0,
    (noise_std * half-width)^2)`` per step and coordinate, clip each candidate ``v = clip(u
    + eps)`` into the box, score it by its mean return ``R`` over ``n_samples`` model
    trajectories, and set ``u <- u + sum_j w_j (v_j - u)`` with ``w = softmax(R /
    temperature)``, computed in log space. The weights act on the clipped perturbations
    ``v - u``, so ``u`` stays in the box. Williams et al. make one update per control step
    (``iterations=1``); more iterations refine it further on the same decision. The
    temperature is in the units of the return (rewards are maximised here, costs minimised
    in the paper: ``R = -S``); no control-cost term is added beyond the task's own reward.

    Parameters (besides those of :class:`~statrl_drake.planning.base.SequencePlanner`)
    -----------------------------------------------------------------------------------
    temperature : float
        ``lambda``; small values approach taking the best candidate, large ones the plain
        average.
    noise_std : float
        Perturbation standard deviation, as a fraction of the box's half-width.
    """

    def __init__(
        self,
        action_low,
        action_high,
        *,
        horizon: int = 10,
        population: int = 500,
        iterations: int = 1,
        n_samples: int = 1,
        gamma: float = 1.0,
        temperature: float = 1.0,
        noise_std: float = 0.5,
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
        self.temperature = _positive("temperature", temperature)
        self.noise_std = _positive("noise_std", noise_std)

    def _plan(self, model, states, mean, rng) -> Plan:
        n, h, da = mean.shape
        sd = self.noise_std * 0.5 * (self.action_high - self.action_low)
        u = mean
        for _ in range(self.iterations):
            eps = rng.standard_normal((n, self.population, h, da)) * sd
            cand = self.clip(u[:, None] + eps)
            score = self.scores(model, states, cand, rng)
            logw = score / self.temperature
            w = np.exp(logw - logsumexp(logw, axis=1, keepdims=True))  # (N, P)
            u = u + np.einsum("np,nphd->nhd", w, cand - u[:, None])
            value = np.sum(w * score, axis=1)
        calls = n * self.population * self.n_samples * self.iterations
        return Plan(self.clip(u), value, calls)
