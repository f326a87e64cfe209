"""Episodes: the one sample container every learner reads.

A batch of ``N`` episodes of horizon ``T`` (the book's history samples
``h_n = [s_1, a_1, ..., s_T, a_T, s_{T+1}]``, §1.2) held as numpy arrays:

- ``states``  ``(N, T+1, ds)`` float
- ``actions`` ``(N, T, da)``; integer action indices (``da == 1``) for discrete tasks
- ``rewards`` ``(N, T)`` float, ``r_t = r(s_t, a_t, s_{t+1})``
- ``logp_behavior`` ``(N, T)`` optional: log pi_behaviour(a_t | s_t) of the policy that
  collected each action, which importance weighting needs (ch. 4, 9)
- ``policy_params`` ``(N, B)`` optional: a parameter vector drawn per episode (PGPE, ch. 9)
- ``iteration`` ``(N,)`` optional: the policy-update round that collected each episode

The container validates shapes and finiteness on construction, so a learner never has to.
Arrays are copied and made read-only: an Episodes object never changes and never aliases
its inputs.
"""

from __future__ import annotations

import dataclasses
import os
import struct
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Episodes", "EpisodesFileError", "Transitions", "as_action_indices"]

_FORMAT_VERSION = 1
_OPTIONAL = ("logp_behavior", "policy_params", "iteration")


def as_action_indices(actions, m: int, n_actions: int, name: str = "actions") -> np.ndarray:
    """Check a batch of discrete actions: ``(m,)`` or ``(m, 1)`` integers in ``[0, n_actions)``.

    Returns them as an int64 ``(m,)`` array; raises ``ValueError`` naming ``name`` otherwise.
    """
    a = np.asarray(actions)
    if a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]
    if a.shape != (m,):
        raise ValueError(f"{name} has shape {np.shape(actions)}, expected ({m},)")
    if a.size and (a.min() < 0 or a.max() >= n_actions):
        raise ValueError(
            f"{name}: action index out of range: got values in [{a.min()}, {a.max()}], "
            f"expected [0, {n_actions})"
        )
    return a.astype(np.int64)


class EpisodesFileError(ValueError):
    """A file given to :meth:`Episodes.load` is not a valid Episodes archive."""


@dataclass(frozen=True)
class Transitions:
    """Flattened ``(s, a, r, s')`` samples of a batch of episodes.

    Rows are ordered time-major, row ``N*(t-1) + n`` holding step ``t`` of episode ``n``,
    the order the book uses for its design matrix (§2.2.2). ``episode`` and ``step`` give
    each row's origin so callers can regroup (e.g. per-episode CV folds).
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    episode: np.ndarray
    step: np.ndarray

    def __len__(self) -> int:
        return self.rewards.shape[0]


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _check_finite(name: str, array: np.ndarray) -> None:
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(
            f"{name} contains NaN or inf (first at index {tuple(int(i) for i in bad)})"
        )


def _action_count(value) -> int:
    """``n_actions`` as an int >= 1; a fraction, a bool or a string is refused, not truncated."""
    integral = isinstance(value, (int, np.integer)) or (
        isinstance(value, (float, np.floating)) and float(value).is_integer()
    )
    if isinstance(value, (bool, np.bool_)) or not integral or value < 1:
        raise ValueError(f"n_actions must be an integer >= 1, got {value!r}")
    return int(value)


# Errors np.load and zipfile raise on damaged archives (a flipped byte can reach any of them).
_ARCHIVE_ERRORS = (
    zipfile.BadZipFile,
    zlib.error,
    OSError,
    ValueError,
    EOFError,
    KeyError,
    NotImplementedError,
    RuntimeError,  # zipfile: a member flagged encrypted (one flipped bit), a missing codec
)


def _check_layout(path, error: type[ValueError] = EpisodesFileError) -> None:
    """Check that the archive's members fill it without gaps, as ``np.savez`` writes them.

    A damaged central directory can hide a member (e.g. a comment length that swallows the
    next entry); zip checksums cover member data only, so without this an optional array
    would silently go missing. Raises ``error``.
    """
    with zipfile.ZipFile(path) as archive, open(path, "rb") as handle:
        end = 0
        for info in sorted(archive.infolist(), key=lambda info: info.header_offset):
            if info.flag_bits & 0x08:  # sizes in a data descriptor: not written by np.savez
                return
            handle.seek(info.header_offset)
            header = handle.read(30)
            if info.header_offset != end or len(header) < 30 or header[:4] != b"PK\x03\x04":
                raise error(f"{path}: the archive has a damaged directory")
            name_length, extra_length = struct.unpack("<HH", header[26:30])
            end = info.header_offset + 30 + name_length + extra_length + info.compress_size
        if end != getattr(archive, "start_dir", end):
            raise error(f"{path}: the archive has a damaged directory")


def read_npz(
    path: str | os.PathLike, error: type[ValueError], kind: str, writer: str
) -> dict[str, np.ndarray]:
    """Every array of an ``.npz`` archive, read without pickle and checked whole.

    Shared by :meth:`Episodes.load` and :func:`statrl_drake.io.load`. ``kind`` names the
    file type in messages (``"Episodes"``) and ``writer`` the function that writes it.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    error
        If the file is damaged (a bad checksum, compressed stream or directory), a plain
        ``.npy``, or not a zip archive at all; one line naming ``path``.
    """
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise error(
                f"{path} is not an .npz archive (it holds a single array); {writer} writes "
                ".npz files"
            )
        with archive:
            data = {key: archive[key] for key in archive.files}
        _check_layout(path, error)
    except (FileNotFoundError, error):
        raise
    except _ARCHIVE_ERRORS as err:
        raise error(f"{path} is not a readable {kind} .npz file: {err}") from err
    return data


def scalar_int(path, data: dict, name: str, error: type[ValueError] = EpisodesFileError) -> int:
    """``data[name]`` as an int; ``error`` unless it is an integer scalar array."""
    value = data[name]
    if value.shape != () or value.dtype.kind not in "iu":
        raise error(
            f"{path}: {name} must be an integer scalar, got an array of shape {value.shape} "
            f"and dtype {value.dtype}"
        )
    return int(value)


@dataclass(frozen=True, eq=False)
class Episodes:
    """A frozen batch of ``N`` equal-length episodes; see the module docstring.

    Parameters
    ----------
    states, actions, rewards:
        Arrays of shapes ``(N, T+1, ds)``, ``(N, T, da)`` and ``(N, T)``. A 2-D
        ``states``/``actions`` of shape ``(N, T+1)``/``(N, T)`` is read as ``ds = 1``/``da = 1``.
    n_actions:
        For discrete tasks, the size of the action set; actions must then be integers in
        ``[0, n_actions)``. ``None`` for continuous actions.
    logp_behavior, policy_params, iteration:
        Optional per-step or per-episode arrays (see the module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> e = Episodes(np.zeros((2, 4, 1)), np.zeros((2, 3, 1), int), np.ones((2, 3)), n_actions=2)
    >>> e
    Episodes(N=2, T=3, ds=1, actions=discrete(2))
    >>> e.returns(0.5)
    array([1.75, 1.75])
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    n_actions: int | None = None
    logp_behavior: np.ndarray | None = None
    policy_params: np.ndarray | None = None
    iteration: np.ndarray | None = None

    def __post_init__(self) -> None:
        states = np.array(self.states, dtype=float, copy=True)
        if states.ndim == 2:
            states = states[:, :, None]
        if states.ndim != 3:
            raise ValueError(f"states has shape {states.shape}, expected (N, T+1, ds)")
        n, t1, _ = states.shape
        if t1 < 2:
            raise ValueError(f"states has shape {states.shape}: an episode needs T >= 1 steps")
        t = t1 - 1
        discrete = self.n_actions is not None
        actions = np.array(self.actions, copy=True)
        if actions.ndim == 2:
            actions = actions[:, :, None]
        if actions.ndim != 3 or actions.shape[:2] != (n, t):
            raise ValueError(
                f"actions has shape {actions.shape}, expected ({n}, {t}, da) to match "
                f"states {states.shape}"
            )
        if discrete:
            n_actions = _action_count(self.n_actions)
            if actions.shape[2] != 1:
                raise ValueError(
                    f"discrete actions have shape {actions.shape}, expected ({n}, {t}, 1)"
                )
            as_float = actions.astype(float)
            if not np.all(np.isfinite(as_float)) or np.any(as_float != np.round(as_float)):
                raise ValueError("discrete actions must be integer action indices")
            actions = actions.astype(np.int64)
            if actions.size and (actions.min() < 0 or actions.max() >= n_actions):
                raise ValueError(
                    f"action index out of range: found values in [{actions.min()}, "
                    f"{actions.max()}], expected integers in [0, {n_actions})"
                )
            object.__setattr__(self, "n_actions", n_actions)
        else:
            actions = actions.astype(float)
            _check_finite("actions", actions)
        rewards = np.array(self.rewards, dtype=float, copy=True)
        if rewards.shape != (n, t):
            raise ValueError(
                f"rewards has shape {rewards.shape}, expected ({n}, {t}) to match actions"
            )
        _check_finite("states", states)
        _check_finite("rewards", rewards)
        object.__setattr__(self, "states", _readonly(states))
        object.__setattr__(self, "actions", _readonly(actions))
        object.__setattr__(self, "rewards", _readonly(rewards))
        self._validate_optional(n, t)

    def _validate_optional(self, n: int, t: int) -> None:
        if self.logp_behavior is not None:
            logp = np.array(self.logp_behavior, dtype=float, copy=True)
            if logp.shape != (n, t):
                raise ValueError(f"logp_behavior has shape {logp.shape}, expected ({n}, {t})")
            if np.any(np.isnan(logp)) or np.any(logp == np.inf):
                raise ValueError("logp_behavior contains NaN or +inf")
            object.__setattr__(self, "logp_behavior", _readonly(logp))
        if self.policy_params is not None:
            params = np.array(self.policy_params, dtype=float, copy=True)
            if params.ndim == 1:
                params = params[:, None]
            if params.ndim != 2 or params.shape[0] != n:
                raise ValueError(f"policy_params has shape {params.shape}, expected ({n}, B)")
            _check_finite("policy_params", params)
            object.__setattr__(self, "policy_params", _readonly(params))
        if self.iteration is not None:
            it = np.array(self.iteration, copy=True)
            if it.shape != (n,) or not np.issubdtype(it.dtype, np.integer):
                raise ValueError(
                    f"iteration has shape {it.shape} and dtype {it.dtype}, "
                    f"expected integers of shape ({n},)"
                )
            object.__setattr__(self, "iteration", _readonly(it.astype(np.int64)))

    # ------------------------------------------------------------------ sizes
    @property
    def n_episodes(self) -> int:
        return self.states.shape[0]

    @property
    def horizon(self) -> int:
        return self.actions.shape[1]

    @property
    def state_dim(self) -> int:
        return self.states.shape[2]

    @property
    def action_dim(self) -> int:
        return self.actions.shape[2]

    @property
    def discrete(self) -> bool:
        return self.n_actions is not None

    def __len__(self) -> int:
        return self.n_episodes

    def __repr__(self) -> str:
        kind = f"discrete({self.n_actions})" if self.discrete else f"box({self.action_dim})"
        extras = [name for name in _OPTIONAL if getattr(self, name) is not None]
        return (
            f"Episodes(N={self.n_episodes}, T={self.horizon}, ds={self.state_dim}, "
            f"actions={kind}{', ' + ', '.join(extras) if extras else ''})"
        )

    # ------------------------------------------------------------- operations
    def returns(self, gamma: float) -> np.ndarray:
        """Discounted returns ``R(h_n) = sum_t gamma^(t-1) r_t`` (§1.2), shape ``(N,)``."""
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        discounts = gamma ** np.arange(self.horizon)
        return self.rewards @ discounts

    def transitions(self) -> Transitions:
        """All ``(s_t, a_t, r_t, s_{t+1})``, time-major (row ``N*(t-1) + n``, §2.2.2)."""
        n, t = self.n_episodes, self.horizon
        s = self.states[:, :-1].transpose(1, 0, 2).reshape(n * t, self.state_dim)
        s_next = self.states[:, 1:].transpose(1, 0, 2).reshape(n * t, self.state_dim)
        a = self.actions.transpose(1, 0, 2).reshape(n * t, self.action_dim)
        if self.discrete:
            a = a[:, 0]
        r = self.rewards.T.reshape(n * t)
        episode = np.tile(np.arange(n), t)
        step = np.repeat(np.arange(t), n)
        return Transitions(s, a, r, s_next, episode, step)

    def __getitem__(self, index) -> Episodes:
        """Select episodes by integer array, slice or boolean mask."""
        if isinstance(index, (int, np.integer)):
            index = [int(index)]
        picked = {name: getattr(self, name) for name in _OPTIONAL}
        return Episodes(
            self.states[index],
            self.actions[index],
            self.rewards[index],
            n_actions=self.n_actions,
            **{k: (None if v is None else v[index]) for k, v in picked.items()},
        )

    def replace(self, **changes) -> Episodes:
        """A copy with some fields replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    @staticmethod
    def concatenate(batches: Sequence[Episodes]) -> Episodes:
        """Stack batches of the same horizon and spaces along the episode axis.

        Optional fields are kept only if every batch has them; a field present in some
        batches and not others raises, rather than being dropped silently.
        """
        batches = list(batches)
        if not batches:
            raise ValueError("concatenate needs at least one Episodes batch")
        first = batches[0]
        for k, b in enumerate(batches[1:], start=1):
            if b.horizon != first.horizon or b.state_dim != first.state_dim:
                raise ValueError(
                    f"batch {k} has T={b.horizon}, ds={b.state_dim}; "
                    f"expected T={first.horizon}, ds={first.state_dim} like batch 0"
                )
            if b.n_actions != first.n_actions or b.action_dim != first.action_dim:
                raise ValueError(f"batch {k} has a different action space than batch 0")
        optional = {}
        for name in _OPTIONAL:
            present = [getattr(b, name) is not None for b in batches]
            if all(present):
                optional[name] = np.concatenate([getattr(b, name) for b in batches])
            elif any(present):
                raise ValueError(f"{name} is set in some batches and missing in others")
        return Episodes(
            np.concatenate([b.states for b in batches]),
            np.concatenate([b.actions for b in batches]),
            np.concatenate([b.rewards for b in batches]),
            n_actions=first.n_actions,
            **optional,
        )

    # -------------------------------------------------------------------- I/O
    def _state(self) -> dict:
        """The arrays, for :func:`statrl_drake.io.save` when episodes sit inside another
        object (a :class:`~statrl_drake.model_based.ModelBasedResult`)."""
        state = {"states": self.states, "actions": self.actions, "rewards": self.rewards}
        state["n_actions"] = self.n_actions
        state.update({name: getattr(self, name) for name in _OPTIONAL})
        return state

    @classmethod
    def _from_state(cls, state: dict) -> Episodes:
        return cls(**state)

    def save(self, path: str | os.PathLike) -> None:
        """Write a compressed ``.npz`` (plain arrays, no pickle), atomically: it is written
        beside ``path`` and renamed over it, so a kill or a full disk mid-write leaves the
        previous file whole."""
        from statrl_drake._files import save_npz

        arrays = {
            "format_version": np.array(_FORMAT_VERSION),
            "states": self.states,
            "actions": self.actions,
            "rewards": self.rewards,
            "n_actions": np.array(-1 if self.n_actions is None else self.n_actions),
        }
        for name in _OPTIONAL:
            value = getattr(self, name)
            if value is not None:
                arrays[name] = value
        save_npz(path, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Episodes:
        """Read a file written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If ``path`` does not exist.
        EpisodesFileError
            If the file is not such an archive: damaged (a bad checksum or compressed
            stream), a plain ``.npy``, an array header that declares more data than the
            file holds, metadata that is not an integer scalar (``format_version``,
            ``n_actions``), arrays that are not numeric, or episodes that fail validation.
        """
        from statrl_drake._files import check_npz_sizes

        check_npz_sizes(path, EpisodesFileError)
        data = read_npz(path, EpisodesFileError, "Episodes", "Episodes.save")
        missing = {"format_version", "states", "actions", "rewards", "n_actions"} - set(data)
        if missing:
            raise EpisodesFileError(f"{path} lacks the arrays {sorted(missing)}")
        version = scalar_int(path, data, "format_version")
        if version != _FORMAT_VERSION:
            raise EpisodesFileError(
                f"{path} has format version {version}, expected {_FORMAT_VERSION}"
            )
        n_actions = scalar_int(path, data, "n_actions")
        for name, array in data.items():
            if array.dtype.kind not in "biuf":
                raise EpisodesFileError(f"{path}: {name} has dtype {array.dtype}, expected numbers")
        try:
            return cls(
                data["states"],
                data["actions"],
                data["rewards"],
                n_actions=None if n_actions < 0 else n_actions,
                **{name: data.get(name) for name in _OPTIONAL},
            )
        except ValueError as err:
            raise EpisodesFileError(f"{path} holds invalid episodes: {err}") from err
