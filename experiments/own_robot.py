"""A robot of your own: the book's model-based recipe and planning on any scenario file.

Give it a scenario file (``systems/*.yaml``'s schema: :mod:`statrl_drake.drake.scenario`) for
any Drake model, and it runs, with no task-specific Python:

1. **A random real budget**: ``budget`` episodes with actions uniform on the action box, from
   the scenario's start states (§10.3: all real data is collected before any learning).
2. **A transition model** fitted to those transitions: LSCDE (§10.1) by default, or the GP,
   eps-KDE, or LSCDE after SCE dimension reduction (§11.2) (``model``).
3. **M-PGPE** (§10.2): PGPE-OB with the optimal baseline on artificial trajectories of the
   model, the linear policy ``a = h * theta^T phi(s)``, ``phi(s)`` the observation
   standardised by the budget's mean and standard deviation plus a constant, ``h`` the
   half-widths of the action box; tested on the real robot every ``test_every`` updates.
4. **CEM-MPC and MPPI-MPC** on the same model: receding-horizon planning, no policy. Round 0
   is the random policy; round ``k >= 1`` plans on the model fitted to the budget plus the
   planner's own episodes of the rounds before (``plan_episodes`` real episodes per round:
   the loop of PETS-style model-based RL).
5. **PGPE without a model** (IW-PGPE-OB, §9.3) beside them, given the same real budget in
   batches of ``pgpe_batch`` episodes.

Every real test uses the same start states for every method (one test seed per run). The
summary holds each method's real return ``curve_mean`` (over updates, real episodes or
rounds), the model's own estimate of M-PGPE's return beside it, the model's held-out
log-likelihood of the random policy's test transitions, and one-sided paired t-tests of
"the method beats random actions" and "the real return rises". The figure shows the three
panels; a Meshcat recording is made of each learned behaviour, and the M-PGPE policy, its
prior and the fitted model are saved (:mod:`statrl_drake.io`).

Discrete action sets: the methods here need continuous commands, so a scenario with
``actions.kind: discrete`` is run on the box spanning its action vectors
(:meth:`~statrl_drake.drake.scenario.Scenario.with_box_actions`, said in the summary).

Scenario requirements (checked when the env is built, each failure a
:class:`~statrl_drake.drake.scenario.ScenarioError` naming the field): a reward that can be
computed from the observation (a reward that reads a joint the observation lacks names the
entry to add), a finite action box, and a start-state box.

``statrl run own_robot --set scenario=PATH.yaml [--set model=gp] [--set budget=50]``;
``--quick`` finishes in well under a minute on a small task.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _planning, stats

NAME = "own_robot"
REPRODUCES = (
    "Beyond the book: ch. 10's M-PGPE and CEM/MPPI planning on a learned model, with PGPE "
    "beside them, on any scenario file (--set scenario=PATH.yaml)"
)
METHODS = ("m_pgpe", "cem", "mppi", "pgpe")
MODELS = ("lscde", "gp", "kde", "sce_lscde")
LABELS = {
    "m_pgpe": "M-PGPE",
    "cem": "CEM-MPC",
    "mppi": "MPPI-MPC",
    "pgpe": "PGPE (no model)",
    "random": "random actions",
}


@dataclass
class Config(_planning.PlannerFields):
    """Settings; the scenario's horizon is used where ``horizon`` is 0."""

    n_trials: int = 5
    """Runs, each with its own real budget, model, prior and test start states."""
    scenario: str = "cartpole"
    """A scenario file (a path), or the name of one in ``systems/``."""
    methods: tuple[str, ...] = METHODS
    """Any of ``m_pgpe``, ``cem``, ``mppi``, ``pgpe``."""
    model: str = "lscde"
    """Transition model: ``lscde``, ``gp``, ``kde`` (eps-KDE) or ``sce_lscde``."""
    budget: int = 20
    """Real random episodes the model is fitted to (and PGPE's whole real budget)."""
    horizon: int = 0
    """Episode length T in control steps; 0: the scenario's ``horizon``."""
    gamma: float = 0.95
    """Discount factor of every return (also inside the planners' horizon)."""
    lscde_centers: int = 200
    """LSCDE kernel centres (also SCE-LSCDE's). The cross-validated fit on 2,000 transitions
    took 3.8 s of CPU with 200 centres and 10.5 s with 500 (one BLAS thread, this 2-core
    machine), and each planner refits once a round."""
    gp_train: int = 300
    """GP training pairs kept (subsampled from the budget's transitions)."""
    n_iterations: int = 50
    """M-PGPE updates."""
    n_artificial: int = 500
    """M-PGPE's artificial trajectories per update, for the gradient and for the baseline."""
    learning_rate: float = 0.1
    """Normalised PGPE step length (M-PGPE and PGPE)."""
    prior_std: float = 1.0
    """The initial prior's standard deviation tau (eta starts at 0); the parameters are in
    units of the action box's half-widths per standardised observation."""
    test_every: int = 10
    """M-PGPE is tested on the real robot after every this many updates (and at the end)."""
    test_episodes: int = 20
    """Real test episodes per evaluation of a policy (and of the random policy)."""
    pgpe_batch: int = 2
    """PGPE's real episodes per update (``budget / pgpe_batch`` updates)."""
    plan_rounds: int = 2
    """Planner rounds after round 0 (the random policy)."""
    plan_episodes: int = 3
    """Real episodes a planner collects in each round, added to its model's data."""
    plan_test_episodes: int = 3
    """Real test episodes of a planner per round."""
    plan_horizon: int = 15
    """Planning horizon H (control steps)."""
    population: int = 100
    """Candidate action sequences per planner iteration."""
    plan_iterations: int = 2
    """Planner iterations per decision."""
    temperature: float = 1.0
    """MPPI: the temperature, in units of the return."""

    def __post_init__(self) -> None:
        bad = [m for m in self.methods if m not in METHODS]
        if bad or not self.methods:
            raise ValueError(f"methods must be a non-empty list of {METHODS}, got {self.methods}")
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")
        if not self.scenario:
            raise ValueError("scenario must name a scenario file")

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, budget=4, horizon=min(self.horizon, 30) or 30, lscde_centers=60,
            gp_train=60, n_iterations=4, n_artificial=20, test_every=2, test_episodes=2,
            pgpe_batch=2, plan_rounds=1, plan_episodes=1, plan_test_episodes=1, plan_horizon=4,
            population=12, plan_iterations=2,
        )  # fmt: skip


# ------------------------------------------------------------------- the task
def task_env(config: Config):
    """The Drake env of ``config.scenario`` (a discrete action set becomes its box) and
    whether it was converted."""
    from statrl_drake.drake import DrakeEnv, load_scenario

    scenario = load_scenario(config.scenario)
    converted = scenario.actions.kind == "discrete"
    env = DrakeEnv(scenario.with_box_actions() if converted else scenario)
    if not (np.all(np.isfinite(env.action_low)) and np.all(np.isfinite(env.action_high))):
        raise ValueError(f"{env.name}: the action box must be finite for random actions")
    return env, converted


def horizon_of(config: Config, env) -> int:
    return config.horizon or env.horizon


def make_model(config: Config, seed: int):
    """The unfitted transition model ``config.model``."""
    from statrl_drake.density import make_estimator

    if config.model == "lscde":
        return make_estimator("lscde", n_centers=config.lscde_centers, random_state=seed)
    if config.model == "gp":
        return make_estimator("gp", max_train_samples=config.gp_train, random_state=seed)
    if config.model == "kde":
        return make_estimator("eps_kde", random_state=seed)
    from statrl_drake.reduction import ReducedDensity, SCEReducer

    lscde = make_estimator("lscde", n_centers=config.lscde_centers, random_state=seed)
    return ReducedDensity(SCEReducer(random_state=seed), lscde)


def linear_policy(env, real):
    """``a = h * theta^T [standardised s; 1]``, standardised by the real budget's states."""
    from statrl_drake.features import ConstantFeature, FeatureConcat, LinearStateFeatures
    from statrl_drake.policies import DeterministicLinearPolicy

    states = real.states.reshape(-1, env.state_dim)
    scale = np.where(states.std(axis=0) > 1e-9, states.std(axis=0), 1.0)
    features = FeatureConcat(
        [LinearStateFeatures(env.state_dim, states.mean(axis=0), scale), ConstantFeature()]
    )
    half = 0.5 * (env.action_high - env.action_low)
    return DeterministicLinearPolicy(features, env.action_dim, action_scale=half)


def planner(kind: str, config: Config, env, gamma: float):
    from statrl_drake.planning import CEMPlanner, MPPIPlanner

    common = dict(horizon=config.plan_horizon, population=config.population,
                  iterations=config.plan_iterations, n_samples=1, gamma=gamma)  # fmt: skip
    if kind == "cem":
        elites = max(1, round(config.elite_fraction * config.population))
        return CEMPlanner(env.action_low, env.action_high, elites=elites,
                          init_std=config.init_std, **common)  # fmt: skip
    return MPPIPlanner(env.action_low, env.action_high, temperature=config.temperature,
                       noise_std=config.noise_std, **common)  # fmt: skip


class _Run:
    """One run's shared pieces, rebuilt from its seed: env, real budget, streams."""

    def __init__(self, config: Config, seed: int) -> None:
        from statrl_drake.model_based import UniformBoxPolicy
        from statrl_drake.policies import GaussianPrior

        self.config = config
        self.env, self.converted = task_env(config)
        self.horizon = horizon_of(config, self.env)
        streams = np.random.SeedSequence(seed).spawn(6)
        self.budget_rng, self.mpgpe_rng, self.pgpe_rng, self.plan_rng = (
            np.random.default_rng(s) for s in streams[:4]
        )
        self.model_seed = int(streams[4].generate_state(1)[0] >> 1)
        self.test_seed = int(streams[5].generate_state(1)[0])
        self.random = UniformBoxPolicy(self.env.action_low, self.env.action_high)
        self.real = self.env.rollout(self.random, config.budget, self.horizon, self.budget_rng)
        self.policy = linear_policy(self.env, self.real)
        self._budget_model = None
        b = self.policy.n_params
        self.prior = GaussianPrior(np.zeros(b), np.full(b, config.prior_std))

    def test(self, policy, n: int | None = None, **kw) -> tuple[float, object]:
        """Mean discounted real return over the run's test start states."""
        n = self.config.test_episodes if n is None else n
        episodes = self.env.rollout(
            policy, n, self.horizon, np.random.default_rng(self.test_seed), **kw
        )
        return float(np.mean(episodes.returns(self.config.gamma))), episodes

    def fitted_model(self, extra=()):
        """The model fitted to the real budget's transitions and those of ``extra`` batches."""
        from statrl_drake.model_based import collect_transitions

        if not extra and self._budget_model is not None:
            return self._budget_model  # the fit is deterministic: every user shares one
        pairs = [collect_transitions(batch) for batch in (self.real, *extra)]
        x, y = (np.concatenate(parts) for parts in zip(*pairs, strict=True))
        model = make_model(self.config, self.model_seed).fit(x, y)
        if not extra:
            self._budget_model = model
        return model


# ------------------------------------------------------------------ the trial
def run_m_pgpe(run: _Run) -> tuple[dict, object]:
    from statrl_drake.model_based import m_pgpe

    c = run.config
    result = m_pgpe(
        run.env, make_model(c, run.model_seed), run.policy, run.prior,
        budget_episodes=c.budget, real_episodes=run.real, n_iterations=c.n_iterations,
        n_artificial=c.n_artificial, n_baseline=c.n_artificial, horizon=run.horizon,
        gamma=c.gamma, learning_rate=c.learning_rate, rng=run.mpgpe_rng,
        test_episodes=c.test_episodes, test_every=c.test_every,
    )  # fmt: skip
    its = result.test_iterations.tolist()
    returns = result.search.returns
    sim = run.env.model_env(result.model)
    last = sim.rollout(run.policy, c.n_artificial, run.horizon, run.mpgpe_rng,
                       param_sampler=result.final_prior)  # fmt: skip
    model_curve = [float(returns[i]) if i < returns.size else float(
        np.mean(last.returns(c.gamma))) for i in its]  # fmt: skip
    out = {
        "x": its,
        "curve": result.test_returns.tolist(),
        "model_curve": model_curve,
        "final": result.search.final_params.tolist(),
    }
    return out, result


def run_pgpe(run: _Run) -> dict:
    """IW-PGPE-OB on the real robot with the budget in batches; the prior mean tested after
    each batch."""
    from statrl_drake.search import pgpe

    c = run.config
    n_updates = max(1, c.budget // c.pgpe_batch)
    prior = run.prior.copy()
    curve, x = [run.test(run.policy, param_sampler=run.prior.copy())[0]], [0]

    def after(step) -> None:
        curve.append(run.test(run.policy, param_sampler=step.current.copy())[0])
        x.append((step.iteration + 1) * c.pgpe_batch)

    result = pgpe(
        run.env, run.policy, prior, n_iterations=n_updates, n_episodes=c.pgpe_batch,
        horizon=run.horizon, gamma=c.gamma, learning_rate=c.learning_rate, rng=run.pgpe_rng,
        reuse="all", callback=after,
    )  # fmt: skip
    return {"x": x, "curve": curve, "final": result.final_params.tolist()}


def run_planner(run: _Run, kind: str, random_return: float) -> dict:
    """Round 0: random actions; round k: the planner on the model of the data so far."""
    from statrl_drake.planning import ModelEnvReturns, RecedingHorizonPolicy

    c = run.config
    curve, seconds, model_returns, extra = [random_return], [], [], []
    for _ in range(c.plan_rounds + 1):
        model = run.fitted_model(extra)
        mpc = RecedingHorizonPolicy(
            planner(kind, c, run.env, c.gamma), ModelEnvReturns(run.env.model_env(model))
        )
        score, _ = run.test(mpc, c.plan_test_episodes)
        curve.append(score)
        seconds.append(mpc.stats.seconds / max(mpc.stats.plans, 1))
        model_returns.append(float(np.mean(mpc.stats.expected_returns)))
        if len(curve) > c.plan_rounds + 1:
            break
        extra.append(run.env.rollout(mpc, c.plan_episodes, run.horizon, run.plan_rng))
    return {"x": list(range(len(curve))), "curve": curve, "seconds_per_decision": seconds,
            "model_plan_return": model_returns}  # fmt: skip


def heldout_loglik(model, episodes) -> float:
    from statrl_drake.model_based import collect_transitions

    x, y = collect_transitions(episodes)
    return float(np.mean(model.log_density(x, y)))


def run_trial(config: Config, seed: int, progress=None) -> dict:
    run = _Run(config, seed)
    steps, done = len(config.methods) + 1, 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, steps)

    random_return, random_test = run.test(run.random)
    out: dict = {"seed": int(seed), "horizon": run.horizon, "random": random_return,
                 "converted_to_box": run.converted}  # fmt: skip
    tick()
    model = None
    for method in config.methods:
        if method == "m_pgpe":
            out[method], result = run_m_pgpe(run)
            model = result.model
        elif method == "pgpe":
            out[method] = run_pgpe(run)
        else:
            out[method] = run_planner(run, method, random_return)
        tick()
    model = run.fitted_model() if model is None else model
    out["model_heldout_loglik"] = heldout_loglik(model, random_test)
    return out


# --------------------------------------------------------------- the summary
def claims(config: Config) -> list[tuple[str, str, str, str]]:
    """``(method, compare, text, kind)``: ``kind`` "final" compares the method's final real
    return with random actions; "rise" compares it with its own start."""
    out = []
    for m in config.methods:
        out.append((m, "random", f"{LABELS[m]} ends above random actions", "final"))
        if m in ("m_pgpe", "pgpe"):
            out.append((m, "start", f"{LABELS[m]}'s real return rises", "rise"))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    from statrl_drake.experiments import stats

    out: dict = {"methods": list(config.methods), "curve_x": {}, "curve_mean": {},
                 "curve_se": {}, "final_mean": {}, "final_se": {}}  # fmt: skip
    for m in config.methods:
        mean, se = stats.mean_se([t[m]["curve"] for t in trials])
        out["curve_x"][m] = trials[0][m]["x"]
        out["curve_mean"][m], out["curve_se"][m] = mean.tolist(), se.tolist()
        out["final_mean"][m], out["final_se"][m] = float(mean[-1]), float(se[-1])
    if "m_pgpe" in config.methods:
        mean, se = stats.mean_se([t["m_pgpe"]["model_curve"] for t in trials])
        out["model_curve_mean"], out["model_curve_se"] = mean.tolist(), se.tolist()
    for m in ("cem", "mppi"):
        if m in config.methods:
            out.setdefault("seconds_per_decision", {})[m] = float(
                np.mean([np.mean(t[m]["seconds_per_decision"]) for t in trials])
            )
    r = [t["random"] for t in trials]
    out["random_mean"], out["random_se"] = stats.mean_se(r)
    ll = [t["model_heldout_loglik"] for t in trials]
    out["model_heldout_loglik_mean"] = float(np.mean(ll))
    out["horizon"] = trials[0]["horizon"]
    out["actions_converted_to_box"] = bool(trials[0]["converted_to_box"])
    out["n_trials"] = len(trials)
    out["claims"] = []
    for m, other, text, kind in claims(config):
        final = [t[m]["curve"][-1] for t in trials]
        base = r if kind == "final" else [t[m]["curve"][0] for t in trials]
        out["claims"].append(stats.paired(final, base, text, m, other))
    return out


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    panels = [("m_pgpe", "M-PGPE update"), ("pgpe", "real episodes (PGPE)"),
              ("plan", "round (real data refits)")]  # fmt: skip
    panels = [p for p in panels if p[0] in config.methods or (
        p[0] == "plan" and {"cem", "mppi"} & set(config.methods))]  # fmt: skip
    fig, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.8), squeeze=False)
    for ax, (key, xlabel) in zip(axes[0], panels, strict=True):
        methods = [m for m in ("cem", "mppi") if m in config.methods] if key == "plan" else [key]
        for m in methods:
            x = summary["curve_x"][m]
            stats.errorbar(ax, x, summary["curve_mean"][m], summary["curve_se"][m],
                           label=f"{LABELS[m]}, real")  # fmt: skip
        if key == "m_pgpe":
            ax.errorbar(summary["curve_x"]["m_pgpe"], summary["model_curve_mean"],
                        yerr=summary["model_curve_se"], fmt=":", marker="s", ms=3, capsize=2,
                        label="M-PGPE, on the model")  # fmt: skip
        ax.axhline(summary["random_mean"], color="0.5", ls="--", lw=1, label=LABELS["random"])
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"discounted return (gamma {config.gamma:g})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    name = pathlib.Path(config.scenario).stem
    boxed = ", discrete actions as their box" if summary["actions_converted_to_box"] else ""
    fig.suptitle(
        f"{name}: {config.model.upper()} model from {config.budget} random episodes of "
        f"{summary['horizon']} steps{boxed}; {summary['n_trials']} run(s), mean ± s.e.",
        fontsize=9,
    )
    path = pathlib.Path(out_dir) / f"{NAME}.png"
    stats.save_figure(fig, path)
    return [path]


# --------------------------------------------------- recordings and saved files
def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Trial 0's learned behaviours as Meshcat recordings, and its M-PGPE policy, prior and
    model saved with :mod:`statrl_drake.io`."""
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """``NAME-<method>.html`` beside ``path`` for each method (the final prior's mean for the
    policies; the planners on the model of the random budget), plus ``NAME-policy.npz``,
    ``NAME-prior.npz`` and ``NAME-model.npz`` (M-PGPE's)."""
    import statrl_drake as srl
    from statrl_drake.drake import record as record_html
    from statrl_drake.planning import ModelEnvReturns, RecedingHorizonPolicy
    from statrl_drake.policies import GaussianPrior

    path = pathlib.Path(path)
    stem = path.with_suffix("")
    run = _Run(config, trial["seed"])
    model = run.fitted_model()
    written = []
    for m in config.methods:
        out = pathlib.Path(f"{stem}-{m}.html")
        if m in ("m_pgpe", "pgpe"):
            prior = GaussianPrior.from_params(np.asarray(trial[m]["final"]))
            policy = linear_policy(run.env, run.real)
            policy.params = prior.eta
            written.append(record_html(run.env, policy, out, seed=0, horizon=run.horizon))
            if m == "m_pgpe":
                for what, obj in (("policy", policy), ("prior", prior), ("model", model)):
                    target = pathlib.Path(f"{stem}-{what}.npz")
                    srl.save(obj, target)
                    written.append(target)
        else:
            mpc = RecedingHorizonPolicy(
                planner(m, config, run.env, config.gamma), ModelEnvReturns(run.env.model_env(model))
            )
            written.append(record_html(run.env, mpc, out, seed=0, horizon=run.horizon))
    return written
