"""Artificial rollouts of a learned model simulated in Drake: plant and policy in a loop (ch. 10).

The Drake path of M-PGPE (§10.3): :class:`~statrl_drake.drake.model_plant.ModelPlant` (the
learned stochastic plant, a batch of ``M`` states) and :class:`BatchedPolicySystem` (the
``M`` policies that drive it) wired in a feedback loop. :class:`ModelDiagram` builds that
diagram once per batch shape and reuses it: a new batch of PGPE parameters is written into
the policy system's numeric parameter, the start states into the plant's state, and the
simulator is rewound, nothing is rebuilt.

:meth:`ModelDiagram.rollout` has the signature of :meth:`ModelEnv.rollout
<statrl_drake.model_based.ModelEnv.rollout>` and returns the same :class:`Episodes`, bit for
bit, for the same Generator: the start states and the policy parameters are drawn as
there, and per step the policy's update draws its actions (stochastic policies only) before
the plant's update draws the whole batch's next states with one ``model.sample`` call, from
the same Generator. ``m_pgpe(..., rollout="drake")`` runs its artificial batches here.

Event order at each ``t * period`` (``t = 0 .. T-1``): the policy system's unrestricted
update reads the plant's states ``s_t`` and stores ``a_t``; Drake applies it before the
discrete updates of the same instant, so the plant's update at ``t * period`` already steps
with ``a_t`` to ``s_{t+1}``. ``AdvanceTo((t + 1) * period)`` stops before the events at its
end time, so after it the context holds ``(s_{t+1}, a_t)``, which the driver logs.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from statrl_drake.data import Episodes
from statrl_drake.drake.model_plant import ModelPlant, check_model_env, check_period
from statrl_drake.envs.model import ModelEnv
from statrl_drake.rollout import BatchedEnv, check_count, episode_params

__all__ = ["BatchedPolicySystem", "ModelDiagram", "ModelLoop"]


class BatchedPolicySystem(LeafSystem):
    """``M`` policies acting on a batch of ``M`` states at once, as a Drake LeafSystem.

    With ``n_params = B > 0`` episode ``m`` acts with its own parameter vector,
    ``a_m = policy.sample_with_params(s_m, theta_m)`` (PGPE's deterministic policies, §9.1);
    with ``n_params = 0``, ``a = policy.sample(s, rng)`` for the whole batch (stochastic
    policies draw from :attr:`rng`).

    Ports
        Input ``states``: ``M x ds`` flattened row-major (row ``m`` is episode ``m``), the
        plant's output. Output ``actions``: the held actions, ``M x da`` flattened the same
        way (the policy's own actions, unclipped: the plant clips them).
    Parameters (Drake numeric)
        Numeric parameter 0, ``policy_params`` (``B > 0`` only): the ``M x B`` parameters
        flattened, so a new PGPE batch is :meth:`set_policy_params`, not a new diagram.
    State and events
        One discrete state group of size ``M * da`` holding the actions, set by a periodic
        unrestricted update at ``k * period``: Drake applies it before the discrete updates
        of the same instant, so a :class:`ModelPlant` stepping at ``k * period`` uses
        decision ``k``.
    Python-side configuration
        :attr:`policy` (the object whose methods are called; the same structure for the
        life of the system) and :attr:`rng`. Drake does not reseed Python systems: whoever
        starts a rollout sets both (:class:`ModelLoop` does).

    Parameters
    ----------
    batch_size, state_dim, action_dim : int
        ``M``, ``ds`` and ``da``.
    n_params : int
        ``B``, the size of one episode's parameter vector; 0 for ``policy.sample``.
    period : float
        Seconds between decisions.
    """

    def __init__(
        self,
        batch_size: int,
        state_dim: int,
        action_dim: int,
        n_params: int = 0,
        period: float = 1.0,
    ) -> None:
        super().__init__()
        self.batch_size = check_count("batch_size", batch_size)
        self.state_dim = check_count("state_dim", state_dim)
        self.action_dim = check_count("action_dim", action_dim)
        if (
            isinstance(n_params, bool)
            or not isinstance(n_params, (int, np.integer))
            or n_params < 0
        ):
            raise ValueError(f"n_params must be a non-negative integer, got {n_params!r}")
        self.n_params = int(n_params)
        self.period = check_period(period)
        self.policy = None
        self.rng = np.random.default_rng(0)
        m = self.batch_size
        self._states = self.DeclareVectorInputPort("states", m * self.state_dim)
        self._param_index = None
        if self.n_params:
            self._param_index = self.DeclareNumericParameter(BasicVector(m * self.n_params))
        self._action_state = self.DeclareDiscreteState(m * self.action_dim)
        self.DeclareStateOutputPort("actions", self._action_state)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.period, 0.0, self._decide)

    # ------------------------------------------------------------ configuration
    def set_policy(self, policy) -> None:
        """Use ``policy``: ``sample_with_params`` if ``n_params > 0``, else ``sample``."""
        method = "sample_with_params" if self.n_params else "sample"
        if not callable(getattr(policy, method, None)):
            raise TypeError(
                f"this BatchedPolicySystem (n_params={self.n_params}) needs a policy with "
                f"{method}, got {type(policy).__name__}"
            )
        da = getattr(policy, "action_dim", self.action_dim)
        if da != self.action_dim:
            raise ValueError(
                f"policy has action_dim={da}, the system was built for {self.action_dim}"
            )
        self.policy = policy

    def set_policy_params(self, context, params: np.ndarray) -> None:
        """Write the ``(M, B)`` per-episode parameters into the (root or own) ``context``."""
        if not self.n_params:
            raise ValueError("this BatchedPolicySystem has no parameters (n_params=0)")
        p = np.asarray(params, dtype=float)
        if p.shape != (self.batch_size, self.n_params):
            raise ValueError(
                f"params has shape {np.shape(params)}, expected ({self.batch_size}, "
                f"{self.n_params})"
            )
        self.GetMyMutableContextFromRoot(context).get_mutable_numeric_parameter(
            self._param_index
        ).SetFromVector(p.ravel())

    def get_actions(self, context) -> np.ndarray:
        """The held ``(M, da)`` actions in the (root or own) ``context``."""
        x = self.GetMyContextFromRoot(context).get_discrete_state(self._action_state)
        return x.CopyToVector().reshape(self.batch_size, self.action_dim)

    # ------------------------------------------------------------------ event
    def _decide(self, context, state) -> None:
        if self.policy is None:
            raise RuntimeError("BatchedPolicySystem has no policy; call set_policy first")
        m, da = self.batch_size, self.action_dim
        # A read-only view of the plant's states (EvalBasicVector), not a copy (Eval).
        s = self._states.EvalBasicVector(context).get_value().reshape(m, self.state_dim)
        if self.n_params:
            theta = context.get_numeric_parameter(self._param_index).get_value()
            a = self.policy.sample_with_params(s, theta.reshape(m, self.n_params))
        else:
            a = self.policy.sample(s, self.rng)
        a = np.asarray(a, dtype=float)
        if a.size != m * da or (a.ndim != 2 and not (a.ndim == 1 and da == 1)):
            raise ValueError(
                f"the policy returned actions of shape {a.shape} at t = {context.get_time():.4g}"
                f" s, expected ({m}, {da})"
            )
        state.get_mutable_discrete_state(self._action_state).SetFromVector(a.reshape(-1))


class ModelLoop:
    """A :class:`ModelPlant` and a :class:`BatchedPolicySystem` of the same batch shape
    ``(M, ds, da)`` wired in a feedback loop, built once with its Simulator and reused by
    every rollout.

    Attributes ``plant``, ``policy_system``, ``diagram`` and ``simulator`` are the Drake
    objects; :meth:`run` rewinds the simulator and runs one batch.
    """

    def __init__(self, plant: ModelPlant, policy_system: BatchedPolicySystem) -> None:
        shape = (plant.batch_size, plant.state_dim, plant.action_dim)
        if shape != (policy_system.batch_size, policy_system.state_dim, policy_system.action_dim):
            raise ValueError(
                f"the plant's batch shape (M, ds, da) = {shape} differs from the policy system's"
            )
        builder = DiagramBuilder()
        self.plant = builder.AddNamedSystem("model_plant", plant)
        self.policy_system = builder.AddNamedSystem("policy", policy_system)
        builder.Connect(self.policy_system.get_output_port(0), self.plant.get_input_port(0))
        builder.Connect(self.plant.get_output_port(0), self.policy_system.get_input_port(0))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.batch_size, self.state_dim, self.action_dim = shape
        self.n_params = policy_system.n_params
        self.period = plant.period

    def run(
        self,
        policy,
        initial_states: np.ndarray,
        horizon: int,
        rng: np.random.Generator,
        params: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Simulate ``horizon`` steps from ``initial_states (M, ds)``.

        ``params (M, B)`` are the per-episode parameters (required iff ``B > 0``). Both
        systems draw from ``rng`` itself (not a copy), so the caller's stream advances as
        :func:`~statrl_drake.rollout.rollout_batched` advances it. Returns the logged
        ``states (M, T+1, ds)`` and the policy's unclipped ``actions (M, T, da)``.
        """
        horizon = check_count("horizon", horizon)
        if (params is None) != (self.n_params == 0):
            raise ValueError(f"params must be given iff n_params > 0 (n_params={self.n_params})")
        m, ds, da = self.batch_size, self.state_dim, self.action_dim
        context = self.simulator.get_mutable_context()
        context.SetTime(0.0)
        self.plant.set_states(context, initial_states)
        self.policy_system.set_policy(policy)
        if params is not None:
            self.policy_system.set_policy_params(context, params)
        self.plant.reseed(rng)  # default_rng(Generator) is that Generator
        self.policy_system.rng = rng
        self.simulator.Initialize()
        # Views into the context's vectors: the updates copy into them, they stay valid.
        plant_states = self.plant.GetMyContextFromRoot(context).get_discrete_state(0)
        held = self.policy_system.GetMyContextFromRoot(context).get_discrete_state(0)
        states = np.empty((m, horizon + 1, ds))
        actions = np.empty((m, horizon, da))
        states[:, 0] = self.plant.get_states(context)
        try:
            for t in range(horizon):
                self.simulator.AdvanceTo((t + 1) * self.period)
                states[:, t + 1] = plant_states.get_value().reshape(m, ds)
                actions[:, t] = held.get_value().reshape(m, da)
        finally:
            # Hold no reference to the caller's Generator between rollouts.
            self.plant.reseed(0)
            self.policy_system.rng = np.random.default_rng(0)
        return states, actions


class ModelDiagram(BatchedEnv):
    """:meth:`ModelEnv.rollout <statrl_drake.model_based.ModelEnv.rollout>` simulated in Drake.

    Builds one :class:`ModelLoop` per batch shape on first use and keeps it, so repeated
    rollouts of the same size (the updates of M-PGPE) only rewrite the context.
    :meth:`rollout`'s arguments, random draws and result are those of ``ModelEnv.rollout``
    (same seed, same Episodes). The policy must have ``action_dim``. ``logp_behavior``
    (stochastic policies without ``param_sampler``) is computed from the logs, per step on
    the same arrays as the numpy loop.

    Parameters
    ----------
    model_env : ModelEnv
        The model, reward, start states and boxes.
    period : float
        Simulated seconds per time step (any positive value gives the same episodes).
    """

    def __init__(self, model_env: ModelEnv, period: float = 1.0) -> None:
        self.model_env = check_model_env(model_env)
        self.period = check_period(period)
        self._loops: dict[tuple[int, int, int, int], ModelLoop] = {}

    def loop(self, batch_size: int, state_dim: int, action_dim: int, n_params: int) -> ModelLoop:
        """The (cached) diagram for this batch shape."""
        key = (int(batch_size), int(state_dim), int(action_dim), int(n_params))
        if key not in self._loops:
            m, ds, da, b = key
            self._loops[key] = ModelLoop(
                ModelPlant(self.model_env, m, ds, da, self.period),
                BatchedPolicySystem(m, ds, da, b, self.period),
            )
        return self._loops[key]

    def start_states(
        self, n: int, rng: np.random.Generator, initial_states: np.ndarray | None = None
    ) -> np.ndarray:
        """The model env's start states (:meth:`ModelEnv.start_states`)."""
        return self.model_env.start_states(n, rng, initial_states)

    def run_batch(
        self, policy, s0: np.ndarray, horizon: int, rng: np.random.Generator, param_sampler
    ) -> Episodes:
        """The artificial episodes from ``s0 (N, ds)`` through the diagram."""
        env = self.model_env
        n = s0.shape[0]
        thetas = episode_params(policy, param_sampler, n, rng)
        da = getattr(policy, "action_dim", None)
        if da is None:
            raise TypeError(
                f"the Drake rollout needs policy.action_dim, got {type(policy).__name__}"
            )
        n_params = 0 if thetas is None else thetas.shape[1]
        loop = self.loop(n, s0.shape[1], da, n_params)
        states, raw = loop.run(policy, s0, horizon, rng, thetas)
        actions = env.clip_actions(raw)
        logp = None
        log_prob = getattr(policy, "log_prob", None)
        if thetas is None and getattr(policy, "stochastic", True) and log_prob is not None:
            logp = np.empty((n, horizon))
            try:
                for t in range(horizon):
                    logp[:, t] = log_prob(states[:, t], raw[:, t].copy())
            except NotImplementedError:
                logp = None
        return Episodes(
            states,
            actions,
            env.episode_rewards(states, actions),
            logp_behavior=logp,
            policy_params=thetas,
        )
