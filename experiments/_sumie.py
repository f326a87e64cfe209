"""Shared by the §7.4 experiments (fig7_11, fig7_12, fig7_13): a trained brush policy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.sumie import brush as B
from statrl_drake.sumie import env as E
from statrl_drake.sumie import shapes as S


@dataclass
class TrainedBrush:
    """The training settings of :func:`trained`, shared by those experiments' configs
    (Figure 7.9's protocol; the book gives no number of updates or step length)."""

    n_iterations: int = 50
    """REINFORCE updates."""
    n_episodes: int = 300
    """Episodes per update N."""
    horizon: int = 32
    """Moves per episode T."""
    gamma: float = 0.99
    learning_rate: float = 0.1
    """Length of the normalised REINFORCE step."""
    n_train_shapes: int = 80
    """Training shapes in the queue (the first n of the library)."""
    params: dict | None = None
    """Optional trained parameters per style (skips training)."""
    reward: str = "graded"
    """Reading of the brush reward: ``"graded"`` or ``"capped"`` (:mod:`.sumie.brush`)."""


def trained(config, style: str, seed: int, callback=None):
    """``(policy, SearchResult or None)``: ``config.params[style]`` if given, else a policy
    trained as in Figure 7.9 with the config's settings."""
    given = (config.params or {}).get(style)
    if given is not None:
        return E.policy_with(given), None
    result = E.train(
        S.training_library(n=config.n_train_shapes),
        style,
        n_iterations=config.n_iterations,
        n_episodes=config.n_episodes,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        rng=np.random.default_rng(seed),
        callback=callback,
        reward=reward_of(config),
    )
    return E.policy_with(result.final_params), result


def reward_of(config) -> str:
    """The config's reading of the brush reward (the default reading if it is empty)."""
    return config.reward or B.DEFAULT_REWARD


def save_rgb(path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), cv2.cvtColor(np.asarray(rgb, np.uint8), cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
