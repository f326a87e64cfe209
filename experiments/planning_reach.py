"""Planning on learned models vs learning a policy on them: the noisy 2-joint CB-i reach.

§10.3.2.2's task and budget (Figure 10.9): the 2-joint reach with bimodal actuator noise,
``T = 100`` decisions of 0.05 s, gamma 0.9, and 50 random real trajectories collected
before any learning (5,000 transitions), each target within ``target_window`` degrees of
the current angle. LSCDE (500 centres) and the GP (150 training pairs) are fitted to that
one budget; then

- **M-PGPE** (LSCDE, GP) learns the book's linear policy on each model with Figure 10.9's
  protocol (100 PGPE-OB updates on 1,000 + 1,000 artificial trajectories);
- **receding-horizon planners**, CEM and MPPI, act on the real Drake robot with no
  policy: at every decision they plan ``plan_horizon`` targets ahead on the model, apply
  the first and replan; on LSCDE, on the GP, and on the exact model, the robot's own Drake
  plant with its actuator noise (:class:`~statrl_drake.planning.DrakeStepModel`, the
  oracle, with a smaller population because one simulated step costs ~0.4 ms);
- **random targets** uniform on the action box, for scale.

Each method's number is the mean discounted return of real test episodes from the task's
start state; the planners also report their planning seconds per decision (the control
period is 0.05 s) and the model's own estimate of their plans' returns. M-PGPE's initial
prior is fig10_9's (``eta ~ N(0, I)``, ``tau = 1``), drawn per run.

Defaults: ``target_window = 60`` degrees, the window of the README's main job (the
book's 5 degrees leaves the model blind where M-PGPE's policies go; see
:mod:`statrl_drake.experiments.fig10_9`). Planner settings are ours: horizon 10 (0.5 s,
the reach time of the book's learned policies), population 200, 3 iterations, one model
sample per candidate, CEM elites 10%, MPPI temperature 0.1 and noise 0.3 of the box's
half-width (not tuned); the oracle's population 30 with 2 iterations.

**Measured** (``statrl run planning_reach --trials 2 --workers 2 --set
'methods=["m_pgpe_lscde","random","cem_lscde","mppi_lscde","cem_exact"]'``: 2 runs, 33 min
with 2 workers on this 2-core machine at load average ~28 from other jobs; the GP methods
were left out for time; mean discounted real return ± s.e. over the 2 runs, 3 test
episodes per planner and run, 50 for M-PGPE):

- CEM-MPC (LSCDE) **4.64 ± 0.04** (runs 4.60, 4.67); CEM-MPC on the exact plant 4.57 ±
  0.25 (4.32, 4.82); MPPI-MPC (LSCDE) 1.89 ± 0.01; random targets 0.77 ± 0.10;
- M-PGPE (LSCDE) on the same budgets -0.23 ± 1.12 (runs -1.35 and +0.89, from -1.24 and
  -1.04 at the start); over fig10_9's 10 runs with the same window and protocol (README)
  M-PGPE ends at +0.04 ± 0.20 with LSCDE and +0.08 ± 0.07 with the GP.
- the GP planners, run afterwards on the same two seeds (``--set
  'methods=["random","cem_gp","mppi_gp"]'``; the same budgets and test episodes, random
  targets reproduced to the last digit): CEM-MPC (GP) **7.12 ± 0.27** (6.85, 7.39),
  MPPI-MPC (GP) 5.91 ± 0.37, at 0.56 and 0.46 s per decision.

Planning on the learned model beats learning the linear policy on it, by far: CEM on
LSCDE by about 4.9 (2 runs: p = 0.07, one-sided paired t), CEM on the GP ends about 7 above
the 10-run M-PGPE (GP) figure. Unlike on the chain, the GP is the better model to plan on
here (CEM 7.12 vs 4.64 on the same budgets and test episodes): the reach needs the
arm's mean response to a target, which the GP gives smoothly, while the bimodal actuator
noise (a 5-degree shift) matters little to it; we have not measured why LSCDE's plans fall
short (its one-sample scores are noisier, our guess). The "exact" line is not an upper
bound on this task: the oracle's population of 30 x 2 iterations (one simulated step
costs ~0.4 ms in Python) plans worse than 200 x 3 on a model, and CEM on the exact plant
(4.57) is no better than on LSCDE. MPPI at our untuned temperature falls short of CEM on
both models. Planning seconds per decision at that load (wall): 0.24 s for CEM
and 0.27-0.28 s for MPPI on LSCDE (population 200 x 3 iterations), 1.2 s on the exact
plant (30 x 2); above the 0.05 s control period here, the planner is not real time on a
loaded machine (``bench_planning``: 53 ms of CPU per decision at population 500). The
recording (``planning_reach.html``) shows the hand brought to the target and held there.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _planning

NAME = "planning_reach"
REPRODUCES = (
    "Beyond the book: CEM-/MPPI-MPC on LSCDE, GP and the exact Drake plant vs M-PGPE, "
    "noisy 2-joint CB-i reach (§10.3.2.2, Figure 10.9's budget)"
)
TASK = "humanoid_2dof_noisy"
OTHER_METHODS = ("m_pgpe_lscde", "m_pgpe_gp", "random")


@dataclass
class Config(_planning.ModelPlannerFields):
    """Settings (defaults: Figure 10.9's budget and M-PGPE protocol, the 60-degree window)."""

    n_trials: int = 10
    """Runs (Figure 10.9: 10)."""
    budget: int = 50
    """Real random trajectories the models are fitted to."""
    horizon: int = 100
    """Episode length T (decisions of 0.05 s)."""
    gamma: float = 0.9
    """Discount factor (also inside the planning horizon)."""
    target_window: float = 60.0
    """Half-width [deg] of the random budget's targets around the current angle."""
    start_speed: float = 0.0
    """Half-width [rad/s] of the random budget's start velocities (0: at rest)."""
    lscde_centers: int = 500
    """LSCDE kernel centres (as fig10_9)."""
    gp_train: int = 150
    """GP training pairs kept (as fig10_9)."""
    n_iterations: int = 100
    """M-PGPE updates."""
    n_artificial: int = 1000
    """M-PGPE's artificial trajectories per update, for the gradient and for the baseline."""
    learning_rate: float = 0.1
    """Normalised PGPE step length (as fig10_9)."""
    test_episodes: int = 50
    """Real test episodes of M-PGPE's final policy (fig10_9's 50)."""
    plan_test_episodes: int = 3
    """Real test episodes of each planner and of the random targets."""
    methods: tuple[str, ...] = OTHER_METHODS + (
        "cem_lscde", "mppi_lscde", "cem_gp", "mppi_gp", "cem_exact",
    )  # fmt: skip
    """Methods: ``m_pgpe_lscde``, ``m_pgpe_gp``, ``random`` and ``<cem|mppi>_<lscde|gp|exact>``."""
    plan_horizon: int = 10
    """Planning horizon H (decisions)."""
    population: int = 200
    """Candidate sequences per iteration on the learned models."""
    plan_iterations: int = 3
    """Planner iterations per decision on the learned models."""
    oracle_population: int = 30
    """Candidates per iteration on the exact Drake plant."""
    oracle_iterations: int = 2
    """Planner iterations per decision on the exact Drake plant."""
    n_samples: int = 1
    """Model trajectories per candidate (K)."""
    temperature: float = 0.1
    """MPPI: the temperature, in units of the return."""

    def __post_init__(self) -> None:
        _planning.check_config(self, OTHER_METHODS)

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, budget=4, horizon=8, n_iterations=2, n_artificial=10,
            lscde_centers=30, gp_train=40, test_episodes=2, plan_test_episodes=1,
            plan_horizon=3, population=8, plan_iterations=2, oracle_population=4,
            oracle_iterations=1,
        )  # fmt: skip


def random_budget(env, config: Config, rng):
    """``config.budget`` random trajectories of the run's window and start speeds
    (:func:`statrl_drake.experiments._humanoid10.collect_random`)."""
    from statrl_drake.experiments import _humanoid10

    return _humanoid10.collect_random(env, config.budget, config.horizon, rng,
                                      target_window=config.target_window,
                                      start_speed=config.start_speed)  # fmt: skip


def budget_and_models(config: Config, seed: int, names=("lscde", "gp")):
    """The run's real budget, initial prior and fitted models (rebuilt from its seed by
    :func:`record`). Returns ``(env, prior, real, models, rng)``; ``rng`` continues the
    run's stream. Models without an M-PGPE method are fitted by :func:`run_trial` (or
    :func:`record`), the others through M-PGPE, which fits a clone (``models[name]`` is
    then the unfitted model, replaced by ``result.model``)."""
    from statrl_drake.experiments import _humanoid10

    rng = np.random.default_rng(seed)
    env = _humanoid10.task_env(TASK)
    prior = _humanoid10.initial_prior(env, rng)
    real = random_budget(env, config, np.random.default_rng(rng.integers(2**63)))
    models = {}
    for name in ("lscde", "gp"):
        model_seed = int(rng.integers(2**31))  # drawn for both, so streams do not shift
        if name in names:
            models[name] = _humanoid10.make_model(
                f"m_pgpe_{name}",
                model_seed,
                lscde_centers=config.lscde_centers,
                gp_train=config.gp_train,
            )
    return env, prior, real, models, rng


def _fit(model, real):
    from statrl_drake.model_based import collect_transitions

    return model.fit(*collect_transitions(real))


def planner_on(parts: tuple[str, str], config: Config, env, models: dict):
    """The planner ``parts = (kind, model)`` and the ModelEnv it plans on: a fitted
    ``models[model]``, or the robot's own plant (``"exact"``, the oracle's budget)."""
    from statrl_drake.planning import DrakeStepModel

    kind, name = parts
    low, high = env.action_low, env.action_high
    if name == "exact":
        planner = _planning.make_planner(
            kind, config, low, high, config.oracle_population, config.oracle_iterations
        )
        model_env = env.model_env(DrakeStepModel(env))
    else:
        planner = _planning.make_planner(kind, config, low, high)
        model_env = env.model_env(models[name])
    return planner, _planning.open_loop(model_env, config, env.control_period)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    from statrl_drake.model_based import UniformBoxPolicy, m_pgpe

    wanted = [n for n in ("lscde", "gp")
              if any(m.endswith(f"_{n}") for m in config.methods)]  # fmt: skip
    env, prior, real, models, rng = budget_and_models(config, seed, wanted)
    test_seed = int(rng.integers(2**63))  # the same test episodes for every planner
    steps = len(config.methods)
    out: dict = {}
    for name in wanted:
        method = f"m_pgpe_{name}"
        if method not in config.methods:
            _fit(models[name], real)
            continue
        result = m_pgpe(
            env, models[name], env.linear_policy(), prior, budget_episodes=config.budget,
            n_iterations=config.n_iterations, n_artificial=config.n_artificial,
            n_baseline=config.n_artificial, horizon=config.horizon, gamma=config.gamma,
            learning_rate=config.learning_rate, rng=np.random.default_rng(rng.integers(2**63)),
            test_episodes=config.test_episodes, real_episodes=real, model_env=env.model_env,
            test_every=config.n_iterations,
        )  # fmt: skip
        models[name] = result.model  # the fitted clone, for the planners below
        out[method] = {
            "return": float(result.test_returns[-1]),
            "start": float(result.test_returns[0]),
            "model_return": float(result.search.returns[-1]),
            "final": result.search.final_params.tolist(),
        }
        if progress is not None:
            progress(len(out), steps)
    if "random" in config.methods:
        episodes = env.rollout(UniformBoxPolicy(env.action_low, env.action_high),
                               config.plan_test_episodes, config.horizon,
                               np.random.default_rng(test_seed))  # fmt: skip
        out["random"] = {"return": float(np.mean(episodes.returns(config.gamma)))}
    for method in config.methods:
        parts = _planning.split(method)
        if parts is None:
            continue
        planner, model_env = planner_on(parts, config, env, models)
        out[method] = _planning.plan_test(
            env, planner, model_env, config.plan_test_episodes, config.horizon, config.gamma,
            np.random.default_rng(test_seed),
        )  # fmt: skip
        if progress is not None:
            progress(len(out), steps)
    out["seed"] = int(seed)
    return out


def claims(config: Config) -> list[tuple[str, str, str]]:
    out = [("cem_exact", "random", "CEM-MPC on the exact plant beats random targets")]
    for model in ("lscde", "gp"):
        for p in ("cem", "mppi"):
            text = f"{p.upper()}-MPC on {model.upper()} beats M-PGPE on it"
            out.append((f"{p}_{model}", f"m_pgpe_{model}", text))
    for p in ("cem", "mppi", "m_pgpe"):
        out.append((f"{p}_lscde", f"{p}_gp", f"{p.upper()} on LSCDE ends above {p.upper()} on GP"))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    rows = {m: [t[m] for t in trials] for m in config.methods}
    return _planning.summarize(rows, claims(config))


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = (f"CB-i 2 joints, bimodal noise, {len(trials)} runs\nbudget {config.budget} "
             f"random trajectories, targets ±{config.target_window:g}°")  # fmt: skip
    groups = {"real return": list(config.methods)}
    return _planning.plot(summary, groups, title, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of the receding-horizon reach of the first planner on a learned model
    in ``config.methods`` (the exact model if there is none), the model refitted to the
    trial's budget from its seed."""
    from statrl_drake.drake import record as record_html
    from statrl_drake.planning import RecedingHorizonPolicy

    planners = [_planning.split(m) for m in config.methods if _planning.split(m) is not None]
    if not planners:
        return []
    learned = [p for p in planners if p[1] != "exact"]
    kind, name = (learned or planners)[0]
    env, _, real, models, _ = budget_and_models(config, trial["seed"], [name])
    if name != "exact":
        _fit(models[name], real)
    planner, model_env = planner_on((kind, name), config, env, models)
    policy = RecedingHorizonPolicy(planner, model_env)
    return [record_html(env, policy, pathlib.Path(path), seed=0, horizon=config.horizon)]
