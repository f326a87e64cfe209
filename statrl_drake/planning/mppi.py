"""Model-predictive path integral control, MPPI (Williams et al. 2017, information-theoretic
MPC), over open-loop action sequences."""

from __future__ import annotations

import numpy as np

from statrl_drake.planning.base import Plan, SequencePlanner, check_positive
from statrl_drake.planning.models import Tiled

__all__ = ["MPPIPlanner", "softmax_weights"]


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
        self.temperature = check_positive("temperature", temperature)
        self.noise_std = check_positive("noise_std", noise_std)
        self._scale: Tiled | None = None
        self._scale_key: tuple | None = None  # what _scale was built from

    def _plan(self, model, states, mean, rng) -> Plan:
        n, h, da = mean.shape
        shape = (n, self.population, h, da)
        sd = self._noise_scale(shape)
        u = mean
        for _ in range(self.iterations):
            # clip(u + sd eps), computed in place in the noise's buffer
            cand = rng.standard_normal(shape)
            np.multiply(cand, sd, out=cand)
            np.add(cand, u[:, None], out=cand)
            self.clip(cand, out=cand)
            score = self.scores(model, states, cand, rng)
            w = softmax_weights(score / self.temperature)  # (N, P)
            u = u + np.einsum("np,nphd->nhd", w, np.subtract(cand, u[:, None], out=cand))
            value = np.sum(w * score, axis=1)
        calls = n * self.population * self.n_samples * self.iterations
        return Plan(self.clip(u), value, calls)

    def _noise_scale(self, shape: tuple[int, ...]) -> np.ndarray:
        """``noise_std`` times the box's half-width, broadcast to ``shape``."""
        key = (self.noise_std, self.action_low, self.action_high)
        old = self._scale_key
        if old is None or any(a is not b for a, b in zip(key, old, strict=True)):
            self._scale = Tiled(self.noise_std * 0.5 * (self.action_high - self.action_low))
            self._scale_key = key
        return self._scale(shape)


def softmax_weights(logw: np.ndarray) -> np.ndarray:
    """Row-wise softmax ``exp(l - logsumexp(l))`` of ``logw (N, P)``, in log space.

    The operations of :func:`scipy.special.logsumexp` (the maximal terms, ties included,
    kept out of the sum and added back through ``log1p``), done directly in numpy: the same
    weights to the last bit at a fraction of the wrapper's cost. ``logw`` must be finite.
    """
    top = logw.max(axis=1, keepdims=True)
    is_top = logw == top
    terms = np.exp(logw - top)
    terms[is_top] = 0.0  # exp(-inf): scipy sets the maximal terms to -inf
    rest = terms.sum(axis=1, keepdims=True)
    count = is_top.sum(axis=1, keepdims=True, dtype=logw.dtype)
    if np.any(count > 1):
        rest = np.where(rest == 0, rest, rest / count)
        return np.exp(logw - (np.log1p(rest) + np.log(count) + top))
    # one maximum per row: rest / 1 = rest and log1p(rest) + log(1) = log1p(rest) exactly
    return np.exp(logw - (np.log1p(rest) + top))
