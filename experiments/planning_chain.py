"""Planning on learned models vs learning a policy on them: the continuous chain walk.

§10.3.1's task (Gaussian and bimodal transitions) and budget: 20 random real trajectories of
10 steps (gamma 0.99), the data of Figures 10.4 and 10.5. Per run and variant, LSCDE and the
GP are fitted to that one budget; then

- **M-PGPE** (LSCDE, GP) learns the book's six-Gaussian policy on each model with the
  protocol of Figures 10.4/10.5 (100 PGPE-OB updates on 1,000 + 1,000 artificial
  trajectories), and **IW-PGPE** learns from 20 trajectories of its own (the best schedule
  of Figures 10.6/10.7): the policies the book compares;
- **receding-horizon planners** act on the real chain with no policy at all: at every
  step CEM or MPPI plans a ``plan_horizon``-step action sequence on the model (each
  candidate scored by its mean return over ``n_samples`` model trajectories), applies the
  first action and replans; on LSCDE, on the GP, and on the exact transition law (the
  oracle: what planning alone achieves, without model error).

Each method's number is the mean discounted return of fresh real test episodes (start
states uniform on [0, 10]); the planners' test episodes start from the same states.
Expected: on bimodal transitions the planners on LSCDE beat those on the GP, as M-PGPE
(LSCDE) beats M-PGPE (GP) in Figure 10.5.

Our choices (the book has no planner): planning horizon 3 (two moves cross the chain),
population 50, 3 iterations, 4 model samples per candidate, CEM elites 10%, MPPI
temperature 0.3 and noise 0.3 of the box's half-width, chosen on the exact model (on the
bimodal chain with 200 test episodes these beat horizon 5 and MPPI temperatures 0.1 and
1.0, noise 0.6). Planners are tested on ``plan_test_episodes`` (20) episodes per run, the
policies on the book's 100.

**Measured** (``statrl run planning_chain --trials 10``, the defaults otherwise; 10 runs,
65 min on one worker of this 2-core machine at load average ~28 from other jobs; mean
discounted real return ± s.e., one-sided paired t-tests in ``summary.json``):

=================  ==============  ==============
method             gaussian        bimodal
=================  ==============  ==============
M-PGPE (LSCDE)     8.75 ± 0.21     2.80 ± 0.23
M-PGPE (GP)        9.19 ± 0.01     2.63 ± 0.15
IW-PGPE            3.44 ± 0.43     2.13 ± 0.12
CEM-MPC (LSCDE)    8.79 ± 0.11     **4.77 ± 0.35**
MPPI-MPC (LSCDE)   9.00 ± 0.12     3.81 ± 0.23
CEM-MPC (GP)       9.39 ± 0.04     2.45 ± 0.11
MPPI-MPC (GP)      9.39 ± 0.03     2.25 ± 0.09
CEM-MPC (exact)    9.42 ± 0.03     6.85 ± 0.16
MPPI-MPC (exact)   9.39 ± 0.03     6.43 ± 0.20
=================  ==============  ==============

With bimodal transitions the planners on LSCDE beat those on the GP (CEM by 2.33 ± 0.39,
p = 1e-4; MPPI by 1.57 ± 0.25, p = 8e-5), as expected; M-PGPE (LSCDE) ends above M-PGPE
(GP) by only 0.18 ± 0.27 (not significant in these 10 runs). Planning on the learned model
beats learning a policy on it where the model is right about the noise: on the bimodal
chain with LSCDE (CEM +1.97 ± 0.38, p = 3e-4; MPPI +1.01 ± 0.27, p = 2e-3) -- the
six-Gaussian policy must pick one action per position for both signs of the step, a
planner re-decides at every state -- and, by a little, on the Gaussian chain with the GP
(+0.20 ± 0.05 and ± 0.03). It does not where the model is wrong (the GP on bimodal
transitions: -0.18 ± 0.24 and -0.38 ± 0.22) or where the policy class already suffices
(LSCDE on the Gaussian chain: +0.04 ± 0.20, +0.25 ± 0.17, not significant). The exact-model
line separates the two errors: on the bimodal chain planning alone reaches 6.85, so LSCDE's
error costs the planner about 2.1 and the GP's about 4.4. Planning time per decision of
one episode (20 episodes planned in one batch, at that load): 0.018 s on LSCDE, 0.13-0.15 s
on the GP, 0.001-0.002 s on the exact law; a learned linear policy acts in microseconds.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _planning

NAME = "planning_chain"
REPRODUCES = (
    "Beyond the book: CEM-/MPPI-MPC on LSCDE, GP and the exact model vs M-PGPE and IW-PGPE, "
    "continuous chain walk (§10.3.1)"
)
VARIANTS = ("gaussian", "bimodal")
POLICY_METHODS = ("m_pgpe_lscde", "m_pgpe_gp", "iw_pgpe")


@dataclass
class Config(_planning.ModelPlannerFields):
    """Settings (defaults: the budget and M-PGPE protocol of Figures 10.4/10.5)."""

    n_trials: int = 100
    """Runs (the book's 100 for Figures 10.4/10.5)."""
    variants: tuple[str, ...] = VARIANTS
    """Transition noise of the chain: ``"gaussian"`` (Figure 10.4), ``"bimodal"`` (10.5)."""
    budget: int = 20
    """Real random trajectories the models are fitted to."""
    horizon: int = 10
    """Episode length T."""
    gamma: float = 0.99
    """Discount factor (also inside the planning horizon)."""
    n_iterations: int = 100
    """M-PGPE and IW-PGPE updates."""
    n_artificial: int = 1000
    """M-PGPE's artificial trajectories per update, for the gradient and for the baseline."""
    learning_rate: float = 0.1
    """Normalised PGPE step length (as Figures 10.4/10.5)."""
    test_episodes: int = 100
    """Real test episodes of the learned policies (the book's 100)."""
    plan_test_episodes: int = 20
    """Real test episodes of each planner."""
    methods: tuple[str, ...] = POLICY_METHODS + (
        "cem_lscde", "mppi_lscde", "cem_gp", "mppi_gp", "cem_exact", "mppi_exact",
    )  # fmt: skip
    """Methods: the policy learners and ``<cem|mppi>_<lscde|gp|exact>``."""
    plan_horizon: int = 3
    """Planning horizon H."""
    population: int = 50
    """Candidate sequences per iteration."""
    plan_iterations: int = 3
    """Planner iterations per decision."""
    n_samples: int = 4
    """Model trajectories per candidate (K)."""

    def __post_init__(self) -> None:
        _planning.check_config(self, POLICY_METHODS)
        bad = [v for v in self.variants if v not in VARIANTS]
        if bad:
            raise ValueError(f"unknown variants {bad}; known: {VARIANTS}")

    @property
    def test_every(self) -> int:  # IW-PGPE's loop tests every this many updates
        return self.n_iterations

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, budget=5, n_iterations=2, n_artificial=20, test_episodes=5,
            plan_test_episodes=3, population=8, plan_iterations=2, n_samples=2,
        )  # fmt: skip


def _model(name: str, seed: int):
    from statrl_drake.density import make_estimator

    return make_estimator("lscde" if name == "lscde" else "gp", random_state=seed)


def run_variant(variant: str, config: Config, rng: np.random.Generator) -> dict:
    from statrl_drake.experiments import _chain10

    from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy
    from statrl_drake.model_based import ModelEnv, UniformBoxPolicy, m_pgpe
    from statrl_drake.policies import GaussianPrior

    env = ContinuousChainWalk(variant=variant)
    real = env.rollout(UniformBoxPolicy(env.action_low, env.action_high), config.budget,
                       config.horizon, np.random.default_rng(rng.integers(2**63)))  # fmt: skip
    plan_seed = int(rng.integers(2**63))  # every planner's test: the same start states
    models = {"exact": env.true_model()}
    out: dict = {}
    for name in ("lscde", "gp"):
        method_rng = np.random.default_rng(rng.integers(2**63))
        wanted = f"m_pgpe_{name}" in config.methods
        if not wanted and not any(f"{p}_{name}" in config.methods for p in _planning.PLANNERS):
            continue
        model = _model(name, int(method_rng.integers(2**31)))
        # M-PGPE fits the model to the budget; with 0 updates wanted it only fits.
        result = m_pgpe(
            env, model, six_gaussian_policy(np.zeros(6)), GaussianPrior(np.zeros(6), np.ones(6)),
            budget_episodes=config.budget, n_iterations=config.n_iterations if wanted else 1,
            n_artificial=config.n_artificial, n_baseline=config.n_artificial,
            horizon=config.horizon, gamma=config.gamma, learning_rate=config.learning_rate,
            rng=method_rng, test_episodes=config.test_episodes if wanted else 0,
            real_episodes=real, test_every=config.n_iterations,
        )  # fmt: skip
        models[name] = result.model
        if wanted:
            out[f"m_pgpe_{name}"] = {"return": float(result.test_returns[-1]),
                                     "start": float(result.test_returns[0])}  # fmt: skip
    if "iw_pgpe" in config.methods:
        curve = _chain10.iw_pgpe_schedule(
            env, six_gaussian_policy(np.zeros(6)), GaussianPrior(np.zeros(6), np.ones(6)),
            config, config.budget, _chain10.iterations(config),
            np.random.default_rng(rng.integers(2**63)), gradient="scores",
        )  # fmt: skip
        out["iw_pgpe"] = {"return": float(curve[-1]), "start": float(curve[0])}
    for method in config.methods:
        parts = _planning.split(method)
        if parts is None:
            continue
        planner = _planning.make_planner(parts[0], config, env.action_low, env.action_high)
        out[method] = _planning.plan_test(
            env, planner, _planning.open_loop(ModelEnv.like(env, models[parts[1]]), config),
            config.plan_test_episodes,
            config.horizon, config.gamma, np.random.default_rng(plan_seed),
        )  # fmt: skip
    return out


def run_trial(config: Config, seed: int, progress=None) -> dict:
    rng = np.random.default_rng(seed)
    out = {}
    for k, variant in enumerate(config.variants):
        out[variant] = run_variant(variant, config, np.random.default_rng(rng.integers(2**63)))
        if progress is not None:
            progress(k + 1, len(config.variants))
    return out


def claims(config: Config) -> list[tuple[str, str, str]]:
    out = []
    if "bimodal" in config.variants:
        for p in ("cem", "mppi", "m_pgpe"):
            a, b = f"bimodal/{p}_lscde", f"bimodal/{p}_gp"
            name = _planning.LABELS[f"{p}_lscde"].split(" (")[0]
            out.append((a, b, f"bimodal: {name} on LSCDE ends above {name} on the GP"))
    for v in config.variants:
        for model in ("lscde", "gp"):
            for p in ("cem", "mppi"):
                text = f"{v}: {p.upper()}-MPC on {model.upper()} beats M-PGPE on it"
                out.append((f"{v}/{p}_{model}", f"{v}/m_pgpe_{model}", text))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    rows = {f"{v}/{m}": [t[v][m] for t in trials] for v in config.variants for m in config.methods}
    return _planning.summarize(rows, claims(config))


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    groups = {f"{v} transitions": [f"{v}/{m}" for m in config.methods] for v in config.variants}
    title = (f"Continuous chain walk, budget {config.budget} random trajectories "
             f"({len(trials)} runs)")  # fmt: skip
    return _planning.plot(summary, groups, title, pathlib.Path(out_dir) / f"{NAME}.png")
