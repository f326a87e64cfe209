"""The rollout engine: a scenario's diagram, built once, run episode after episode.

The plant comes from :mod:`statrl_drake.drake.plant`, the wiring of plant, policy and
actuation from :func:`statrl_drake.drake.diagram.add_task` (public as
:meth:`DrakeEnv.build_diagram`), one episode of the built diagram from
:mod:`statrl_drake.drake.episode`, the reward's view of a transition (from plant states or
from observations) from :mod:`statrl_drake.drake.transitions`, the errors from
:mod:`statrl_drake.drake.errors` and the process pool from :mod:`statrl_drake.drake.pool`.

``DrakeEnv(scenario).rollout(policy, n_episodes, horizon, rng) -> Episodes`` is the same
entry point the numpy tasks offer. The diagram is

    plant --state--> PolicySystem (observation map + policy) --command-->
        actuation map (MatrixGain PD) --> plant;         plant --state--> VectorLogSink

where the policy acts on a periodic event at the control period and the logger
records the plant state at the same period (in C++). Per episode the engine resets the
context (time 0, default state and parameters), samples the initial state, sets the policy
parameters (drawn per episode by an optional ``param_sampler``), reseeds the policy's numpy
Generator, and advances to ``horizon * control_period``. Observations and rewards are then
computed vectorised from the logged states.

Randomness: the caller's Generator draws one seed per episode; episode ``k`` uses only its
own child generator (initial state, then policy parameters, then actions and action
noise). The same seed gives the same episodes, and a process pool that ships the seeds
(:class:`~statrl_drake.drake.pool.RolloutPool`) gives exactly the serial result.

Failures: an episode ends the rollout with a :class:`RolloutError` that carries the episodes
finished before it. Every episode is bounded by the scenario's ``limits`` (its states, and
the simulator steps of a continuous plant per control period), so an extreme state ends in
:class:`SimulationDiverged` instead of an integrator shrinking its steps forever.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.data import Episodes
from statrl_drake.drake.diagram import TaskParts, add_task
from statrl_drake.drake.episode import EpisodeRunner, fresh_integrator
from statrl_drake.drake.errors import (
    InvalidActionError,
    InvalidSampleError,
    RolloutError,
    SimulationDiverged,
)
from statrl_drake.drake.plant import (
    PlantHandle,
    StateBounds,
    add_plant,
    make_observer,
    scenario_reward,
)
from statrl_drake.drake.rewards import OBSERVABLE, MissingObservation, StepData
from statrl_drake.drake.scenario import Scenario, ScenarioError, load_scenario
from statrl_drake.drake.transitions import Transitions
from statrl_drake.envs.model import ModelEnv
from statrl_drake.rollout import Sampler, SamplerError, check_sampler, draw_one

__all__ = [
    "DrakeEnv",
    "InvalidActionError",
    "InvalidSampleError",
    "PlantHandle",
    "RolloutError",
    "RolloutInfo",
    "SeededRollout",
    "SimulationDiverged",
    "add_plant",
    "episode_seeds",
    "fresh_integrator",
    "make_observer",
]

ParamSampler = Sampler
"""The sampler protocol of :mod:`statrl_drake.rollout`: ``sample(n, rng) -> (n, B)``."""


@dataclass(frozen=True)
class RolloutInfo:
    """What a rollout logged besides its Episodes.

    Attributes
    ----------
    times:
        ``(T+1,)`` the control instants ``k * period``.
    states:
        ``(N, T+1, nx)`` full plant states ``[q; v]`` at those instants.
    commands:
        ``(N, T, da)`` actuator commands sent to the plant (noise included, clipped).
    state_names:
        Names of the ``nx`` state entries (``<joint>_q`` / ``<joint>_v``).
    policy_observations:
        ``(N, T, ds)`` the observations the policy acted on (equal to ``Episodes.states[:,
        :-1]``, which are recomputed from the logged states).
    decision_times:
        ``(N, T)`` simulated time of each policy decision (``k * period`` in every episode).
    frames:
        With ``frame_period`` set: per episode ``(times (F,), states (F, nx))`` at that
        period; empty otherwise.
    """

    times: np.ndarray
    states: np.ndarray
    commands: np.ndarray
    state_names: tuple[str, ...]
    policy_observations: np.ndarray | None = None
    decision_times: np.ndarray | None = None
    frames: tuple[tuple[np.ndarray, np.ndarray], ...] = ()


def episode_seeds(n_episodes: int, rng: np.random.Generator) -> np.ndarray:
    """One seed per episode, drawn from ``rng``: episode ``k`` of a Drake rollout runs on
    ``np.random.default_rng(seeds[k])`` alone, wherever it is simulated."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    n = _positive_int("n_episodes", n_episodes)
    return rng.integers(0, 2**63 - 1, size=n)


class SeededRollout:
    """The rollout of the Drake tasks run by the rollout engine: one seed per episode drawn
    from the caller's Generator (:func:`episode_seeds`), then the episodes of those seeds
    (:meth:`episodes_of_seeds`), simulated by a :class:`DrakeEnv` or split across the
    workers of a :class:`~statrl_drake.drake.pool.RolloutPool` with the same result."""

    def rollout(
        self,
        policy,
        n_episodes: int,
        horizon: int | None,
        rng: np.random.Generator,
        *,
        param_sampler: Sampler | None = None,
        initial_state_sampler: Sampler | None = None,
        initial_states: np.ndarray | None = None,
    ) -> Episodes:
        """Simulate ``n_episodes`` episodes of ``horizon`` control steps.

        Parameters
        ----------
        policy:
            A policy of :mod:`statrl_drake.policies` (or anything with ``n_params``,
            ``params`` and ``sample``) matching the action space. It is copied, never
            modified.
        n_episodes, horizon:
            ``N >= 1`` episodes of ``T >= 1`` steps; ``horizon=None`` uses the scenario's.
        rng:
            numpy Generator; it draws one seed per episode.
        param_sampler:
            Optional sampler of policy parameters, ``sample(n, rng) -> (n, B)``
            (:class:`~statrl_drake.rollout.Sampler`, e.g. a
            :class:`~statrl_drake.policies.GaussianPrior`). Each episode draws its own,
            ``param_sampler.sample(1, episode_rng)[0]``, with its generator, after its start
            state (PGPE draws the policy parameters per episode); the draws go into
            ``Episodes.policy_params``. Without it every episode uses ``policy.params``.
        initial_state_sampler:
            Optional sampler of plant states ``[q; v]`` (the same protocol), asked for one
            per episode with the episode's generator before anything else; the scenario's
            ``initial_state`` box otherwise (:meth:`DrakeEnv.sample_initial_plant_state`).
        initial_states:
            Optional ``(N, nx)`` plant states, one per episode (then nothing is drawn for
            them): the start states given outright, as the numpy envs take them.

        Returns
        -------
        Episodes
            ``states`` are observations ``(N, T+1, ds)``; ``actions`` the action indices
            (discrete) or the applied commands including noise (box); ``rewards`` from the
            scenario's reward of each next state; ``logp_behavior`` the behaviour
            log-density of each action (``None`` for deterministic box policies).

        Raises
        ------
        RolloutError
            If an episode fails; it names the episode and time and carries the episodes
            finished before (``.episodes``). Its subclasses say why:
            :class:`SimulationDiverged` for a non-finite state, a state outside the
            scenario's ``limits.state_bounds`` or an episode over its step budget
            (``limits.max_steps_per_period``); :class:`InvalidActionError` (also a
            ``ValueError``) for a policy that raised or returned an action the task cannot
            apply (NaN, outside the action set); :class:`InvalidSampleError` (also a
            ``ValueError``) for a sampler that raised or gave a NaN or misshapen row; a
            plain :class:`RolloutError` for another failure of the simulator.
        ValueError, TypeError
            Before any episode runs, for a policy that does not fit the task (checked on a
            probe observation) or bad arguments.
        """
        return self.episodes_of_seeds(
            policy,
            episode_seeds(n_episodes, rng),
            horizon,
            param_sampler=param_sampler,
            initial_state_sampler=initial_state_sampler,
            initial_states=initial_states,
        )

    def episodes_of_seeds(self, policy, seeds: np.ndarray, horizon: int | None, **samplers):
        """The :class:`Episodes` of one episode per seed (the keywords of :meth:`rollout`)."""
        raise NotImplementedError


# ---------------------------------------------------------------- the engine
class DrakeEnv(SeededRollout):
    """A robot task of ``systems/<task>.yaml`` simulated by Drake.

    Parameters
    ----------
    scenario:
        A :class:`Scenario`, a path to a scenario YAML file, or a task name
        (``"cartpole"``, ``"mountain_car"``, ``"acrobot"``).
    frame_period:
        If set, the plant state is also logged at this finer period (for animations, see
        :func:`statrl_drake.drake.meshcat.record`); :class:`RolloutInfo` then holds the
        frames.
    max_steps_per_period:
        Overrides the scenario's ``limits.max_steps_per_period``: an episode of ``T``
        control steps of a continuous, error-controlled plant may take ``T`` times this many
        simulator steps before it ends in :class:`SimulationDiverged`.

    Notes
    -----
    The diagram is built on the first rollout and reused; a policy with a different number
    of parameters gets its own diagram (the numeric parameter's size is fixed at build).
    A diagram holding Python systems is never freed by pydrake (the systems' callbacks make
    a reference cycle through C++), so build one env per task and keep it; for the same
    reason no Meshcat is ever put in this diagram.
    """

    def __init__(
        self,
        scenario: Scenario | str | os.PathLike,
        *,
        frame_period: float | None = None,
        max_steps_per_period: int | None = None,
    ) -> None:
        if isinstance(scenario, Scenario):
            self.scenario = scenario.validate(scenario.name or "<scenario>")
            self.source: str | None = None
        else:
            self.scenario = load_scenario(scenario)
            self.source = str(scenario)
        if frame_period is not None and not (math.isfinite(frame_period) and frame_period > 0):
            raise ValueError(f"frame_period must be positive, got {frame_period}")
        self.frame_period = frame_period
        if max_steps_per_period is None:
            max_steps_per_period = self.scenario.limits.max_steps_per_period
        self.max_steps_per_period = _positive_int("max_steps_per_period", max_steps_per_period)
        # Build the plant once up front: it checks the joint names and gives the sizes.
        builder = DiagramBuilder()
        self.plant_handle: PlantHandle = add_plant(builder, self.scenario)
        """The plant built at load (not simulated): its joints' indices in the state
        ``[q; v]``, the state's names and its default value."""
        self._bounds = StateBounds.of(self.scenario, self.plant_handle)
        self.observer = make_observer(self.scenario, self.plant_handle)
        self.reward_fn = scenario_reward(self.scenario)
        self._built: dict[int, EpisodeRunner] = {}
        self.transitions = Transitions(self.scenario, self.plant_handle, self.observer)
        """The reward's view of a transition, from plant states or from observations."""
        self.command_joints = self.transitions.command_joints
        """The actuated joint of each action entry, in action order."""
        self.reward_unavailable: str | None = self._check_observation_reward()
        """Why this task has no reward on observations (:meth:`reward`), or ``None``."""

    @classmethod
    def from_yaml(cls, path: str | os.PathLike, **kwargs) -> DrakeEnv:
        """``DrakeEnv(path)``: the env of a scenario file."""
        return cls(Path(path), **kwargs)

    # --------------------------------------------------------------- spaces
    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def control_period(self) -> float:
        return float(self.scenario.control_period)

    @property
    def horizon(self) -> int:
        """The scenario's default episode length (control steps)."""
        return int(self.scenario.horizon)

    @property
    def observation_dim(self) -> int:
        return self.observer.size

    @property
    def state_dim(self) -> int:
        """Dimension of the states in the Episodes (the observation)."""
        return self.observer.size

    @property
    def action_dim(self) -> int:
        return self.scenario.action_dim

    @property
    def n_actions(self) -> int | None:
        """Size of the discrete action set, ``None`` for a box."""
        return self.scenario.n_actions

    @property
    def discrete(self) -> bool:
        return self.n_actions is not None

    @property
    def action_values(self) -> np.ndarray | None:
        """``(m, da)`` actuator command of each discrete action."""
        if not self.discrete:
            return None
        return np.asarray(self.scenario.actions.values, dtype=float)

    @property
    def action_low(self) -> np.ndarray | None:
        """``(da,)`` lower corner of a box action space (``None`` if discrete)."""
        a = self.scenario.actions
        return np.asarray(a.low, dtype=float) if a.kind == "box" else None

    @property
    def action_high(self) -> np.ndarray | None:
        """``(da,)`` upper corner of a box action space (``None`` if discrete)."""
        a = self.scenario.actions
        return np.asarray(a.high, dtype=float) if a.kind == "box" else None

    @property
    def actuator_noise(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(weights, means, stds)`` of the scenario's actuator-noise mixture, or ``None``."""
        mix = self.scenario.actions.actuator_noise
        if not mix:
            return None
        return tuple(
            np.array([getattr(c, k) for c in mix], dtype=float) for k in ("weight", "mean", "std")
        )

    @property
    def plant_state_dim(self) -> int:
        """Size ``nx`` of the plant state ``[q; v]``."""
        return self.plant_handle.n_state

    @property
    def plant_state_names(self) -> tuple[str, ...]:
        return self.plant_handle.state_names

    def observe(self, plant_states: np.ndarray) -> np.ndarray:
        """Observations ``(..., ds)`` of plant states ``(..., nx)``."""
        return self.observer(plant_states)

    # --------------------------------------------------------- initial states
    def sample_initial_plant_state(self, rng: np.random.Generator) -> np.ndarray:
        """One initial plant state ``[q; v]`` from the scenario's uniform box (what a
        rollout draws per episode with the episode's generator)."""
        x = self.plant_handle.default_state.copy()
        for entry in self.scenario.initial_state:
            qi = self.plant_handle.position_index[entry.joint]
            vi = self.plant_handle.velocity_index[entry.joint]
            x[qi] = _uniform(rng, entry.position)
            x[vi] = _uniform(rng, entry.velocity)
        return x

    def sample_initial_states(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``(n, ds)`` observations of ``n`` start states drawn from the scenario's box.

        The start-state distribution in observation space, the one every env offers (a
        learned model's artificial rollouts start from it). The draws are those of ``n``
        calls of :meth:`sample_initial_plant_state` with ``rng``.
        """
        n = _positive_int("n", n)
        return self.observer(np.array([self.sample_initial_plant_state(rng) for _ in range(n)]))

    # ------------------------------------------- the reward on observations
    @property
    def state_low(self) -> np.ndarray:
        """``(ds,)`` lower bounds of the observation (``observation[].bounds``; a wrapped
        angle's range; ``-inf`` where nothing is known)."""
        return self.observer.bounds()[0]

    @property
    def state_high(self) -> np.ndarray:
        """``(ds,)`` upper bounds of the observation (see :attr:`state_low`)."""
        return self.observer.bounds()[1]

    def plant_step_data(
        self, plant_states: np.ndarray, commands: np.ndarray, actions: np.ndarray | None = None
    ) -> StepData:
        """The :class:`StepData` of logged plant states ``(..., T+1, nx)`` and the commands
        ``(..., T, da)`` (and recorded actions) between them: what the engine's reward sees."""
        return self.transitions.of_plant_states(plant_states, commands, actions)

    def observation_step_data(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
    ) -> StepData:
        """The :class:`StepData` of transitions given as observations: ``states`` and
        ``next_states`` ``S + (ds,)``, ``actions`` ``S`` indices or ``S + (da,)``."""
        return self.transitions.of_observations(states, actions, next_states)

    def reward(
        self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray
    ) -> np.ndarray:
        """The scenario's reward ``r(s, a, s')`` of transitions given as observations.

        What a learned transition model needs (:meth:`model_env`): the reward computed from
        observations and actions alone. On logged rollouts it equals the engine's rewards
        (tested to 1e-9): a box action is clipped into the box, as the engine clips the
        command; a discrete action is its command vector.

        Raises
        ------
        ScenarioError
            If the task's reward cannot be computed from observations
            (:attr:`reward_unavailable` says why).
        """
        if self.reward_unavailable is not None:
            raise ScenarioError(self.reward_unavailable)
        data = self.observation_step_data(states, actions, next_states)
        return np.asarray(self.reward_fn(data), dtype=float)

    def _check_observation_reward(self) -> str | None:
        """Check at load that the reward can be computed from observations: it may read only
        observed joints, and on a few start states it must equal the engine's reward.

        Returns the reason a reward registered as not observable is unavailable; raises
        :class:`ScenarioError` naming the observation entry to add for any other."""
        s = self.scenario
        origin, name = s.origin, s.reward.name
        if type(self).compute_rewards is not DrakeEnv.compute_rewards or not OBSERVABLE.get(
            name, True
        ):
            return (
                f"{origin}: the reward {name!r} of {type(self).__name__} is computed from the "
                "plant state (compute_rewards), which the observation does not determine; this "
                "task has no reward r(s, a, s') on observations, so it cannot be learned with "
                "a transition model"
            )
        rng = np.random.default_rng(0)
        plant = np.array(
            [self.plant_handle.default_state]
            + [self.sample_initial_plant_state(rng) for _ in range(4)]
        )
        pairs = np.stack([plant[:-1], plant[1:]], axis=1)  # (4, 2, nx): (x_i, x_{i+1})
        if self.discrete:
            actions = np.arange(4) % self.n_actions
            commands = self.action_values[actions]
        else:
            span = np.nan_to_num(self.action_high - self.action_low, posinf=2.0)
            actions = np.clip(self.action_low + span * rng.random((4, self.action_dim)),
                              self.action_low, self.action_high)  # fmt: skip
            commands = actions
        obs = self.observer(pairs)
        try:
            from_obs = self.reward_fn(self.observation_step_data(obs[:, 0], actions, obs[:, 1]))
        except MissingObservation as err:
            raise ScenarioError(f"{origin}: reward {name!r}: {err}{_hint(err)}") from err
        except Exception as err:  # noqa: BLE001 - any failure of the reward is the scenario's
            raise ScenarioError(
                f"{origin}: reward {name!r} fails on observations of start states: {err!r}"
            ) from err
        if self.discrete and any(self.scenario.actions.noise_std):
            return None  # the engine's commands carry unrecorded noise: nothing to compare
        engine = self.compute_rewards(pairs, commands[:, None], actions[:, None])[:, 0]
        from_obs = np.asarray(from_obs, dtype=float).reshape(-1)
        if not np.allclose(from_obs, engine, rtol=1e-9, atol=1e-9):
            raise ScenarioError(
                f"{origin}: reward {name!r} computed from observations ({from_obs}) differs "
                f"from the plant's ({engine}) on start states: it reads something the "
                "observation changes (a wrapped or converted angle, an unobserved joint); "
                "observe the quantity it needs without wrapping"
            )
        return None

    def model_env(self, model) -> ModelEnv:
        """A :class:`~statrl_drake.envs.model.ModelEnv` of a fitted transition ``model`` for
        this task: :meth:`reward` on observations, :meth:`sample_initial_states`, the action
        box and the observation box (:attr:`state_low`, :attr:`state_high`; a model's draw of
        a wrapped angle is wrapped back into its range, not clipped)."""
        if self.reward_unavailable is not None:
            raise ScenarioError(self.reward_unavailable)
        low, high = self.state_low.copy(), self.state_high.copy()
        wrapped = np.array([w != "none" for w in self.observer.wrap], dtype=bool)
        low[wrapped], high[wrapped] = -np.inf, np.inf
        return ModelEnv(
            model,
            self.reward,
            self.sample_initial_states,
            self.action_low,
            self.action_high,
            low,
            high,
            project=self.observer.wrap_observations if wrapped.any() else None,
        )

    def _checked_initial_state(self, x0, where: str = "initial_state_sampler") -> np.ndarray:
        x = np.asarray(x0, dtype=float).reshape(-1)
        n = self.plant_handle.n_state
        if x.shape != (n,) or not np.all(np.isfinite(x)):
            raise ValueError(
                f"{where} must give finite plant states of {n} entries "
                f"({', '.join(self.plant_handle.state_names)}), got {np.asarray(x0)!r}"
            )
        return x

    def _start_states(self, initial_states, sampler, n: int) -> np.ndarray | None:
        """The checked ``(n, nx)`` ``initial_states``, or ``None`` to draw them per episode."""
        if sampler is not None:
            check_sampler("initial_state_sampler", sampler)
        if initial_states is None:
            return None
        if sampler is not None:
            raise ValueError("give initial_states or initial_state_sampler, not both")
        x = np.asarray(initial_states, dtype=float)
        if x.ndim != 2 or x.shape[0] != n:
            raise ValueError(
                f"initial_states has shape {x.shape}, expected ({n}, {self.plant_handle.n_state}): "
                "one plant state per episode"
            )
        return np.array([self._checked_initial_state(row, "initial_states") for row in x])

    # ----------------------------------------------------------------- build
    def build_diagram(self, policy, builder: DiagramBuilder | None = None) -> TaskParts:
        """The task's robot driven by ``policy``, for a diagram of your own.

        Adds the plant, a :class:`~statrl_drake.drake.systems.PolicySystem` of ``policy``
        (acting at the control period on the plant state, with the scenario's action set,
        exploration and actuator noise) and the actuation map with its PD control, wired as
        the rollout engine wires them (:func:`~statrl_drake.drake.diagram.add_task`).

        Parameters
        ----------
        policy:
            A policy matching the task's action space (copied into the system).
        builder:
            Add the parts to this builder and return them unbuilt (connect more systems,
            e.g. a ``MeshcatVisualizer`` on ``parts.handle.scene_graph``, then ``Build``).
            Without it the parts are built into a diagram of their own, ``parts.diagram``,
            with output ports ``state`` (the plant's ``[q; v]``) and ``command``.

        Returns
        -------
        TaskParts
            ``handle`` (plant, scene graph, state port), ``driver`` (the PolicySystem:
            ``set_params(context, theta)`` sets the parameters, ``rng`` is its numpy
            Generator, which Drake does not reseed), ``command``, and ``diagram``.
        """
        own = builder is None
        builder = DiagramBuilder() if own else builder
        parts = add_task(builder, self, policy)
        parts.driver.command_of(self._probe_action(policy), 0.0)
        if own:
            builder.ExportOutput(parts.handle.state_port, "state")
            builder.ExportOutput(parts.command, "command")
            parts.diagram = builder.Build()
        return parts

    def _probe_action(self, policy) -> np.ndarray:
        """The policy's action on a probe observation; a ``ValueError`` for a policy that
        cannot act on this task's observations."""
        probe = self.observer(self.plant_handle.default_state)[None, :]
        try:
            return np.asarray(policy.sample(probe, np.random.default_rng(0)))
        except (ValueError, IndexError) as err:
            raise ValueError(
                f"the policy cannot act on this task's observations of dimension "
                f"{self.observation_dim} ({', '.join(self.observed_names())}): {err}"
            ) from err

    def _build(self, policy) -> EpisodeRunner:
        n_params = int(policy.n_params)
        built = self._built.get(n_params)
        if built is not None:
            return built
        builder = DiagramBuilder()
        parts = add_task(builder, self, policy)
        built = EpisodeRunner.build(
            builder,
            parts,
            self.scenario,
            self._bounds,
            frame_period=self.frame_period,
            max_steps_per_period=self.max_steps_per_period,
        )
        self._built[n_params] = built
        return built

    def _check_policy(self, policy, built: EpisodeRunner) -> None:
        built.policy_system.set_policy(policy)
        built.policy_system.command_of(self._probe_action(policy), 0.0)

    def observed_names(self) -> list[str]:
        """``joint.quantity`` of each observation entry."""
        return [f"{e.joint}.{e.quantity}" for e in self.scenario.observation]

    # -------------------------------------------------------------- rollouts
    def episodes_of_seeds(self, policy, seeds: np.ndarray, horizon: int | None, **samplers):
        """:meth:`rollout_seeded`'s episodes."""
        return self.rollout_seeded(policy, seeds, horizon, **samplers)[0]

    def rollout_with_info(
        self, policy, n_episodes: int, horizon: int | None, rng: np.random.Generator, **samplers
    ) -> tuple[Episodes, RolloutInfo]:
        """:meth:`rollout`, also returning the logged plant states and commands.

        ``samplers``: :meth:`rollout`'s keywords (``param_sampler``,
        ``initial_state_sampler``, ``initial_states``), as :meth:`rollout_seeded` takes them.
        """
        return self.rollout_seeded(policy, episode_seeds(n_episodes, rng), horizon, **samplers)

    def rollout_seeded(
        self,
        policy,
        seeds: np.ndarray,
        horizon: int | None,
        *,
        param_sampler: Sampler | None = None,
        initial_state_sampler: Sampler | None = None,
        initial_states: np.ndarray | None = None,
    ) -> tuple[Episodes, RolloutInfo]:
        """One episode per seed (episode ``k`` uses ``np.random.default_rng(seeds[k])``)."""
        t_max = self.horizon if horizon is None else _positive_int("horizon", horizon)
        seeds = np.asarray(seeds, dtype=np.int64)
        starts = self._start_states(initial_states, initial_state_sampler, seeds.size)
        if param_sampler is not None:
            check_sampler("param_sampler", param_sampler)
        built = self._build(policy)
        self._check_policy(policy, built)
        pol_sys = built.policy_system
        states, obs_seen, raw_actions, commands, logps, params = [], [], [], [], [], []
        frames: list[tuple[np.ndarray, np.ndarray]] = []
        decision_times: list[np.ndarray] = []
        for k, seed in enumerate(seeds):
            episode_rng = np.random.default_rng(int(seed))
            try:  # the draws can fail after episodes finished, which are kept
                if starts is not None:
                    x0 = starts[k]
                elif initial_state_sampler is None:
                    x0 = self.sample_initial_plant_state(episode_rng)
                else:
                    x0 = draw_one(initial_state_sampler, episode_rng, "initial_state_sampler")
                    x0 = self._checked_initial_state(x0)
                if param_sampler is not None:
                    theta = draw_one(param_sampler, episode_rng)
                    if theta.size != pol_sys.n_params:
                        raise SamplerError(
                            f"param_sampler gave a row of {theta.size} entries, the policy "
                            f"has {pol_sys.n_params} parameters"
                        )
                else:
                    theta = np.asarray(pol_sys.policy.params, dtype=float)
            except Exception as err:
                finished = self._assemble(
                    states, raw_actions, commands, logps, params, param_sampler
                )
                raise InvalidSampleError.of(self.name, k, err, finished) from err
            try:
                x, (obs, raw, cmd) = built.run(x0, theta, episode_rng, t_max)
            except Exception as err:
                finished = self._assemble(
                    states, raw_actions, commands, logps, params, param_sampler
                )
                failure = built.failure(err, self.name, k, finished)
                if failure is None:
                    raise
                raise failure from err
            if built.frame_logger is not None:
                frames.append(built.frames())
            states.append(x)
            decision_times.append(pol_sys.decision_times())
            obs_seen.append(obs)
            raw_actions.append(raw)
            commands.append(cmd)
            logps.append(pol_sys.behaviour_log_prob(obs, raw))
            params.append(theta)
        episodes = self._assemble(states, raw_actions, commands, logps, params, param_sampler)
        info = RolloutInfo(
            times=np.arange(t_max + 1) * self.control_period,
            states=np.array(states),
            commands=np.array(commands),
            state_names=self.plant_handle.state_names,
            policy_observations=np.array(obs_seen),
            decision_times=np.array(decision_times),
            frames=tuple(frames),
        )
        return episodes, info

    def compute_rewards(
        self, plant_states: np.ndarray, commands: np.ndarray, actions: np.ndarray | None = None
    ) -> np.ndarray:
        """Rewards ``(N, T)`` of logged plant states ``(N, T+1, nx)``, commands ``(N, T, da)``
        and the recorded actions (default: the commands).

        The scenario's reward of each transition, given its :class:`StepData`
        (:meth:`plant_step_data`). A task whose reward needs plant quantities no observation
        can hold (a free body's flight) overrides this; it then has no :meth:`reward` on
        observations. The rollout engine calls nothing else.
        """
        return np.asarray(
            self.reward_fn(self.plant_step_data(plant_states, commands, actions)), dtype=float
        )

    def _assemble(
        self, states, raw_actions, commands, logps, params, param_sampler
    ) -> Episodes | None:
        if not states:
            return None
        x = np.array(states)
        obs = self.observer(x)
        actions = np.array(raw_actions)
        # With actuator noise the reward sees the policy's clipped action, not the disturbed
        # command: the noise is the plant's, and a model of the plant (ch. 10) can then
        # compute the same reward from (s, a, s').
        cmd = actions if self.actuator_noise is not None else np.array(commands)
        rewards = self.compute_rewards(x, cmd, actions)
        logp = None if any(lp is None for lp in logps) else np.array(logps)
        return Episodes(
            obs,
            actions,
            rewards,
            n_actions=self.n_actions,
            logp_behavior=logp,
            policy_params=np.array(params) if param_sampler is not None else None,
        )

    # ------------------------------------------------------------ baseline
    def simulate_constant(
        self, command: np.ndarray, x0: np.ndarray, duration: float | list[float]
    ) -> np.ndarray:
        """Bare ``Simulator.AdvanceTo`` of the plant with a constant command (benchmarks).

        ``duration`` is the end time, or a list of times to advance to in turn. Returns the
        final plant state.
        """
        key = -1
        built = self._built.get(key)
        if built is None:
            builder = DiagramBuilder()
            parts = add_task(builder, self, np.zeros(self.action_dim))
            built = EpisodeRunner.build(builder, parts, self.scenario, log_states=False)
            self._built[key] = built
        context = built.context
        built.diagram.SetDefaultContext(context)
        context.SetTime(0.0)
        built.policy_system.get_mutable_source_value(
            built.policy_system.GetMyMutableContextFromRoot(context)
        ).SetFromVector(np.asarray(command, dtype=float))
        built.handle.set_state(context, np.asarray(x0, dtype=float))
        fresh_integrator(built.simulator, self.scenario)
        built.simulator.Initialize()
        for t in np.atleast_1d(duration):
            built.simulator.AdvanceTo(float(t))
        return built.handle.get_state(context)

    def __repr__(self) -> str:
        kind = f"discrete({self.n_actions})" if self.discrete else f"box({self.action_dim})"
        return (
            f"{type(self).__name__}({self.name!r}, ds={self.observation_dim}, actions={kind}, "
            f"period={self.control_period:g} s, horizon={self.horizon})"
        )


def _hint(err: MissingObservation) -> str:
    if err.quantity in ("position", "velocity") and err.joint:
        return f"; add `- {{joint: {err.joint}, quantity: {err.quantity}}}` to observation"
    return ""


def _uniform(rng: np.random.Generator, low_high) -> float:
    lo, hi = float(low_high[0]), float(low_high[1])
    return lo if lo == hi else float(rng.uniform(lo, hi))


def _positive_int(name: str, value) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value}")
    return int(value)
