"""The errors a Drake rollout ends with: each carries the episodes finished before it.

:class:`RolloutError` is the base; :class:`SimulationDiverged` (the state left the
scenario's limits), :class:`InvalidActionError` (the policy's action cannot be applied) and
:class:`InvalidSampleError` (a start-state or parameter draw failed) say why.
"""

from __future__ import annotations

from statrl_drake.data import Episodes
from statrl_drake.drake.systems import SimulationDiverged as StateDiverged
from statrl_drake.rollout import SamplerError

__all__ = [
    "InvalidActionError",
    "InvalidSampleError",
    "RolloutError",
    "SimulationDiverged",
]


class RolloutError(RuntimeError):
    """A simulation failed; the episodes finished before it are kept.

    Attributes
    ----------
    episode:
        Index of the failed episode within the call.
    time:
        Simulated time [s] at which it failed.
    episodes:
        The :class:`Episodes` completed before the failure (``None`` if none were).
    """

    def __init__(self, message: str, episode: int, time: float, episodes: Episodes | None):
        super().__init__(message)
        self.episode = episode
        self.time = time
        self.episodes = episodes

    def __reduce__(self):
        # Process pools pickle errors; the default would call cls(message) alone.
        return type(self), (str(self), self.episode, self.time, self.episodes)


class SimulationDiverged(RolloutError, StateDiverged):
    """The simulation left the scenario's limits: a non-finite state, a state outside
    ``limits.state_bounds``, or more simulator steps than ``limits.max_steps_per_period``
    allow. Also an instance of :class:`statrl_drake.drake.systems.SimulationDiverged`."""


class InvalidActionError(RolloutError, ValueError):
    """The policy raised, or returned an action the task cannot apply (not finite, not an
    action index, outside the action set), during a rollout. Also a ``ValueError``."""


class InvalidSampleError(RolloutError, SamplerError):
    """The ``param_sampler`` or ``initial_state_sampler`` raised, or gave a row the task
    cannot use (not finite, of the wrong size), for an episode of a rollout; the episodes
    finished before are kept (``.episodes``). Also a
    :class:`~statrl_drake.rollout.SamplerError` and a ``ValueError``."""

    @classmethod
    def of(cls, task: str, episode: int, err: Exception, finished) -> InvalidSampleError:
        """The error of ``task``'s draw for ``episode`` that failed with ``err``, keeping the
        ``finished`` episodes (:class:`Episodes` or ``None``)."""
        what = str(err) if isinstance(err, ValueError) else f"the sampler failed: {err!r}"
        return cls(f"{task}: episode {episode}: {what}", episode=episode, time=0.0,
                   episodes=finished)  # fmt: skip
