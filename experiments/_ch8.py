"""Shared by the ch. 8 experiments: the methods on the ball-balancing task (§8.3).

Methods (all start from the book's policy, ``mu_1`` of §8.3 and ``sigma_1 = 0.1``, one
Gaussian policy per tray axis; a config's ``mean_scale`` and ``sigma`` scale that start):

========  ================================================================================
``niw``   sample reuse with ``nu = 0`` (the plain RWR formulas on every batch so far)
``piw``   sample reuse with ``nu = 1`` (per-decision importance weights)
``rrr``   sample reuse with ``nu`` chosen by 5-fold IWCV from {0, .25, .5, .75, 1} at every
          iteration, per axis
``rwr``   outside line: RWR without reuse, each update on its own 10 fresh episodes (the
          textbook RWR, as MushroomRL ships it)
``cma_es``  outside line: CMA-ES on the 18 mean parameters of the deterministic policy
          (``sigma0`` 0.1, 10 candidates per generation), the same episode budget
========  ================================================================================

Returns are the sum of the two axes' discounted returns (``gamma`` 0.99, ``T`` 20; at most
``2 sum_t 0.99^t = 36.4``), measured on fresh test episodes never used for learning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.drake.ball_balancing import (
    BOOK_MU,
    CENTER_SETS,
    BallBalancing,
    book_policy,
    with_options,
)
from statrl_drake.drake.scenario import load_scenario
from statrl_drake.features import GaussianKernel
from statrl_drake.policies import DeterministicLinearPolicy
from statrl_drake.search.rwr import IndependentPolicies, rwr

BOOK_METHODS = ("niw", "piw", "rrr")
OUTSIDE_METHODS = ("rwr", "cma_es")
METHOD_LABELS = {
    "niw": "NIW (nu = 0)",
    "piw": "PIW (nu = 1)",
    "rrr": "RRR (nu by IWCV)",
    "rwr": "RWR, no reuse (outside)",
    "cma_es": "CMA-ES (outside)",
}
_NU = {"niw": 0.0, "piw": 1.0, "rrr": "iwcv", "rwr": 0.0}


@dataclass
class LearningFields:
    """The settings :func:`run_method` learns with, shared by the ch. 8 experiments' Configs
    (which subclass it; defaults: the book's protocol)."""

    n_iterations: int = 10
    """Policy updates (the book's axis: 10)."""
    n_episodes: int = 10
    """New episodes per iteration (N = 10)."""
    horizon: int = 20
    """Decisions per episode (T = 20, 4 s)."""
    gamma: float = 0.99
    """Discount factor."""
    sigma: float = 0.1
    """Initial policy deviation (the book's sigma_1); CMA-ES's initial step size."""
    mean_scale: float = 1.0
    """Multiplies the book's initial mean ``mu_1`` (and CMA-ES's start). The scaled protocol
    ``mean_scale=0.1, sigma=0.01`` starts from the book's policy shrunk tenfold, small
    enough to keep the ball on this tray (see :mod:`statrl_drake.experiments.fig8_5`)."""
    n_folds: int = 5
    """Folds of the IWCV choice of nu (K = 5)."""
    test_episodes: int = 20
    """Fresh test episodes per evaluation (the book: 20)."""
    interpolation: str = "book"
    """Desired joint path between decisions: the book's ``a_t + u adot_t`` as printed, or
    ``continuous`` (``a_{t-1} + u adot_t``); see :mod:`statrl_drake.drake.ball_balancing`."""
    pitch_axis_sign: float = 1.0
    """Orientation of ``x_pitch`` (1: tray +x, -1: tray -x, the roll axis' convention);
    see :attr:`statrl_drake.drake.scenario.BallOnTraySpec.pitch_axis_sign`."""
    kernel_centers: str = "printed"
    """The 9 kernel centres: ``printed`` (§8.3 as printed) or ``grid`` (the 3 x 3 grid it
    nearly is); see :data:`statrl_drake.drake.ball_balancing.GRID_CENTERS`."""


def make_env(interpolation: str, pitch_axis_sign: float) -> BallBalancing:
    """The task with target ``interpolation`` (``book`` or ``continuous``) and
    ``pitch_axis_sign`` (orientation of ``x_pitch``)."""
    scenario = load_scenario("ball_balancing")
    return BallBalancing(with_options(scenario, interpolation, float(pitch_axis_sign)))


def initial_mean(mean_scale: float) -> np.ndarray:
    """The initial kernel weights of each axis: the book's ``mu_1`` times ``mean_scale``."""
    return BOOK_MU * float(mean_scale)


def deterministic_policy(centers: str = "printed") -> IndependentPolicies:
    """The book's two subsystems with deterministic means (what CMA-ES searches)."""
    features = GaussianKernel(CENTER_SETS[centers], sigma=0.1)
    parts = [DeterministicLinearPolicy(features, 1, BOOK_MU.copy()) for _ in range(2)]
    return IndependentPolicies(parts, [[0, 1], [2, 3]])


def run_method(method: str, env: BallBalancing, config, seed: int, progress=None) -> dict:
    """Learn with ``method`` under ``config``'s :class:`LearningFields`; test returns after
    every update (index 0: the initial policy)."""
    rng = np.random.default_rng(seed)
    mu = initial_mean(config.mean_scale)
    if method == "cma_es":
        from statrl_drake.search.cmaes import cma_es

        result = cma_es(
            env,
            deterministic_policy(config.kernel_centers),
            x0=np.concatenate([mu, mu]),
            sigma0=config.sigma,
            episode_budget=config.n_iterations * config.n_episodes,
            horizon=config.horizon,
            gamma=config.gamma,
            rng=rng,
            popsize=config.n_episodes,
            test_episodes=config.test_episodes,
        )
        if progress is not None:
            progress(config.n_iterations)
        return {
            "test_returns": result.test_returns.tolist(),
            "episodes": [0] + np.cumsum(result.n_samples).tolist(),
            "final": result.params[-1].tolist(),
        }
    nus: list[list[float]] = []

    def callback(step):
        nus.append([float(v) for v in step.info["nu"]])
        if progress is not None:
            progress(step.iteration + 1)

    result = rwr(
        env,
        book_policy(sigma=config.sigma, mu=mu, centers=config.kernel_centers),
        n_iterations=config.n_iterations,
        n_episodes=config.n_episodes,
        horizon=config.horizon,
        gamma=config.gamma,
        rng=rng,
        nu=_NU[method],
        reuse=None if method == "rwr" else "all",
        n_folds=config.n_folds,
        test_episodes=config.test_episodes,
        callback=callback,
    )
    tests = None if result.test_returns is None else result.test_returns.tolist()
    return {
        "test_returns": tests,
        "train_returns": result.returns.tolist(),
        "nu": nus,
        "params": result.params.tolist(),
        "final": result.params[-1].tolist(),
    }


def policy_of(method: str, params, centers: str = "printed") -> IndependentPolicies:
    """The learned policy of a method's parameter vector (deterministic for CMA-ES)."""
    if method == "cma_es":
        policy = deterministic_policy(centers)
    else:
        policy = book_policy(centers=centers)
    policy.params = np.asarray(params, dtype=float)
    return policy
