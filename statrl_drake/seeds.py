"""The seeds of a run's trials: a trial's seed depends on the root seed and its index only.

Trial ``i`` of a run with root seed ``r`` gets the seed drawn from the ``i``-th child of
``np.random.SeedSequence(r)``, i.e. ``SeedSequence(r).spawn(n)[i]``, which is
``SeedSequence(r, spawn_key=(i,))`` for every ``n > i``: the seed of trial ``i`` does not
depend on how many trials are run, so ``--trials 10`` then ``--trials 50`` reuses the first ten.
The child's first 32-bit word of state is the int handed to ``run_trial`` (see
:func:`trial_seeds`); a trial makes its generators from it (``np.random.default_rng(seed)``,
``np.random.SeedSequence(seed).spawn(k)``, Drake's ``RandomGenerator(seed)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["seed_of", "trial_seeds"]


def trial_seeds(root_seed: int, n_trials: int) -> list[int]:
    """The seeds of trials ``0 .. n_trials - 1`` of a run with the given root seed.

    Parameters
    ----------
    root_seed : int
        Non-negative root seed of the run.
    n_trials : int
        How many seeds to make.

    Returns
    -------
    list of int
        ``seeds[i]`` is the first 32-bit word of ``np.random.SeedSequence(root_seed).spawn(
        n_trials)[i]``; it depends on ``root_seed`` and ``i`` only, not on ``n_trials``.
    """
    check_int("root_seed", root_seed, minimum=0)
    check_int("n_trials", n_trials, minimum=0)
    return [_first_word(child) for child in np.random.SeedSequence(root_seed).spawn(n_trials)]


def seed_of(root_seed: int, index: int) -> int:
    """Trial ``index``'s seed, ``trial_seeds(root_seed, n)[index]`` for any ``n > index``,
    without spawning the children before it."""
    check_int("root_seed", root_seed, minimum=0)
    check_int("index", index, minimum=0)
    return _first_word(np.random.SeedSequence(root_seed, spawn_key=(index,)))


def _first_word(sequence: np.random.SeedSequence) -> int:
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def check_int(name: str, value: Any, *, minimum: int) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``value`` is an int (not a bool) of at
    least ``minimum``: a root seed, a trial count, a number of workers."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
