"""The kernel models of chapter 10 against PETS, on the same Drake robots and real budgets.

Beyond the book. PETS (Chua et al. 2018) is what a model-based RL practitioner would run
today on a small continuous-control task: an ensemble of probabilistic neural networks,
trajectory sampling and CEM planning. This experiment puts the package's transition
models (LSCDE, a bootstrap ensemble of LSCDEs, the GP) under the same receding-horizon
planners, M-PGPE and model-free PGPE on the same real episodes, and PETS itself (MBRL-Lib,
run from its own environment by ``experiments/bench/pets_peer.py``), on three tasks:

- ``cartpole``: the Drake cart-pole swing-up of §4.5.1 with a continuous force in the
  book's ``[-50, 50]`` N (its discrete action set made a box), the pole angle wrapped to
  ``[-pi, pi)`` (upright 0) so the goal is not on the wrap's seam; gamma 0.95;
- ``humanoid``: the noisy 2-joint CB-i reach of Figure 10.9 (bimodal actuator noise),
  gamma 0.9;
- ``chain``: the continuous chain walk of Figure 10.4 (Gaussian transitions), gamma 0.99.

The protocol is PETS' loop, the same for every method. A run draws ``random_episodes``
real episodes with uniform random actions, then, episode after episode until the task's
budget of ``episodes``: the method learns from every real episode so far (fits its
model, or updates its policy) and acts for one real episode of the task's horizon. Every
method of a run sees the same random episodes and the same start state of its k-th
episode (a task stream seeded from the run's seed), so methods are compared per run (paired
tests). Measured per real episode: its discounted return (the learning curve, against the
real steps spent), the method's cumulative CPU time (model fits and policy updates timed
with ``time.process_time`` plus the planners' own CPU time per decision; the simulation of
the real robot is not counted), and, for the model-based methods, the held-out
log-likelihood of that episode's real transitions under the model that acted in it (fitted
before it was seen), in nats per transition, in the task's observation units.

Methods: ``<cem|mppi>_<lscde|ensemble|gp>`` (receding-horizon CEM or MPPI on LSCDE, on
:class:`~statrl_drake.density.BootstrapEnsemble` of LSCDEs with trajectory sampling, or on
the GP); ``m_pgpe_lscde`` (M-PGPE's updates on LSCDE after every real episode, from the
prior it reached, each real episode drawn from the current prior); ``pgpe`` (model-free
IW-PGPE-OB on the same real episodes: its real episodes are drawn from its current prior,
and after each it takes ``pgpe_updates`` importance-weighted steps on all of them);
``pets`` (read from ``pets_results/<task>.jsonl``, written by ``pets_peer.py`` for the same
seeds and protocol; missing files are reported in the summary, never replaced).

CEM and MPPI use PETS' settings on MBRL-Lib's cart-pole (population 350, 5 iterations,
horizon 15, 10% elites, smoothing 0.1) by default, and ``n_samples = 5`` model
trajectories per candidate (one per ensemble member: the ensemble's row rule gives every
candidate each member once). Model sizes: LSCDE 300 centres, the GP 300 training pairs.

**Measured** at a reduced scale (one core of a 2-core machine at load average 14-17 from
other jobs; the runs of commit c2a6a40, summarised by dcccf96; PETS and our planners both
at population 100 x 3 iterations, 5 particles / model samples per candidate; LSCDE 200
centres with 3 ridge values, the GP 200 pairs; mean ± s.e. over runs):

- *chain* (10 runs, 8 episodes of 10 steps = 80 real steps, planning horizon 10): mean
  return over the 7 learning episodes CEM-MPC (GP) 8.18 ± 0.23, PETS 7.78 ± 0.15, CEM-MPC
  (LSCDE) 6.13 ± 0.22, (LSCDE ensemble) 5.70 ± 0.39, M-PGPE (LSCDE) 4.94 ± 0.27,
  model-free PGPE 1.59 ± 0.34; final episode PETS 8.79 ± 0.34, GP 8.11, LSCDE 8.02,
  ensemble 8.22 (no final difference significant). CPU seconds for the whole run: GP 2.2,
  LSCDE 3.8, ensemble 12.4, PETS 21.8. Held-out log-likelihood per transition: GP -0.84,
  PETS -1.05, ensemble -2.19, LSCDE -3.35. The GP beats PETS on the curve (paired p =
  0.013) at a tenth of its CPU time (ratio 0.10, not significantly below); PETS beats
  every LSCDE planner on the curve (p < 0.001): from 10-30 transitions the networks and
  the GP learn the shift ``s' = s + a`` that LSCDE's kernels blur.
- *cartpole* (3 runs, 6 episodes of 40 steps = 240 real steps, MBRL-Lib's 5,000 in
  miniature; GP- and MPPI-planners, M-PGPE left out for time): nobody learns the swing-up
  in 240 steps, and each episode's return is set mostly by its shared start state. Mean
  return over the 5 learning episodes CEM-MPC (LSCDE ensemble) -5.39 ± 3.09, (GP) -6.26,
  (LSCDE) -6.28, model-free PGPE -7.24, PETS -7.36 ± 2.51 (the ensemble above PETS by
  1.97, paired one-sided p = 0.050 over 3 runs: weak). CPU seconds: LSCDE 15.9, ensemble
  31.1, GP 44.1, PETS 94.1: a sixth to a half of PETS', not a tenth. Held-out
  log-likelihood: GP -1.99, PETS -3.17, LSCDE -3.50, ensemble -3.48.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import pathlib
import time
from dataclasses import dataclass, field

import numpy as np

NAME = "pets_compare"
REPRODUCES = (
    "Beyond the book: LSCDE, an LSCDE ensemble and the GP under CEM/MPPI, M-PGPE and PGPE "
    "against PETS (MBRL-Lib) on the Drake cart-pole, the noisy 2-joint reach and the chain"
)
TASKS = ("cartpole", "humanoid", "chain")
MODELS = ("lscde", "ensemble", "gp")
PLANNERS = ("cem", "mppi")
PLANNER_METHODS = tuple(f"{p}_{m}" for p in PLANNERS for m in MODELS)
METHODS = PLANNER_METHODS + ("m_pgpe_lscde", "pgpe", "pets")
LABELS = {
    **{
        f"{p}_{m}": f"{p.upper()}-MPC ({name})"
        for p in PLANNERS
        for m, name in zip(MODELS, ("LSCDE", "LSCDE ensemble", "GP"), strict=True)
    },
    "m_pgpe_lscde": "M-PGPE (LSCDE)",
    "pgpe": "PGPE (model-free)",
    "pets": "PETS (MBRL-Lib)",
}
GAMMA = {"cartpole": 0.95, "humanoid": 0.9, "chain": 0.99}


@dataclass
class Config:
    """Settings; defaults are the full protocol (PETS' planner settings, 10 runs)."""

    n_trials: int = 10
    """Runs per task and method (paired across methods by the run's seed)."""
    tasks: tuple[str, ...] = TASKS
    """Tasks: ``cartpole``, ``humanoid``, ``chain``."""
    methods: tuple[str, ...] = METHODS
    """Methods: ``<cem|mppi>_<lscde|ensemble|gp>``, ``m_pgpe_lscde``, ``pgpe``, ``pets``."""
    episodes: dict = field(default_factory=lambda: {"cartpole": 30, "humanoid": 15, "chain": 20})
    """Real episodes per run and task, the random ones included (MBRL-Lib's cart-pole:
    5,000 steps = 25 of its 200-step episodes; here 30 of 100 steps)."""
    horizons: dict = field(default_factory=lambda: {"cartpole": 100, "humanoid": 100, "chain": 10})
    """Steps per real episode (the tasks' own horizons: 10 s, 5 s, 10 steps)."""
    random_episodes: int = 1
    """Episodes of uniform random actions that start every run."""
    lscde_centers: int = 300
    """LSCDE kernel centres (every model, the ensemble's members included)."""
    lscde_sigmas: tuple[float, ...] | None = None
    """LSCDE's candidate widths (standardised units); ``None``: its own grid of 9 around
    the median distance, chosen by cross-validation with ``lscde_lams``."""
    lscde_lams: tuple[float, ...] | None = None
    """LSCDE's candidate ridge parameters; ``None``: its own grid of 9."""
    gp_train: int = 300
    """GP training pairs kept (subset of data)."""
    ensemble_members: int = 5
    """Members of the bootstrap ensemble (PETS: 5)."""
    plan_horizon: int = 15
    """Planning horizon H (MBRL-Lib's cart-pole: 15)."""
    population: int = 350
    """Candidate sequences per planner iteration (MBRL-Lib's cart-pole: 350)."""
    plan_iterations: int = 5
    """Planner iterations per decision (MBRL-Lib's cart-pole: 5)."""
    n_samples: int = 5
    """Model trajectories per candidate (a multiple of ``ensemble_members`` gives every
    candidate each member equally often)."""
    elite_fraction: float = 0.1
    """CEM: the fraction kept as elites (MBRL-Lib: 0.1)."""
    smoothing: float = 0.1
    """CEM: the weight of the previous mean and deviation (MBRL-Lib's ``alpha``: 0.1)."""
    init_std: float = 0.5
    """CEM: the initial deviation, as a fraction of the box's half-width."""
    temperature: float = 0.1
    """MPPI: temperature, in units of the return."""
    noise_std: float = 0.3
    """MPPI: perturbation deviation, as a fraction of the box's half-width."""
    mpgpe_updates: int = 20
    """M-PGPE updates after every real episode."""
    mpgpe_artificial: int = 200
    """M-PGPE artificial trajectories per update, for the gradient and for the baseline."""
    pgpe_updates: int = 20
    """Model-free IW-PGPE-OB updates after every real episode (on all of them)."""
    learning_rate: float = 0.1
    """Normalised PGPE step length (M-PGPE and PGPE)."""
    pets_results: str = "pets_peer"
    """Directory of ``pets_peer.py``'s ``<task>.jsonl`` files (relative to the working
    directory); PETS is reported missing where they are not."""

    def __post_init__(self) -> None:
        bad = [t for t in self.tasks if t not in TASKS]
        if bad:
            raise ValueError(f"unknown tasks {bad}; known: {TASKS}")
        bad = [m for m in self.methods if m not in METHODS]
        if bad:
            raise ValueError(f"unknown methods {bad}; known: {METHODS}")
        for name in ("episodes", "horizons"):
            table = getattr(self, name)
            missing = [t for t in self.tasks if t not in table]
            if missing or any(int(table[t]) < 1 for t in self.tasks):
                raise ValueError(f"{name} must give a positive count for every task, got {table}")
        if any(self.episodes[t] <= self.random_episodes for t in self.tasks):
            raise ValueError("episodes must exceed random_episodes for every task")
        if self.random_episodes < 1:
            raise ValueError("random_episodes must be >= 1 (the models need data)")

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            tasks=("chain", "humanoid"),
            methods=("cem_lscde", "mppi_ensemble", "cem_gp", "m_pgpe_lscde", "pgpe", "pets"),
            episodes={"chain": 3, "humanoid": 2, "cartpole": 2},
            horizons={"chain": 5, "humanoid": 8, "cartpole": 8},
            lscde_centers=20,
            lscde_sigmas=(0.5,),
            lscde_lams=(0.1,),
            gp_train=20,
            ensemble_members=2,
            plan_horizon=3,
            population=8,
            plan_iterations=2,
            n_samples=2,
            mpgpe_updates=2,
            mpgpe_artificial=8,
            pgpe_updates=2,
        )


# ------------------------------------------------------------------------- tasks
@dataclass
class Task:
    """What a learning run needs of a task."""

    name: str
    env: object
    horizon: int
    gamma: float
    policy: object
    """The deterministic policy PGPE and M-PGPE search (``sample_with_params``)."""
    prior: object
    """Their initial GaussianPrior."""

    @property
    def action_low(self):
        return np.asarray(self.env.action_low, dtype=float)

    @property
    def action_high(self):
        return np.asarray(self.env.action_high, dtype=float)

    def model_env(self, model):
        from statrl_drake.model_based import ModelEnv

        return ModelEnv.like(self.env, model)


def cartpole_env():
    """The Drake cart-pole with a continuous force in ``[-50, 50]`` N, angle in ``[-pi, pi)``."""
    from statrl_drake.drake import make_env
    from statrl_drake.drake.tasks import CartPoleSwingUp

    scenario = make_env("cartpole").scenario.with_box_actions()
    scenario.observation[0].wrap = "minus_pi_to_pi"
    return CartPoleSwingUp(scenario.validate())


def make_task(name: str, horizon: int) -> Task:
    from statrl_drake.policies import DeterministicLinearPolicy, GaussianPrior

    if name == "chain":
        from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy

        policy = six_gaussian_policy(np.zeros(6))
        return Task(
            name,
            ContinuousChainWalk("gaussian"),
            horizon,
            GAMMA[name],
            policy,
            GaussianPrior(np.zeros(6), np.ones(6)),
        )
    if name == "humanoid":
        from statrl_drake.experiments import _humanoid10

        env = _humanoid10.task_env("humanoid_2dof_noisy")
        policy = env.linear_policy()
        n = policy.n_params
        return Task(
            name, env, horizon, GAMMA[name], policy, GaussianPrior(np.zeros(n), np.full(n, 0.5))
        )
    from statrl_drake.features import GaussianKernel

    env = cartpole_env()
    grid = np.array([(a, v) for a in np.linspace(-np.pi, np.pi, 5) for v in (-4.0, 0.0, 4.0)])
    policy = DeterministicLinearPolicy(GaussianKernel(grid, sigma=1.5), action_dim=1)
    n = policy.n_params
    return Task(
        name, env, horizon, GAMMA[name], policy, GaussianPrior(np.zeros(n), np.full(n, 20.0))
    )


# ------------------------------------------------------------------------ models
def make_model(kind: str, config: Config, seed: int):
    from statrl_drake.density import make_estimator

    lscde = dict(n_centers=config.lscde_centers, sigmas=config.lscde_sigmas, lams=config.lscde_lams)
    if kind == "lscde":
        return make_estimator("lscde", random_state=seed, **lscde)
    if kind == "ensemble":
        members = make_estimator("lscde", **lscde)
        return make_estimator(
            "ensemble", estimator=members, n_members=config.ensemble_members, random_state=seed
        )
    if kind == "gp":
        return make_estimator("gp", max_train_samples=config.gp_train, random_state=seed)
    raise ValueError(f"unknown model {kind!r}")


def make_planner(kind: str, config: Config, task: Task):
    from statrl_drake.planning import CEMPlanner, MPPIPlanner

    common = dict(
        horizon=config.plan_horizon,
        population=config.population,
        iterations=config.plan_iterations,
        n_samples=config.n_samples,
        gamma=task.gamma,
    )
    if kind == "cem":
        elites = max(1, round(config.elite_fraction * config.population))
        return CEMPlanner(
            task.action_low,
            task.action_high,
            elites=elites,
            init_std=config.init_std,
            smoothing=config.smoothing,
            **common,
        )
    return MPPIPlanner(
        task.action_low,
        task.action_high,
        temperature=config.temperature,
        noise_std=config.noise_std,
        **common,
    )


# ---------------------------------------------------------------------- learners
class Learner:
    """One method in the loop: ``learn`` from all real episodes so far, then ``act`` (the
    policy and parameter sampler of the next real episode); ``acting_cpu`` is CPU time
    spent while acting (planning), ``loglik(X, Y)`` the model's mean log-density or None."""

    acting_cpu = 0.0

    def learn(self, real, last=None) -> None:
        """``real``: every real episode so far (states, actions, rewards); ``last``: the
        newest one as collected (with its policy parameters), None for the random ones."""
        raise NotImplementedError

    def act(self):
        raise NotImplementedError

    def loglik(self, X, Y) -> float | None:
        return None

    def final(self) -> dict:
        return {}


class PlannerLearner(Learner):
    """Refit the model to every real transition, then plan with CEM or MPPI on it."""

    def __init__(self, task: Task, planner, model) -> None:
        self.task, self.planner, self.template, self.model = task, planner, model, None
        self._stats = None

    def learn(self, real, last=None) -> None:
        from statrl_drake.model_based import collect_transitions

        self.model = copy.deepcopy(self.template).fit(*collect_transitions(real))

    def act(self):
        from statrl_drake.planning import PlannerStats, RecedingHorizonPolicy

        if self._stats is None:
            self._stats = PlannerStats()
        policy = RecedingHorizonPolicy(self.planner, self.task.model_env(self.model), self._stats)
        return policy, None

    @property
    def acting_cpu(self) -> float:
        return 0.0 if self._stats is None else self._stats.cpu_seconds

    def loglik(self, X, Y) -> float:
        return float(np.mean(self.model.log_density(X, Y)))


class MPGPELearner(Learner):
    """M-PGPE's updates on the model refitted to all real episodes, from the prior reached."""

    def __init__(self, task: Task, model, config: Config, rng) -> None:
        self.task, self.template, self.config, self.rng = task, model, config, rng
        self.prior, self.model = task.prior.copy(), None

    def learn(self, real, last=None) -> None:
        from statrl_drake.model_based import m_pgpe

        c = self.config
        result = m_pgpe(
            self.task.env,
            self.template,
            self.task.policy,
            self.prior,
            budget_episodes=real.n_episodes,
            n_iterations=c.mpgpe_updates,
            n_artificial=c.mpgpe_artificial,
            n_baseline=c.mpgpe_artificial,
            horizon=self.task.horizon,
            gamma=self.task.gamma,
            learning_rate=c.learning_rate,
            rng=self.rng,
            test_episodes=0,
            real_episodes=real,
            model_env=self.task.model_env,
        )
        self.prior, self.model = result.final_prior, result.model

    def act(self):
        return self.task.policy, self.prior.copy()

    def loglik(self, X, Y) -> float:
        return float(np.mean(self.model.log_density(X, Y)))

    def final(self) -> dict:
        return {"final_params": self.prior.params.tolist()}


class PGPELearner(Learner):
    """Model-free IW-PGPE-OB (§9.3.2) on the real episodes its own priors drew."""

    def __init__(self, task: Task, config: Config) -> None:
        self.task, self.config = task, config
        self.prior = task.prior.copy()
        self.thetas, self.returns, self.log_behaviour = [], [], []
        self._sampler = None

    def learn(self, real, last=None) -> None:
        from statrl_drake.search.common import ascent_step, reset_nonpositive
        from statrl_drake.search.pgpe import pgpe_gradient

        if last is None or self._sampler is None:
            return  # the random episodes carry no policy parameters
        thetas = np.asarray(last.policy_params)
        self.thetas.append(thetas)
        self.returns.append(last.returns(self.task.gamma))
        self.log_behaviour.append(self._sampler.log_prob(thetas))
        th = np.concatenate(self.thetas)
        ret = np.concatenate(self.returns)
        log_b = np.concatenate(self.log_behaviour)
        for _ in range(self.config.pgpe_updates):
            est = pgpe_gradient(ret, th, self.prior, "optimal", self.prior.log_prob(th) - log_b)
            params = self.prior.params + ascent_step(est.grad, est.grad, self.config.learning_rate)
            params, _ = reset_nonpositive(params, slice(self.prior.n_dim, None))
            self.prior.params = params

    def act(self):
        self._sampler = self.prior.copy()
        return self.task.policy, self._sampler.copy()

    def final(self) -> dict:
        return {"final_params": self.prior.params.tolist()}


def make_learner(method: str, config: Config, task: Task, seed: int) -> Learner:
    if method == "pgpe":
        return PGPELearner(task, config)
    if method == "m_pgpe_lscde":
        return MPGPELearner(
            task, make_model("lscde", config, seed), config, np.random.default_rng(seed)
        )
    kind, _, model = method.partition("_")
    return PlannerLearner(task, make_planner(kind, config, task), make_model(model, config, seed))


# --------------------------------------------------------------------- the loop
def task_streams(seed: int, task_index: int) -> tuple[int, list[int]]:
    """The seed of a run's random episodes and of each later episode's start (shared by
    every method of the run, the outside PETS line included)."""
    ss = np.random.SeedSequence(seed, spawn_key=(task_index,))
    words = ss.generate_state(64, dtype=np.uint32)
    return int(words[0]), [int(w) for w in words[1:]]


def method_seed(seed: int, task_index: int, method: str) -> int:
    """The method's own stream (models, planners, PGPE draws), fixed by its name."""
    key = (task_index, 1 + METHODS.index(method))
    return int(np.random.SeedSequence(seed, spawn_key=key).generate_state(1, np.uint32)[0])


def learning_run(task: Task, learner: Learner, config: Config, seed: int, progress=None) -> dict:
    """One method's run on one task: the curve of real returns, cumulative CPU seconds and
    held-out log-likelihoods, one entry per real episode (see the module docstring)."""
    return learning_loop(task, learner, config, seed, progress)[0]


def learning_loop(task: Task, learner: Learner, config: Config, seed: int, progress=None):
    """:func:`learning_run`'s record, every real episode (plain) and the last one."""
    from statrl_drake.data import Episodes
    from statrl_drake.model_based import UniformBoxPolicy, collect_transitions

    n_eps = int(config.episodes[task.name])
    random_seed, starts = task_streams(seed, TASKS.index(task.name))
    if n_eps - config.random_episodes > len(starts):
        raise ValueError(f"at most {len(starts) + config.random_episodes} episodes per run")
    random = UniformBoxPolicy(task.action_low, task.action_high)
    real = _plain(
        task.env.rollout(
            random, config.random_episodes, task.horizon, np.random.default_rng(random_seed)
        )
    )
    returns = list(real.returns(task.gamma))
    cpu, logliks, learn_cpu, last = [0.0] * len(returns), [None] * len(returns), 0.0, None
    for k in range(n_eps - config.random_episodes):
        t0 = time.process_time()
        learner.learn(real, last)
        policy, sampler = learner.act()
        learn_cpu += time.process_time() - t0
        last = task.env.rollout(
            policy, 1, task.horizon, np.random.default_rng(starts[k]), param_sampler=sampler
        )
        X, Y = collect_transitions(last)
        logliks.append(learner.loglik(X, Y))
        returns.append(float(last.returns(task.gamma)[0]))
        cpu.append(learn_cpu + learner.acting_cpu)
        real = Episodes.concatenate([real, _plain(last)])
        if progress is not None:
            progress(k + 1, n_eps - config.random_episodes)
    steps = (np.arange(1, n_eps + 1) * task.horizon).tolist()
    record = {
        "returns": [float(r) for r in returns],
        "cpu": cpu,
        "loglik": logliks,
        "steps": steps,
        **learner.final(),
    }
    return record, real, last


def _plain(episodes):
    """States, actions and rewards only: the fields every method's episodes share."""
    from statrl_drake.data import Episodes

    return Episodes(episodes.states, episodes.actions, episodes.rewards)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    from threadpoolctl import threadpool_limits

    out: dict = {"seed": int(seed)}
    ours = [m for m in config.methods if m != "pets"]
    total, done = len(config.tasks) * len(ours), 0
    with threadpool_limits(1):  # one core: small matrices, a shared machine
        for name in config.tasks:
            task = make_task(name, int(config.horizons[name]))
            out[name] = {}
            for method in ours:
                learner = make_learner(
                    method, config, task, method_seed(seed, TASKS.index(name), method)
                )
                out[name][method] = learning_run(task, learner, config, seed)
                done += 1
                if progress is not None:
                    progress(done, total)
            if "pets" in config.methods:
                out[name]["pets"] = read_pets(config, name, seed)
    return out


# --------------------------------------------------------------------- PETS files
def protocol_key(config: Config, task: str) -> dict:
    """What a PETS result must share with this run to be paired with it."""
    return {
        "task": task,
        "episodes": int(config.episodes[task]),
        "horizon": int(config.horizons[task]),
        "random_episodes": config.random_episodes,
    }


def read_pets(config: Config, task: str, seed: int) -> dict:
    """The outside line's run for ``(task, seed)``, or ``{"missing": reason}``."""
    path = pathlib.Path(config.pets_results) / f"{task}.jsonl"
    if not path.is_file():
        return {"missing": f"no file {path} (run experiments/bench/pets_peer.py)"}
    want = protocol_key(config, task)
    found = None
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        rec = json.loads(line)
        if rec.get("seed") == int(seed) and rec.get("protocol") == want:
            found = rec
    if found is None:
        return {"missing": f"{path} has no run for seed {seed} with protocol {want}"}
    keys = ("returns", "cpu", "loglik", "steps")
    return {k: found[k] for k in keys} | {"pets_config": found.get("pets_config")}


# -------------------------------------------------------------------- summary
def _claims(task: str, rows: dict) -> list[dict]:
    """Per method against PETS, paired by run: the final return, the mean return of the
    episodes after the random ones (the area under the learning curve), and CPU time
    under a tenth of PETS'. A "contradicted" verdict on a return claim is PETS winning."""
    from statrl_drake.experiments import stats

    out = []
    if "pets" not in rows:
        return out
    pets = rows["pets"]
    for method in rows:
        if method in ("pets", "pgpe"):
            continue
        ours, label = rows[method], LABELS[method]
        for key, what in (("final", "final return"), ("curve", "mean return over the episodes")):
            text = f"{task}: {label} matches or beats PETS at equal real steps ({what})"
            out.append(stats.paired(ours[key], pets[key], text, method, "pets"))
        text = f"{task}: {label} spends under a tenth of PETS' CPU time"
        out.append(
            stats.paired(0.1 * np.asarray(pets["cpu"]), ours["cpu"], text, "pets/10", method)
        )
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    from statrl_drake.experiments import stats

    out: dict = {"n_trials": len(trials), "tasks": {}, "missing": {}}
    for task in config.tasks:
        entry: dict = {
            "methods": [],
            "steps": None,
            "curve_mean": {},
            "curve_se": {},
            "final_mean": {},
            "final_se": {},
            "cpu_mean": {},
            "cpu_se": {},
            "loglik_mean": {},
            "loglik_se": {},
            "final": {},
            "curve_return_mean": {},
            "curve_return_se": {},
        }
        rows = {}
        for method in config.methods:
            runs = [t[task][method] for t in trials]
            missing = [r["missing"] for r in runs if "missing" in r]
            if missing:
                out["missing"][f"{task}/{method}"] = missing[0]
                continue
            curves = np.array([r["returns"] for r in runs])
            cpu = np.array([r["cpu"][-1] for r in runs])
            mean, se = stats.mean_se(curves)
            entry["methods"].append(method)
            entry["steps"] = runs[0]["steps"]
            entry["curve_mean"][method], entry["curve_se"][method] = mean.tolist(), se.tolist()
            entry["final_mean"][method], entry["final_se"][method] = float(mean[-1]), float(se[-1])
            entry["cpu_mean"][method], entry["cpu_se"][method] = stats.mean_se(cpu)
            entry["final"][method] = curves[:, -1].tolist()
            area = curves[:, config.random_episodes :].mean(axis=1)
            entry["curve_return_mean"][method], entry["curve_return_se"][method] = stats.mean_se(
                area
            )
            ll = [
                np.mean([v for v in r["loglik"] if v is not None])
                for r in runs
                if any(v is not None for v in r["loglik"])
            ]
            if len(ll) == len(runs):
                entry["loglik_mean"][method], entry["loglik_se"][method] = stats.mean_se(ll)
            rows[method] = {"final": curves[:, -1], "curve": area, "cpu": cpu}
        entry["claims"] = _claims(task, rows)
        ours = [m for m in entry["methods"] if m != "pets"]
        entry["best"] = max(ours, key=entry["final_mean"].get) if ours else None
        out["tasks"][task] = entry
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    from statrl_drake.experiments.stats import pyplot, save_figure

    tasks = list(summary["tasks"])
    fig, axes = pyplot().subplots(2, len(tasks), figsize=(5.0 * len(tasks), 7.4), squeeze=False)
    colours = {m: f"C{i}" for i, m in enumerate(METHODS)}
    for j, task in enumerate(tasks):
        entry = summary["tasks"][task]
        x = np.array(entry["steps"] or [])
        for method in entry["methods"]:
            style = dict(
                color=colours[method],
                lw=2.2 if method == "pets" else 1.2,
                ls="--" if method in ("pgpe", "m_pgpe_lscde") else "-",
            )
            mean = np.array(entry["curve_mean"][method])
            se = np.array(entry["curve_se"][method])
            axes[0, j].plot(x, mean, label=LABELS[method], **style)
            axes[0, j].fill_between(x, mean - se, mean + se, color=colours[method], alpha=0.15)
            cpu = np.mean([t[task][method]["cpu"] for t in trials], axis=0)
            axes[1, j].plot(x, np.maximum(cpu, 1e-3), **style)
        axes[0, j].set_title(f"{task} ({summary['n_trials']} runs)", fontsize=10)
        axes[0, j].set_ylabel("real return of the episode (mean ± s.e.)")
        axes[1, j].set_yscale("log")
        axes[1, j].set_ylabel("cumulative CPU seconds (mean)")
        axes[1, j].set_xlabel("real steps")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    missing = summary.get("missing", {})
    if missing:
        fig.text(0.01, 0.005, "missing: " + ", ".join(sorted(missing)), fontsize=7)
    fig.suptitle("Kernel models and PETS on the same real budgets", fontsize=11)
    return [save_figure(fig, pathlib.Path(out_dir) / f"{NAME}.png")]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Meshcat recordings on the cart-pole: the best of our methods (its learning run of
    trial 0 replayed from the trial's seed, then one more episode recorded) and PETS' page
    if the outside line wrote one (``pets_results/cartpole_pets.html``)."""
    import shutil

    if "cartpole" not in summary["tasks"]:
        return []
    out = []
    best = summary["tasks"]["cartpole"]["best"]
    if best is not None:
        out.append(
            record_method(
                config,
                trials[0]["seed"],
                best,
                pathlib.Path(out_dir) / f"{NAME}_cartpole_{best}.html",
            )
        )
    pets_page = pathlib.Path(config.pets_results) / "cartpole_pets.html"
    if pets_page.is_file():
        target = pathlib.Path(out_dir) / f"{NAME}_cartpole_pets.html"
        shutil.copyfile(pets_page, target)
        out.append(target)
    return out


def record_method(config: Config, seed: int, method: str, path: pathlib.Path) -> pathlib.Path:
    """Replay ``method``'s cart-pole run of ``seed`` and record one more episode of it."""
    from threadpoolctl import threadpool_limits

    from statrl_drake.drake import record as record_html

    with threadpool_limits(1):
        task = make_task("cartpole", int(config.horizons["cartpole"]))
        learner = make_learner(
            method, config, task, method_seed(seed, TASKS.index("cartpole"), method)
        )
        _, real, last = learning_loop(task, learner, config, seed)
        learner.learn(real, last)
        policy, sampler = learner.act()
        params = None if sampler is None else sampler.eta
        return record_html(task.env, policy, path, seed=0, horizon=task.horizon, params=params)
