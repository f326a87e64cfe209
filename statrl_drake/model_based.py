"""Model-based policy search: artificial rollouts of a learned transition model and M-PGPE (ch. 10).

The recipe of §10.2: (1) collect a fixed budget of real transitions ``(s_m, a_m, s'_m)``;
(2) fit a transition model ``p-hat(s'|s, a)`` to them (LSCDE, GP, ... of
:mod:`statrl_drake.density`); (3) run a model-free learner on trajectories drawn from the
model, which cost no further real samples.

- :class:`ModelEnv` makes a fitted model an environment with the ``rollout`` of the numpy
  envs, rolling thousands of artificial episodes at once (one ``model.sample`` call per
  time step on the whole batch). The Drake counterpart is
  :class:`statrl_drake.drake.model_rollout.ModelDiagram`: the model as a stochastic plant
  (:class:`~statrl_drake.drake.model_plant.ModelPlant`) in a loop with a batched policy
  system, drawing the same numbers in the same order, so its episodes equal these bit
  for bit per seed.
- :func:`collect_transitions` turns episodes into the ``(X, Y)`` a model is fitted to.
- :func:`m_pgpe` is M-PGPE (§10.3): PGPE with the optimal baseline, its gradient and its
  baseline estimated from separate artificial batches (1000 each in §10.3.1.2), evaluated
  on the real system; ``rollout="numpy"`` (default) rolls the batches out with
  :class:`ModelEnv`, ``rollout="drake"`` through the Drake diagram, with identical results.

A model is anything with ``fit(X, Y) -> self``, ``sample(X, rng) -> (n, ds)`` (one draw of
``s'`` per row of ``X = (s, a)``) and, for model selection, ``log_density(X, Y) -> (n,)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.envs.model import ModelEnv, check_box
from statrl_drake.io import Saveable, state_array
from statrl_drake.policies import GaussianPrior, ParameterFree
from statrl_drake.rollout import check_count, check_rng
from statrl_drake.search.common import (
    DEVIATION_RESET,
    GradientEstimate,
    SearchCallback,
    SearchHistory,
    SearchResult,
    SearchStep,
    ascent_step,
    check_gamma,
    check_step_args,
    reset_nonpositive,
)
from statrl_drake.search.pgpe import pgpe_gradient

__all__ = [
    "COLLECTION_SCHEMES",
    "ROLLOUT_PATHS",
    "ModelBasedResult",
    "ModelEnv",
    "UniformBoxPolicy",
    "collect_transitions",
    "m_pgpe",
]

COLLECTION_SCHEMES = ("random", "policy")
ROLLOUT_PATHS = ("numpy", "drake")


def collect_transitions(episodes: Episodes) -> tuple[np.ndarray, np.ndarray]:
    """The model-fitting data of a batch of episodes (§10.2 step 1).

    Returns ``X = [s, a]`` of shape ``(N T, ds + da)`` and ``Y = s'`` of shape ``(N T, ds)``,
    rows time-major like :meth:`Episodes.transitions`. Continuous actions only.
    """
    if not isinstance(episodes, Episodes):
        raise TypeError(f"episodes must be an Episodes batch, got {type(episodes).__name__}")
    if episodes.discrete:
        raise ValueError(
            "collect_transitions needs continuous actions; got a discrete batch "
            f"(n_actions={episodes.n_actions})"
        )
    tr = episodes.transitions()
    return np.concatenate([tr.states, tr.actions], axis=1), tr.next_states.copy()


class UniformBoxPolicy(ParameterFree):
    """Actions drawn uniformly from the box ``[low, high]``: the book's random data
    collection (§10.3.1.2). Stochastic with the uniform density."""

    stochastic = True
    discrete = False

    def __init__(self, low, high) -> None:
        low, high = check_box("low", low, "high", high)
        if low is None or high is None or not np.all(np.isfinite(np.r_[low, high])):
            raise ValueError("UniformBoxPolicy needs finite low and high")
        self.low, self.high = np.broadcast_arrays(low, high)
        self.action_dim = self.low.size

    def sample(self, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        m = np.asarray(states).shape[0]
        return rng.uniform(self.low, self.high, size=(m, self.action_dim))

    def log_prob(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        a = np.asarray(actions, dtype=float).reshape(np.asarray(states).shape[0], -1)
        inside = np.all((a >= self.low) & (a <= self.high), axis=1)
        return np.where(inside, -np.sum(np.log(self.high - self.low)), -np.inf)


# --------------------------------------------------------------------- M-PGPE
@dataclass(frozen=True)
class ModelBasedResult(Saveable):
    """What :func:`m_pgpe` returns.

    Attributes
    ----------
    search : SearchResult
        The PGPE history: ``params`` rows ``(eta, tau)``, ``returns`` the mean artificial
        return of each update's gradient batch, ``baselines`` the optimal baseline from the
        separate baseline batch, ``test_returns`` the real-system returns of the rows of
        ``params`` listed in ``test_iterations`` (``None`` without test episodes).
    real_episodes : Episodes
        The real budget the model was fitted to.
    model
        The fitted model (a clone of the one passed to :func:`m_pgpe`).
    """

    search: SearchResult
    real_episodes: Episodes
    model: object
    test_iterations: np.ndarray | None = None
    """Updates after which ``test_returns`` were measured (0 = the start prior)."""

    @property
    def test_returns(self) -> np.ndarray | None:
        return self.search.test_returns

    @property
    def final_prior(self) -> GaussianPrior:
        return GaussianPrior.from_params(self.search.final_params)

    def _state(self) -> dict:
        """Everything, the model and the real episodes included (a model must be savable)."""
        return {"search": self.search, "real_episodes": self.real_episodes,
                "model": self.model, "test_iterations": self.test_iterations}  # fmt: skip

    @classmethod
    def _from_state(cls, state: dict) -> ModelBasedResult:
        if not isinstance(state["search"], SearchResult):
            raise ValueError("search must be a SearchResult")
        if not isinstance(state["real_episodes"], Episodes):
            raise ValueError("real_episodes must be Episodes")
        tests = state["test_iterations"]
        if tests is not None:
            tests = state_array(state, "test_iterations", (None,), integer=True)
        return cls(state["search"], state["real_episodes"], state["model"], tests)


def _collect(real_env, policy, prior, scheme, n, horizon, rng, random_policy) -> Episodes:
    if scheme == "random":
        if random_policy is None:
            low, high = (
                getattr(real_env, "action_low", None),
                getattr(real_env, "action_high", None),
            )
            if low is None or high is None:
                raise ValueError(
                    'collection="random" needs real_env.action_low/action_high or a random_policy'
                )
            random_policy = UniformBoxPolicy(low, high)
        return real_env.rollout(random_policy, n, horizon, rng)
    return real_env.rollout(policy, n, horizon, rng, param_sampler=prior.copy())


def m_pgpe(
    real_env,
    model,
    policy,
    prior: GaussianPrior,
    *,
    budget_episodes: int,
    collection: str = "random",
    n_iterations: int,
    n_artificial: int = 1000,
    n_baseline: int = 1000,
    horizon: int,
    gamma: float,
    learning_rate: float,
    rng: np.random.Generator,
    test_episodes: int = 100,
    random_policy=None,
    step: str = "normalized",
    tau_reset: float = DEVIATION_RESET,
    real_episodes: Episodes | None = None,
    model_env: Callable[[object], ModelEnv] | None = None,
    test_every: int = 1,
    callback: SearchCallback | None = None,
    rollout: str = "numpy",
) -> ModelBasedResult:
    """Model-based PGPE, M-PGPE (§10.2, §10.3).

    1. Collect ``budget_episodes`` real episodes of ``horizon`` steps (``budget_episodes *
       horizon`` transitions) at once, before any learning: ``collection="random"`` draws
       actions uniformly from the action box (``random_policy`` if given), the book's scheme
       for the chain walk (§10.3.1.2) and the humanoid (§10.3.2.2); ``"policy"`` runs the
       initial prior's PGPE policies instead.
    2. ``model.fit(X, Y)`` on those transitions (:func:`collect_transitions`).
    3. ``n_iterations`` times: roll ``n_artificial`` episodes through the model
       (:class:`ModelEnv`, or its Drake diagram with ``rollout="drake"``; parameters drawn
       from the current prior) for the gradient and
       another ``n_baseline`` for the optimal baseline ``xi*`` of §9.2.2, estimate the
       PGPE-OB gradient with :func:`~statrl_drake.search.pgpe.pgpe_gradient` at that fixed
       ``xi``, and step ``rho = (eta, tau)``. Using separate batches keeps the baseline
       independent of the samples it is subtracted from (§10.3.1.2 uses 1000 + 1000).

    Step rule and deviation reset are those of :func:`~statrl_drake.search.pgpe.pgpe`
    (``step="normalized"`` by default; a ``tau_b <= 0`` is reset to 0.05, §9.2.4.3).

    Parameters
    ----------
    real_env
        The real system: ``rollout(policy, n, horizon, rng, param_sampler=...)``, plus
        ``model_env(model)`` (every Drake task), or ``reward(s, a, s')``,
        ``sample_initial_states(n, rng)`` and optionally the boxes (:meth:`ModelEnv.like`).
    model
        A transition model (``fit``/``sample``). A clone of it is fitted and returned as
        ``result.model``: :func:`statrl_drake.density.clone` (meta-estimators such as
        :class:`~statrl_drake.density.FitOnSubsample` clone what they wrap; a model without
        ``get_params`` is deep-copied), so the fit is the one the caller's object would
        give with its hyper-parameters and seed, and the caller's object is never modified.
    policy
        The deterministic policy with ``sample_with_params`` (``n_params == prior.n_dim``).
    prior : GaussianPrior
        The initial prior (copied).
    rng : numpy.random.Generator
        Draws the real budget, then the artificial episodes; the test episodes use a child
        generator (``rng.spawn``) so that evaluation does not change the learning run.
    test_episodes : int
        Real episodes per evaluation (book: 100); 0 for none.
    real_episodes : Episodes, optional
        An already collected budget (e.g. the humanoid's random scheme of §10.3.2.2, with
        its own start states); then nothing is collected and ``budget_episodes`` must equal
        its number of episodes.
    model_env : callable, optional
        ``model_env(fitted_model) -> ModelEnv``; default :meth:`ModelEnv.like`.
    test_every : int
        Evaluate the start prior, every ``test_every``-th update and the last one;
        ``test_returns`` then holds those evaluations only, in order (``test_iterations``
        of the result says which).
    callback : callable, optional
        ``callback(step)`` after every update, ``step`` a
        :class:`~statrl_drake.search.common.SearchStep` (the one callback signature of the
        search drivers): ``iteration`` from 0, ``current`` the updated prior (do not modify
        it), ``estimate`` the PGPE-OB gradient, ``test_return`` the real-system return if
        this update was evaluated. Returning True stops the run after this update.
    rollout : {"numpy", "drake"}
        Where the artificial batches run: ``"numpy"``, :meth:`ModelEnv.rollout`;
        ``"drake"``, the model as a stochastic Drake plant in a loop with a batched policy
        system (:class:`statrl_drake.drake.model_rollout.ModelDiagram`, built once per batch
        size and reused by every update). Both draw the same random numbers in the same
        order, so the same seed gives the same result on either path.

    Returns
    -------
    ModelBasedResult
    """
    check_rng(rng)
    if not isinstance(prior, GaussianPrior):
        raise TypeError(f"prior must be a GaussianPrior, got {type(prior).__name__}")
    if getattr(policy, "n_params", prior.n_dim) != prior.n_dim:
        raise ValueError(
            f"the prior is over {prior.n_dim} parameters but the policy has {policy.n_params}"
        )
    if collection not in COLLECTION_SCHEMES:
        raise ValueError(f"collection must be one of {COLLECTION_SCHEMES}, got {collection!r}")
    if rollout not in ROLLOUT_PATHS:
        raise ValueError(f"rollout must be one of {ROLLOUT_PATHS}, got {rollout!r}")
    for name in ("fit", "sample"):
        if not callable(getattr(model, name, None)):
            raise TypeError(f"model must have a {name} method, got {type(model).__name__}")
    budget = check_count("budget_episodes", budget_episodes)
    k_max = check_count("n_iterations", n_iterations)
    n_grad = check_count("n_artificial", n_artificial)
    n_base = check_count("n_baseline", n_baseline)
    horizon = check_count("horizon", horizon)
    check_gamma(gamma)
    check_step_args(learning_rate=learning_rate, step=step, test_episodes=test_episodes)

    every = check_count("test_every", test_every)
    if real_episodes is not None and real_episodes.n_episodes != budget:
        raise ValueError(
            f"real_episodes holds {real_episodes.n_episodes} episodes, budget_episodes is {budget}"
        )

    prior = prior.copy()
    test_rng = rng.spawn(1)[0] if test_episodes else None
    from statrl_drake.density.base import clone

    model = clone(model, safe=False)
    # The model env first: a task without a reward on observations fails before any real
    # episode is spent (the model is fitted in place below).
    sim = ModelEnv.like(real_env, model) if model_env is None else model_env(model)
    if real_episodes is None:
        real = _collect(real_env, policy, prior, collection, budget, horizon, rng, random_policy)
    else:
        real = real_episodes
    fitted = model.fit(*collect_transitions(real))
    if fitted is not model:
        raise TypeError(f"{type(model).__name__}.fit must return self (the fitted model)")
    artificial = sim
    if rollout == "drake":
        # Imported here: the learners do not depend on Drake unless asked to.
        from statrl_drake.drake.model_rollout import ModelDiagram

        artificial = ModelDiagram(sim)

    def evaluate() -> float:
        episodes = real_env.rollout(
            policy, int(test_episodes), horizon, test_rng, param_sampler=prior.copy()
        )
        return float(np.mean(episodes.returns(gamma)))

    b = prior.n_dim
    history = SearchHistory(prior.params, evaluate() if test_rng is not None else None)
    test_iterations = [0] if test_rng is not None else []
    for k in range(1, k_max + 1):
        grad_batch = artificial.rollout(policy, n_grad, horizon, rng, param_sampler=prior.copy())
        base_batch = artificial.rollout(policy, n_base, horizon, rng, param_sampler=prior.copy())
        xi = pgpe_gradient(
            base_batch.returns(gamma), base_batch.policy_params, prior, "optimal"
        ).baseline
        returns = grad_batch.returns(gamma)
        grad = pgpe_gradient(returns, grad_batch.policy_params, prior, xi).grad
        delta = ascent_step(grad, grad, learning_rate, step)
        new, n_reset = reset_nonpositive(prior.params + delta, slice(b, 2 * b), tau_reset)
        prior.params = new
        score = None
        if test_rng is not None and (k % every == 0 or k == k_max):
            score = evaluate()
            test_iterations.append(k)
        history.add(prior.params, float(np.mean(returns)), float(np.linalg.norm(grad)),
                    baseline=xi, effective_sample_size=float(n_grad), n_samples=n_grad,
                    resets=n_reset, test_return=score)  # fmt: skip
        if callback is not None:
            estimate = GradientEstimate(grad, xi, n_grad, float(n_grad), 0.0)
            if callback(SearchStep(k - 1, prior, estimate, score)):
                break
    return ModelBasedResult(
        search=history.result(),
        real_episodes=real,
        model=model,
        test_iterations=np.array(test_iterations, dtype=np.int64),
    )
