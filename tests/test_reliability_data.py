"""Episodes.load on damaged and foreign files: always EpisodesFileError, never a guess."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import check_every_flipped_byte

from statrl_drake.data import Episodes, EpisodesFileError


def _episodes() -> Episodes:
    rng = np.random.default_rng(0)
    return Episodes(
        rng.normal(size=(3, 5, 2)),
        rng.integers(0, 3, size=(3, 4, 1)),
        rng.normal(size=(3, 4)),
        n_actions=3,
        logp_behavior=np.zeros((3, 4)),
    )


def _same(a: Episodes, b: Episodes) -> bool:
    names = ("states", "actions", "rewards", "logp_behavior")
    return a.n_actions == b.n_actions and all(
        np.array_equal(getattr(a, n), getattr(b, n)) for n in names
    )


def test_every_flipped_byte_loads_the_same_episodes_or_raises_episodes_file_error(tmp_path):
    good = tmp_path / "good.npz"
    original = _episodes()
    original.save(good)

    def check_loaded(loaded, offset):
        assert _same(loaded, original), f"byte {offset} changed the data silently"

    damaged = tmp_path / "damaged.npz"
    check_every_flipped_byte(good, damaged, Episodes.load, EpisodesFileError, check_loaded)


def test_a_plain_npy_file_is_refused(tmp_path):
    path = tmp_path / "states.npy"
    np.save(path, np.zeros((3, 5, 2)))
    with pytest.raises(EpisodesFileError, match="not an .npz archive"):
        Episodes.load(path)


_BASE = {
    "format_version": np.array(1),
    "states": np.zeros((2, 3, 1)),
    "actions": np.zeros((2, 2, 1), dtype=np.int64),
    "rewards": np.zeros((2, 2)),
    "n_actions": np.array(3),
}


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"n_actions": np.array(2.7)}, "n_actions"),
        ({"n_actions": np.array([3, 3])}, "n_actions"),
        ({"n_actions": np.array("3")}, "n_actions"),
        ({"n_actions": np.array(True)}, "n_actions"),
        ({"format_version": np.array([1, 1])}, "format_version"),
        ({"format_version": np.array("1")}, "format_version"),
        ({"format_version": np.array(1.5)}, "format_version"),
        ({"states": np.array([["0.0", "1.0", "2.0"]] * 2)}, "states"),
        ({"rewards": np.array([["a", "b"]] * 2)}, "rewards"),
    ],
)
def test_bad_metadata_and_non_numeric_arrays_are_refused(tmp_path, changes, message):
    path = tmp_path / "bad.npz"
    np.savez(path, **{**_BASE, **changes})
    with pytest.raises(EpisodesFileError, match=message):
        Episodes.load(path)


def test_the_base_file_of_these_cases_loads(tmp_path):
    path = tmp_path / "ok.npz"
    np.savez(path, **_BASE)
    assert Episodes.load(path).n_actions == 3


@pytest.mark.parametrize("n_actions", [2.7, "3", True, np.float64(2.5)])
def test_a_non_integer_n_actions_is_refused_not_truncated(n_actions):
    with pytest.raises(ValueError, match="n_actions"):
        Episodes(
            np.zeros((1, 3, 1)), np.zeros((1, 2, 1), int), np.zeros((1, 2)), n_actions=n_actions
        )


def test_an_integral_n_actions_of_another_type_is_accepted():
    e = Episodes(np.zeros((1, 3, 1)), np.zeros((1, 2, 1), int), np.zeros((1, 2)), n_actions=3.0)
    assert e.n_actions == 3 and isinstance(e.n_actions, int)
    e = Episodes(
        np.zeros((1, 3, 1)), np.zeros((1, 2, 1), int), np.zeros((1, 2)), n_actions=np.int32(3)
    )
    assert e.n_actions == 3 and isinstance(e.n_actions, int)
