"""Shared parts of the chapter-4 experiments: AIW + IWCV on the chain walk, SRPI curves.

Two protocols:

**AIW illustration** (§4.2.4, §4.3.2; Figures 4.2 and 4.3). The 10-state chain walk of
Fig. 4.1 (success 0.9, reward on arriving at either end, gamma 0.9, uniform start), six
basis functions (Gaussian kernels, sigma 10, centred on states 1, 5 and 10, copied over the
two actions). Each trial draws a sampling policy and a current policy at random; for each
``N`` it collects ``N`` episodes of ``T = 10`` steps with the sampling policy, fits
``theta-hat_AIW`` (Bellman residual) for every ``nu`` in the grid on all of them and records
its true generalisation error G (eq. 4.1, exact from the MDP, where the book used test
episodes), and the 5-fold IWCV estimate of every ``nu``; AIW+IWCV is the fit at IWCV's
choice. "Random" policies are not specified further in the book or in Hachiya et al.
(2009); we draw ``pi(L | s)`` uniformly on ``[0, 1]`` independently in every state, for both
policies (they differ with probability one).

**SRPI curves** (§4.4.2, §4.5; Figures 4.4, 4.5, 4.7, 4.11). Each trial runs three learners
from the same random initial policy and the same collection seed: SRPI (``nu`` by 5-fold
IWCV over the book's grid every round) and the two fixed flattenings ``nu = 0`` (all samples
pooled without weights) and ``nu = 1`` (per-decision weights), Gibbs improvement with the
book's temperature (``tau = 2L`` on the chain walk, ``tau = L`` on the pendulum and mountain
car). The random initial policy, which the book does not specify, is a Gibbs policy
(``tau = 1``) over the task's features with weights drawn from ``N(0, 1)``.
Performance is the expected discounted return of the policy learned after each round
(``gamma``-discounted over the training horizon ``T``): on the chain walk exactly, from the
MDP (the book used test episodes); on the Drake tasks the mean over fresh test episodes that
are never used for learning. The first point, at 0 episodes, is the initial policy.
On the chain walk each trial draws the three kernel centres at random from the states (as
§4.4.2 says), kernel width sigma 10 as in §4.2.4.

The temperature. The book's schedules raise ``tau`` every round, so the Gibbs policies grow
more random as learning goes on, and no learner can show the rising curves of the book's
figures. Measured with the book's schedule (``temperature="book"``, the default): on the
chain walk (30 runs, N = 5) the expected return falls from 1.98 (the random initial
policies) to 1.36 for all three learners (uniform actions: 1.30); on the Drake pendulum and
mountain car (2 runs each) the test return peaks after round 1 and falls back.
``temperature="inverse"`` (``tau = 1 / (2L)`` on the chain walk, ``1 / L`` on the Drake tasks)
makes the policies greedier every round instead, and there the learners do learn (chain
walk, 30 runs, N = 5: 1.98 -> 3.79 for nu = 0, 4.38 for nu = 1, 4.08 for SRPI).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import pathlib
import warnings
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.stats import mean_se, save_figure

from statrl_drake.value import NU_GRID, IllConditionedWarning

METHODS = ("nu0", "nu1", "srpi")
METHOD_NU = {"nu0": 0.0, "nu1": 1.0, "srpi": "iwcv"}
LABELS = {"nu0": "nu = 0 (NIW)", "nu1": "nu = 1 (PIW)", "srpi": "SRPI (nu by IWCV)"}
G_METHODS = ("niw", "piw", "aiw_iwcv")
G_LABELS = {"niw": "NIW (nu = 0)", "piw": "PIW (nu = 1)", "aiw_iwcv": "AIW + IWCV"}


def _nu_key(nu: float) -> str:
    return f"{nu:.1f}" if round(nu, 1) == nu else repr(float(nu))


# ---------------------------------------------------------------- AIW illustration
@dataclass
class IllustrationConfig:
    """Settings of Figures 4.2 and 4.3 (defaults: the book's protocol)."""

    n_trials: int = 50
    """Random pairs of sampling and current policy (the book: 50)."""
    n_episodes: tuple[int, ...] = (10, 30, 50)
    """Training set sizes N."""
    horizon: int = 10
    """Steps per episode T."""
    nus: tuple[float, ...] = NU_GRID
    """Flattening parameters compared (and IWCV's candidates)."""
    n_folds: int = 5
    """Folds of IWCV."""
    sigma: float = 10.0
    """Kernel width."""
    centers: tuple[float, ...] = (1.0, 5.0, 10.0)
    """Kernel centres (states)."""

    def quick(self) -> IllustrationConfig:
        return dataclasses.replace(self, n_trials=2, n_episodes=(10,), nus=(0.0, 0.5, 1.0))


def _random_table(rng: np.random.Generator, n_states: int) -> np.ndarray:
    p_left = rng.uniform(size=n_states)
    return np.column_stack([p_left, 1.0 - p_left])


def illustration_trial(config: IllustrationConfig, seed: int) -> dict:
    """G and IWCV of AIW for every ``nu`` and ``N``, one random pair of policies."""
    from statrl_drake.envs import chain_walk_ch4
    from statrl_drake.features import GaussianKernel, StateActionCopy
    from statrl_drake.policies import TabularPolicy
    from statrl_drake.value import ReuseStore, generalization_error

    rng = np.random.default_rng(seed)
    mdp = chain_walk_ch4()
    features = StateActionCopy(GaussianKernel(np.array(config.centers), config.sigma), 2)
    sampling = TabularPolicy(_random_table(rng, mdp.n_states))
    current = TabularPolicy(_random_table(rng, mdp.n_states))
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        for n in config.n_episodes:
            store = ReuseStore(features)
            store.add(mdp.rollout(sampling, n, config.horizon, rng))
            cv = store.iwcv(current, mdp.gamma, config.nus, config.n_folds, rng)
            g = [
                generalization_error(mdp, features, current, th, config.horizon) for th in cv.thetas
            ]
            best = list(cv.nus).index(cv.best_nu)
            out[str(n)] = {
                "G": g,
                "G_iwcv": cv.scores.tolist(),
                "nu_iwcv": cv.best_nu,
                "G_aiw_iwcv": g[best],
            }
    return out


def _per_nu(config, trials, n, key):
    values = np.array([t[str(n)][key] for t in trials])
    mean, se = mean_se(values)
    return values, mean, se


def summarize_illustration(config: IllustrationConfig, trials: list[dict]) -> dict:
    """``G`` / ``G_iwcv`` keyed by N then nu; ``G_methods`` keyed by N then NIW/PIW/AIW+IWCV."""
    from scipy import stats as scipy_stats

    nus = [_nu_key(v) for v in config.nus]
    out: dict = {"n_episodes": list(config.n_episodes), "nus": nus}
    for key in ("G", "G_se", "G_iwcv", "G_iwcv_se", "G_methods", "G_methods_se", "nu_iwcv"):
        out[key] = {}
    out["iwcv_trend"] = {}
    for n in config.n_episodes:
        _, g, g_se = _per_nu(config, trials, n, "G")
        _, cv, cv_se = _per_nu(config, trials, n, "G_iwcv")
        out["G"][str(n)] = dict(zip(nus, g.tolist(), strict=True))
        out["G_se"][str(n)] = dict(zip(nus, g_se.tolist(), strict=True))
        out["G_iwcv"][str(n)] = dict(zip(nus, cv.tolist(), strict=True))
        out["G_iwcv_se"][str(n)] = dict(zip(nus, cv_se.tolist(), strict=True))
        per = _method_values(config, trials, n)
        out["G_methods"][str(n)] = {m: float(np.mean(v)) for m, v in per.items()}
        out["G_methods_se"][str(n)] = {m: mean_se(v)[1] for m, v in per.items()}
        out["nu_iwcv"][str(n)] = float(np.mean([t[str(n)]["nu_iwcv"] for t in trials]))
        if len(nus) > 2:
            rho, p = scipy_stats.spearmanr(g, cv)
            out["iwcv_trend"][str(n)] = {"spearman_rho": float(rho), "p_value": float(p)}
    return out


def _method_values(config, trials, n) -> dict:
    g = np.array([t[str(n)]["G"] for t in trials])
    nus = list(config.nus)
    per = {"aiw_iwcv": [t[str(n)]["G_aiw_iwcv"] for t in trials]}
    if 0.0 in nus:
        per["niw"] = g[:, nus.index(0.0)].tolist()
    if 1.0 in nus:
        per["piw"] = g[:, nus.index(1.0)].tolist()
    return {m: per[m] for m in G_METHODS if m in per}


def g_at(config, trials, n, nu) -> list[float] | None:
    """Per-trial G of AIW at ``nu`` for ``N = n`` (``None`` if not run)."""
    if n not in config.n_episodes or nu not in config.nus:
        return None
    index = list(config.nus).index(nu)
    return [t[str(n)]["G"][index] for t in trials]


def lower_g(config, trials, n, nu_hi, nu_lo, claim) -> dict | None:
    """The claim "G at ``nu_lo`` is below G at ``nu_hi``" for ``N = n`` (paired test)."""
    hi, lo = g_at(config, trials, n, nu_hi), g_at(config, trials, n, nu_lo)
    if hi is None or lo is None:
        return None
    return stats.paired(hi, lo, claim, f"G(nu={nu_hi})", f"G(nu={nu_lo})")


def trend_claim(summary: dict, n) -> dict | None:
    trend = summary["iwcv_trend"].get(str(n))
    if trend is None:
        return None
    rho, p = trend["spearman_rho"], trend["p_value"]
    one_sided = p / 2 if rho > 0 else 1 - p / 2
    verdict = (
        "supported"
        if one_sided < stats.ALPHA
        else ("contradicted" if rho < 0 and p / 2 < stats.ALPHA else "not significant")
    )
    return {
        "claim": f"N={n}: mean IWCV follows mean G over nu (Spearman rho > 0)",
        "spearman_rho": rho,
        "p_value": one_sided,
        "alpha": stats.ALPHA,
        "verdict": verdict,
    }


# ---------------------------------------------------------------- SRPI learners
def run_learners(
    features,
    gamma,
    make_collect,
    evaluate,
    n_iterations,
    tau,
    initial_theta,
    methods,
    nus,
    n_folds,
    seed,
    progress=None,
) -> dict:
    """The three learners from one initial policy; ``make_collect()`` gives each a collector
    with the same random stream, ``evaluate(policy)`` the performance of a policy.

    ``progress(done, total)`` (optional) is told of every collection round and every
    evaluation: ``total = len(methods) * (2 * n_iterations + 1)``."""
    from statrl_drake.policies import GibbsPolicy
    from statrl_drake.value import srpi

    total = len(methods) * (2 * n_iterations + 1)
    steps = itertools.count(1)

    def tick() -> None:
        if progress is not None:
            progress(next(steps), total)

    def counted(collect):
        def collect_and_tick(policy, iteration):
            batch = collect(policy, iteration)
            tick()
            return batch

        return collect_and_tick

    def score(policy) -> float:
        value = evaluate(policy)
        tick()
        return value

    out = {}
    for method in methods:
        initial = GibbsPolicy(features, initial_theta, tau=1.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            result = srpi(
                features,
                gamma,
                counted(make_collect()),
                n_iterations,
                nu=METHOD_NU[method],
                nus=nus,
                n_folds=n_folds,
                rule="gibbs",
                tau=tau,
                initial_policy=initial,
                rng=np.random.default_rng([seed, 1]),
            )
        out[method] = {
            "returns": [score(initial)] + [score(p) for p in result.policies],
            "nus": result.nus,
            "theta": result.theta.tolist(),
            "tau": result.policy.tau,
        }
    return out


def summarize_curves(methods, trials: list[dict], n_per_round: int) -> dict:
    """``returns``/``returns_se`` method -> per round, ``nu_mean``, ``total_episodes``."""
    out: dict = {"methods": list(methods), "returns": {}, "returns_se": {}, "final": {}}
    for m in methods:
        mean, se = mean_se([t[m]["returns"] for t in trials])
        out["returns"][m], out["returns_se"][m] = mean.tolist(), se.tolist()
        out["final"][m] = float(mean[-1])
    n_points = len(out["returns"][methods[0]])
    out["total_episodes"] = [n_per_round * i for i in range(n_points)]
    if "srpi" in methods:
        nu_mean, nu_se = mean_se([t["srpi"]["nus"] for t in trials])
        out["nu_mean"], out["nu_se"] = nu_mean.tolist(), nu_se.tolist()
    return out


def curve_claims(methods, trials, label: str, improving: bool = True) -> list[dict]:
    """SRPI's final and mean-over-rounds returns against each fixed ``nu``; and whether each
    learner still improves after the middle round."""
    claims = []
    if "srpi" not in methods:
        return claims
    final = {m: [t[m]["returns"][-1] for t in trials] for m in methods}
    area = {m: [float(np.mean(t[m]["returns"][1:])) for t in trials] for m in methods}
    for other in ("nu0", "nu1"):
        if other in methods:
            claims.append(
                stats.paired(
                    final["srpi"],
                    final[other],
                    f"{label}: SRPI's final return above {LABELS[other]}'s",
                    "srpi",
                    other,
                )
            )
            claims.append(
                stats.paired(
                    area["srpi"],
                    area[other],
                    f"{label}: SRPI's mean return over the rounds above "
                    f"{LABELS[other]}'s (learns faster)",
                    "srpi",
                    other,
                )
            )
    if improving:
        for m in methods:
            curves = [t[m]["returns"] for t in trials]
            mid = len(curves[0]) // 2
            claims.append(
                stats.paired(
                    [c[-1] for c in curves],
                    [c[mid] for c in curves],
                    f"{label}: {LABELS[m]} improves after the middle round",
                    f"{m} final",
                    f"{m} middle",
                )
            )
    return claims


# ---------------------------------------------------------------- chain-walk SRPI
@dataclass
class ChainSRPIConfig:
    """Settings of Figures 4.4 and 4.5 (defaults: the book's protocol)."""

    n_trials: int = 30
    """Independent runs (the book: 30)."""
    n_per_round: tuple[int, ...] = (5, 10)
    """Episodes collected per round N (the book's two panels)."""
    n_iterations: int = 10
    """Policy-iteration rounds L (not stated in the book; our choice)."""
    horizon: int = 10
    """Steps per episode T."""
    n_kernels: int = 3
    """Gaussian kernels, centres drawn at random from the states in each trial."""
    sigma: float = 10.0
    """Kernel width (that of §4.2.4)."""
    tau_per_round: float = 2.0
    """Gibbs temperature ``tau = tau_per_round * L`` (the book: 2L), or its inverse."""
    temperature: str = "book"
    """``"book"``: tau = 2L as printed, the policy grows more random every round;
    ``"inverse"``: tau = 1 / (2L), greedier every round."""
    nus: tuple[float, ...] = NU_GRID
    """IWCV's candidates."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = METHODS
    """Learners: ``nu0``, ``nu1``, ``srpi``."""

    def quick(self) -> ChainSRPIConfig:
        return dataclasses.replace(self, n_trials=2, n_iterations=3, nus=(0.0, 0.5, 1.0))


def chain_temperature(config: ChainSRPIConfig):
    c = config.tau_per_round
    if config.temperature == "book":
        return lambda it: c * it
    if config.temperature == "inverse":
        return lambda it: 1.0 / (c * it)
    raise ValueError(f"temperature must be 'book' or 'inverse', got {config.temperature!r}")


def chain_srpi_trial(config: ChainSRPIConfig, seed: int) -> dict:
    from statrl_drake.envs import chain_walk_ch4
    from statrl_drake.features import GaussianKernel, StateActionCopy

    mdp = chain_walk_ch4()
    out = {}
    for k, n in enumerate(config.n_per_round):
        rng = np.random.default_rng([seed, k])
        centers = np.sort(rng.choice(mdp.n_states, config.n_kernels, replace=False) + 1.0)
        features = StateActionCopy(GaussianKernel(centers, config.sigma), 2)
        initial_theta = rng.normal(size=features.n_features)
        collect_seed = int(rng.integers(2**63))

        def make_collect(n=n, collect_seed=collect_seed):
            collect_rng = np.random.default_rng(collect_seed)
            return lambda policy, it: mdp.rollout(policy, n, config.horizon, collect_rng)

        out[str(n)] = run_learners(
            features,
            mdp.gamma,
            make_collect,
            lambda p: mdp.expected_return(p, horizon=config.horizon),
            config.n_iterations,
            chain_temperature(config),
            initial_theta,
            config.methods,
            config.nus,
            config.n_folds,
            seed,
        )
        out[str(n)]["centers"] = centers.tolist()
    return out


def summarize_chain(config: ChainSRPIConfig, trials: list[dict]) -> dict:
    """Keyed by N: ``returns[N][method]``, ``returns_se``, ``nu_mean[N]``, ``total_episodes[N]``."""
    out: dict = {"n_per_round": list(config.n_per_round), "methods": list(config.methods)}
    for key in ("returns", "returns_se", "final", "nu_mean", "nu_se", "total_episodes"):
        out[key] = {}
    claims = []
    for n in config.n_per_round:
        per = [t[str(n)] for t in trials]
        s = summarize_curves(config.methods, per, n)
        for key in ("returns", "returns_se", "final", "total_episodes", "nu_mean", "nu_se"):
            if key in s:
                out[key][str(n)] = s[key]
        claims += curve_claims(config.methods, per, f"N={n}")
    out["claims"] = claims
    return out


# ---------------------------------------------------------------- Drake SRPI
SCENARIOS = {"pendulum": "cartpole", "mountain_car": "mountain_car"}


@dataclass
class DrakeSRPIConfig:
    """Settings of Figures 4.7 and 4.11 (defaults: the book's protocol)."""

    n_trials: int = 20
    """Independent runs (the book: 20)."""
    task: str = "pendulum"
    """``"pendulum"`` (Drake cart-pole, §4.5.1) or ``"mountain_car"`` (§4.5.2)."""
    n_per_round: int = 10
    """Episodes collected per round N."""
    horizon: int = 100
    """Steps per episode T."""
    n_iterations: int = 10
    """Policy-iteration rounds L (not stated in the book; our choice)."""
    gamma: float = 0.95
    """Discount factor."""
    temperature: str = "book"
    """Gibbs temperature: ``"book"`` (tau = L) or ``"inverse"`` (tau = 1 / L)."""
    test_episodes: int = 20
    """Fresh test episodes per evaluated policy (not stated in the book; our choice)."""
    nus: tuple[float, ...] = NU_GRID
    """IWCV's candidates."""
    n_folds: int = 5
    """Folds of IWCV."""
    methods: tuple[str, ...] = METHODS
    """Learners: ``nu0``, ``nu1``, ``srpi``."""
    record: bool = True
    """Meshcat recordings of trial 0's final SRPI and nu = 1 policies."""

    def quick(self) -> DrakeSRPIConfig:
        return dataclasses.replace(
            self,
            n_trials=1,
            n_per_round=3,
            horizon=20,
            n_iterations=2,
            test_episodes=2,
            nus=(0.0, 1.0),
            n_folds=3,
        )


@functools.lru_cache(maxsize=4)
def drake_env(task: str):
    """The Drake env of ``task`` (cached: one diagram per task and process)."""
    from statrl_drake.drake import make_env

    if task not in SCENARIOS:
        raise ValueError(f"task must be one of {tuple(SCENARIOS)}, got {task!r}")
    return make_env(SCENARIOS[task])


def book_features(task: str):
    """The book's Gaussian kernels of ``task`` copied over its 3 actions."""
    from statrl_drake.envs.classic import BookMountainCar, BookPendulum

    return (BookPendulum() if task == "pendulum" else BookMountainCar()).book_features()


def temperature(config: DrakeSRPIConfig):
    if config.temperature == "book":
        return lambda it: float(it)
    if config.temperature == "inverse":
        return lambda it: 1.0 / it
    raise ValueError(f"temperature must be 'book' or 'inverse', got {config.temperature!r}")


def drake_srpi_trial(config: DrakeSRPIConfig, seed: int, progress=None) -> dict:
    """One trial of the three learners on the Drake task; ``progress`` as in
    :func:`run_learners`."""
    env = drake_env(config.task)
    features = book_features(config.task)
    rng = np.random.default_rng(seed)
    initial_theta = rng.normal(size=features.n_features)
    collect_seed, test_seed = (int(v) for v in rng.integers(2**63, size=2))

    def make_collect():
        collect_rng = np.random.default_rng(collect_seed)
        return lambda policy, it: env.rollout(
            policy, config.n_per_round, config.horizon, collect_rng
        )

    def evaluate(policy):
        # The same test start states for every policy of the trial (paired comparisons).
        test = env.rollout(
            policy, config.test_episodes, config.horizon, np.random.default_rng(test_seed)
        )
        return float(np.mean(test.returns(config.gamma)))

    return run_learners(
        features,
        config.gamma,
        make_collect,
        evaluate,
        config.n_iterations,
        temperature(config),
        initial_theta,
        config.methods,
        config.nus,
        config.n_folds,
        seed,
        progress,
    )


def summarize_drake(config: DrakeSRPIConfig, trials: list[dict], label: str) -> dict:
    out = summarize_curves(config.methods, trials, config.n_per_round)
    out["task"] = config.task
    out["claims"] = curve_claims(config.methods, trials, label)
    return out


def record_policies(config: DrakeSRPIConfig, trials: list[dict], out_dir, stem: str) -> list:
    """Meshcat HTML of trial 0's final SRPI and nu = 1 policies (``STEM_srpi.html``, ...)."""
    if not config.record:
        return []
    return record_trial(config, trials[0], pathlib.Path(out_dir) / f"{stem}.html")


def record_trial(config: DrakeSRPIConfig, trial: dict, path) -> list:
    """Meshcat HTML of ``trial``'s final SRPI and nu = 1 policies, beside ``path``:
    ``<stem>_srpi.html`` and ``<stem>_nu1.html`` (``statrl record``)."""
    from statrl_drake.drake import record
    from statrl_drake.policies import GibbsPolicy

    path = pathlib.Path(path)
    env, features, paths = drake_env(config.task), book_features(config.task), []
    for method in ("srpi", "nu1"):
        if method not in config.methods:
            continue
        result = trial[method]
        policy = GibbsPolicy(features, np.array(result["theta"]), tau=result["tau"])
        out = path.with_name(f"{path.stem}_{method}.html")
        record(env, policy, out, seed=0, horizon=config.horizon)
        paths.append(out)
    return paths


# ---------------------------------------------------------------- figures
def plot_returns(ax, summary_part: dict, methods, title: str, ylabel: str) -> None:
    x = np.array(summary_part["total_episodes"])
    for m in methods:
        ax.errorbar(
            x,
            summary_part["returns"][m],
            yerr=summary_part["returns_se"][m],
            marker="o",
            ms=3,
            capsize=2,
            label=LABELS[m],
        )
    ax.set_xlabel("total number of episodes")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def plot_nu(ax, summary_part: dict, title: str) -> None:
    x = np.array(summary_part["total_episodes"][1:])
    ax.errorbar(
        x,
        summary_part["nu_mean"],
        yerr=summary_part["nu_se"],
        marker="o",
        ms=3,
        capsize=2,
        color="C2",
    )
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("total number of episodes")
    ax.set_ylabel("flattening parameter nu (mean)")
    ax.set_title(title)
    ax.grid(alpha=0.3)


def save(fig, path: pathlib.Path) -> list:
    return [save_figure(fig, path)]
