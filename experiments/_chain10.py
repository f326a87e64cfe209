"""Shared parts of the continuous chain-walk experiments of §10.3.1 (fig10_2 - fig10_7).

Protocol (§10.3.1.2-10.3.1.3): a budget of ``N = 20`` real trajectories of ``T = 10`` steps
(gamma 0.99). The M-PGPE methods gather all 20 at once with uniformly random actions, fit the
transition model (LSCDE or GP), then make 100 PGPE-OB updates, each on 1,000 artificial
trajectories for the gradient and another 1,000 for the optimal baseline. IW-PGPE uses the
schedule the book found best, all 20 trajectories at once from the initial prior, then 100
importance-weighted PGPE-OB updates on them (weights: current prior over the sampling
prior, log space). Returns are measured on 100 fresh real trajectories per evaluation.

Choices the book leaves open: the initial prior ``eta = 0, tau = 1`` over the six weights of
the Gaussian-RBF policy; the normalised step of length 0.1 used by every search driver here;
start states uniform on [0, 10] in every episode.

Figures 10.6 and 10.7 (:class:`ScheduleConfig`, :func:`schedule_trial`) compare the IW-PGPE
sampling schedules: the 20 trajectories gathered ``k`` at a time, ``20 / k`` times, with 100
updates on all samples so far after every batch. The book names only the example 5 x 4
("k = 5 gathered 4 times"); we run k = 1, 2, 5, 10, 20, the schedule labelled ``k x 20/k``.
Each is tested after every batch's updates, so its curve is over real trajectories used.

Each figure's module is an entry point: :func:`density_figure`, :func:`returns_figure` or
:func:`schedule_figure` give it its ``Config`` and this module's trial, summary and plot of its
kind, bound to the figure's name and transition variant (``"gaussian"`` or ``"bimodal"``), so
each pair of figures has one implementation here.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments._curves import plot_curves, summarize_curves


@dataclass
class ReturnsConfig:
    """Settings of Figures 10.4 and 10.5 (defaults: the book's protocol)."""

    n_trials: int = 100
    """Runs (the book: 100)."""
    n_iterations: int = 100
    """Policy updates."""
    budget: int = 20
    """Real trajectories (the fixed budget N = 20)."""
    horizon: int = 10
    """Trajectory length T."""
    gamma: float = 0.99
    """Discount factor."""
    n_artificial: int = 1000
    """Artificial trajectories per update, for the gradient and again for the baseline."""
    learning_rate: float = 0.1
    """Normalised step length (not in the book; our choice)."""
    test_episodes: int = 100
    """Fresh real trajectories per evaluation."""
    test_every: int = 10
    """Evaluate every this many updates (and at the start and end)."""
    methods: tuple[str, ...] = ("m_pgpe_lscde", "m_pgpe_gp", "iw_pgpe")
    """Which methods to run."""

    def quick(self) -> ReturnsConfig:
        return dataclasses.replace(
            self, n_trials=1, n_iterations=2, n_artificial=20, test_episodes=5, test_every=1
        )


@dataclass
class DensityConfig:
    """Settings of Figures 10.2 and 10.3."""

    n_trials: int = 20
    """Independent data sets (the figure shows trial 0; the summary averages all)."""
    budget: int = 20
    """Random trajectories the models are fitted to (the book's budget)."""
    horizon: int = 10
    """Trajectory length T."""
    n_test: int = 2000
    """Fresh random transitions for the held-out log-likelihood."""
    action: float = 2.0
    """The action at which p(s' | s, a) is drawn."""
    grid: int = 81
    """Grid points per axis of the density image."""

    def quick(self) -> DensityConfig:
        return dataclasses.replace(self, n_trials=1, budget=5, n_test=100, grid=21)


@dataclass
class ScheduleConfig:
    """Settings of Figures 10.6 and 10.7 (defaults: the book's protocol)."""

    n_trials: int = 100
    """Runs (the book: 100)."""
    batch_sizes: tuple[int, ...] = (1, 2, 5, 10, 20)
    """Schedules: ``k`` trajectories gathered ``budget / k`` times (the book's example: 5)."""
    n_iterations: int = 100
    """Policy updates after each batch (the book: 100)."""
    budget: int = 20
    """Real trajectories (the fixed budget N = 20)."""
    horizon: int = 10
    """Trajectory length T."""
    gamma: float = 0.99
    """Discount factor."""
    learning_rate: float = 0.1
    """Normalised step length (not in the book; our choice, as in Figures 10.4/10.5)."""
    test_episodes: int = 100
    """Fresh real trajectories per evaluation (after each batch's updates, and at the start)."""

    def quick(self) -> ScheduleConfig:
        return dataclasses.replace(self, n_trials=1, n_iterations=3, test_episodes=5)


def schedule_label(k: int, budget: int) -> str:
    """The book's name of a schedule: ``"5x4"`` gathers ``k = 5`` trajectories 4 times."""
    return f"{k}x{budget // k}"


METHOD_LABELS = {
    "m_pgpe_lscde": "M-PGPE (LSCDE)",
    "m_pgpe_gp": "M-PGPE (GP)",
    "iw_pgpe": "IW-PGPE (20 x 1)",
}


def _model(name: str, seed: int):
    from statrl_drake.density import make_estimator

    return make_estimator("lscde" if name == "m_pgpe_lscde" else "gp", random_state=seed)


def iw_pgpe_schedule(env, policy, prior, config, k: int, test_rows, rng,
                     gradient: str = "window") -> list[float]:  # fmt: skip
    """IW-PGPE-OB on the budget gathered ``k`` at a time, ``config.n_iterations`` updates each.

    ``budget / k`` batches of ``k`` trajectories, each followed by ``n_iterations``
    importance-weighted PGPE-OB updates on every trajectory gathered so far
    (:func:`statrl_drake.search.pgpe.pgpe` with ``updates_per_batch`` and ``gradient``;
    ``k = budget`` is the fixed budget of Figures 10.2-10.5). Returns the test
    return of the priors ``result.params[j]`` for ``j`` in ``test_rows`` (row 0 is the
    initial prior, row ``j`` the prior after ``j`` updates), measured after learning on
    ``config.test_episodes`` fresh trajectories each, drawn with a generator taken from
    ``rng`` after the learning run.
    """
    from statrl_drake.policies import GaussianPrior
    from statrl_drake.search.pgpe import iw_pgpe_schedule as schedule

    result = schedule(
        env,
        policy,
        prior,
        budget=config.budget,
        batch_size=k,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        rng=rng,
        updates_per_batch=config.n_iterations,
        gradient=gradient,
    )
    test_rng = np.random.default_rng(rng.integers(2**63))
    return [
        _test(env, policy, GaussianPrior.from_params(result.params[j]), config, test_rng)
        for j in test_rows
    ]


def _test(env, policy, prior, config, rng) -> float:
    episodes = env.rollout(
        policy, config.test_episodes, config.horizon, rng, param_sampler=prior.copy()
    )
    return float(np.mean(episodes.returns(config.gamma)))


def run_trial(variant: str, config, seed: int, progress=None) -> dict:
    from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy
    from statrl_drake.model_based import m_pgpe
    from statrl_drake.policies import GaussianPrior

    rng = np.random.default_rng(seed)
    env = ContinuousChainWalk(variant=variant)
    out = {}
    for method in config.methods:
        method_rng = np.random.default_rng(rng.integers(2**63))
        policy = six_gaussian_policy(np.zeros(6))
        prior = GaussianPrior(np.zeros(6), np.ones(6))
        if method == "iw_pgpe":
            # All the budget at once, then the updates on it, with the arithmetic the
            # stored runs were made with (pgpe's gradient="scores" says why it matters).
            curve = iw_pgpe_schedule(
                env, policy, prior, config, config.budget, iterations(config), method_rng,
                gradient="scores",
            )  # fmt: skip
        else:
            result = m_pgpe(
                env,
                _model(method, int(method_rng.integers(2**31))),
                policy,
                prior,
                budget_episodes=config.budget,
                collection="random",
                n_iterations=config.n_iterations,
                n_artificial=config.n_artificial,
                n_baseline=config.n_artificial,
                horizon=config.horizon,
                gamma=config.gamma,
                learning_rate=config.learning_rate,
                rng=method_rng,
                test_episodes=config.test_episodes,
            )
            full = list(result.test_returns)
            curve = [full[0]] + [
                full[i]
                for i in range(1, len(full))
                if i % config.test_every == 0 or i == len(full) - 1
            ]
        out[method] = curve
    return out


def iterations(config) -> list[int]:
    its = [0] + [
        i
        for i in range(1, config.n_iterations + 1)
        if i % config.test_every == 0 or i == config.n_iterations
    ]
    return its


def summarize(config, trials: list[dict], claims=()) -> dict:
    """Curves per method, and ``claims``: ``(a, b, text)`` triples "a beats b", each
    tested on the final returns paired by run (:func:`statrl_drake.experiments.stats.paired`)."""
    curves = {m: [t[m] for t in trials] for m in config.methods}
    out = summarize_curves(config.methods, curves, iterations(config))
    out["claims"] = [
        stats.paired([t[a][-1] for t in trials], [t[b][-1] for t in trials], text, a, b)
        for a, b, text in claims
        if a in config.methods and b in config.methods
    ]
    return out


def plot(name: str, variant: str, config, trials: list[dict], summary: dict,
         out_dir: pathlib.Path) -> list:  # fmt: skip
    """Figures 10.4 and 10.5: each method's test return against its policy updates."""
    return plot_curves(
        summary,
        METHOD_LABELS,
        f"Continuous chain walk, {variant} transitions ({len(trials)} runs)",
        "policy update",
        "return on the real system",
        pathlib.Path(out_dir) / f"{name}.png",
        figsize=(6.2, 4.0),
    )


# ------------------------------------------------------- figures 10.6 and 10.7
def schedule_trial(variant: str, config: ScheduleConfig, seed: int, progress=None) -> dict:
    """One run of every schedule; ``{label: test returns after 0, k, 2k, ..., budget}``.

    Each schedule has its own generator, ``SeedSequence([seed, k])``, so a schedule's run
    does not depend on which other schedules are run.
    """
    from statrl_drake.envs.continuous_chain import ContinuousChainWalk, six_gaussian_policy
    from statrl_drake.policies import GaussianPrior

    env = ContinuousChainWalk(variant=variant)
    out = {}
    for k in config.batch_sizes:
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        rows = [config.n_iterations * b for b in range(config.budget // k + 1)]
        out[schedule_label(k, config.budget)] = iw_pgpe_schedule(
            env,
            six_gaussian_policy(np.zeros(6)),
            GaussianPrior(np.zeros(6), np.ones(6)),
            config,
            k,
            rows,
            rng,
        )
    return out


SCHEDULE_BOOK_READING = (
    "the performance depends heavily on the schedule; gathering k = 20 trajectories at once "
    "(20x1) is the best choice"
)
"""The book's reading of Figures 10.6 and 10.7 (§10.3.1.3)."""


def schedule_summary(config: ScheduleConfig, trials: list[dict],
                     book_reading: str = SCHEDULE_BOOK_READING) -> dict:  # fmt: skip
    """Per schedule: mean and s.e. curves over real trajectories used, and the final return;
    the claim that the book's best schedule (all at once) is the best."""
    labels = [schedule_label(k, config.budget) for k in config.batch_sizes]
    out: dict = {"schedules": labels, "trajectories": {}, "curve_mean": {}, "curve_se": {},
                 "final_mean": {}, "final_se": {}}  # fmt: skip
    for k, label in zip(config.batch_sizes, labels, strict=True):
        x = list(range(0, config.budget + 1, k))
        one = summarize_curves([label], {label: [t[label] for t in trials]}, x)
        out["trajectories"][label] = x
        for key in ("curve_mean", "curve_se", "final_mean", "final_se"):
            out[key][label] = one[key][label]
    out["best_schedule"] = max(labels, key=lambda label: out["final_mean"][label])
    out["book_best_schedule"] = schedule_label(config.budget, config.budget)
    out["book_reading"] = book_reading
    if out["book_best_schedule"] in labels:
        finals = {label: [t[label][-1] for t in trials] for label in labels}
        out["claims"] = [stats.best(finals, out["book_best_schedule"], book_reading)]
    return out


def schedule_plot(name: str, variant: str, config: ScheduleConfig, trials: list[dict],
                  summary: dict, out_dir: pathlib.Path) -> list:  # fmt: skip
    """Figures 10.6 and 10.7: each schedule's test return against the real trajectories
    used so far."""
    title = f"IW-PGPE sampling schedules, {variant} transitions ({len(trials)} runs)"
    path = pathlib.Path(out_dir) / f"{name}.png"
    fig, ax = stats.pyplot().subplots(figsize=(6.2, 4.0))
    for label in summary["schedules"]:
        stats.errorbar(
            ax,
            summary["trajectories"][label],
            summary["curve_mean"][label],
            summary["curve_se"][label],
            label=f"{label} (final {summary['final_mean'][label]:.2f})",
        )
    ax.set_xlabel("real trajectories used (each batch followed by its updates)")
    ax.set_ylabel("return on the real system")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="k x (20 / k)", title_fontsize=8)
    return [stats.save_figure(fig, path)]


# ------------------------------------------------------- figures 10.2 and 10.3
def density_trial(variant: str, config, seed: int, progress=None) -> dict:
    """Fit LSCDE and GP to the random 20-trajectory budget; score them on fresh transitions.

    Returns the mean held-out log-density of the true model, LSCDE and GP on
    ``config.n_test`` fresh random transitions (higher is better), and each estimate's
    density on the plotting grid (``s`` by ``s'`` at the fixed action ``config.action``).
    The true density is that of the dynamics before the projection onto [0, 10], so test
    transitions whose next state was projected are left out of all three scores.
    """
    from statrl_drake import density
    from statrl_drake.envs.continuous_chain import ContinuousChainWalk
    from statrl_drake.model_based import UniformBoxPolicy, collect_transitions

    rng = np.random.default_rng(seed)
    env = ContinuousChainWalk(variant=variant)
    random_policy = UniformBoxPolicy(env.action_low, env.action_high)
    x_train, y_train = collect_transitions(
        env.rollout(random_policy, config.budget, config.horizon, rng)
    )
    test = env.rollout(random_policy, max(1, config.n_test // config.horizon), config.horizon, rng)
    x_test, y_test = collect_transitions(test)
    inside = (y_test[:, 0] > env.state_low + 1e-9) & (y_test[:, 0] < env.state_high - 1e-9)
    x_test, y_test = x_test[inside], y_test[inside]
    models = {
        "true": env.true_model(),
        "lscde": density.LSCDE(random_state=int(rng.integers(2**31))).fit(x_train, y_train),
        "gp": density.GaussianProcessModel(random_state=int(rng.integers(2**31))).fit(
            x_train, y_train
        ),
    }
    s_grid = np.linspace(0.0, 10.0, config.grid)
    y_grid = np.linspace(0.0, 10.0, config.grid)
    ss, yy = np.meshgrid(s_grid, y_grid, indexing="ij")
    xq = np.column_stack([ss.ravel(), np.full(ss.size, config.action)])
    out = {"s_grid": s_grid.tolist(), "y_grid": y_grid.tolist(), "loglik": {}, "density": {}}
    for name, model in models.items():
        out["loglik"][name] = float(np.mean(model.log_density(x_test, y_test)))
        dens = np.exp(model.log_density(xq, yy.reshape(-1, 1))).reshape(ss.shape)
        out["density"][name] = dens.tolist()
    return out


def density_summary(config: DensityConfig, trials: list[dict]) -> dict:
    """The mean held-out log-density of each model over the trials, and its s.e."""
    names = list(trials[0]["loglik"])
    values = {n: stats.mean_se([t["loglik"][n] for t in trials]) for n in names}
    return {
        "heldout_loglik_mean": {n: mean for n, (mean, _) in values.items()},
        "heldout_loglik_se": {n: se for n, (_, se) in values.items()},
    }


def density_plot(name: str, variant: str, config: DensityConfig, trials: list[dict],
                 summary: dict, out_dir: pathlib.Path) -> list:  # fmt: skip
    """Figures 10.2 and 10.3: the true ``p(s' | s, a)`` and both estimates of trial 0."""
    first = trials[0]
    labels = {"true": "true transition", "lscde": "LSCDE", "gp": "GP"}
    fig, axes = stats.pyplot().subplots(1, 3, figsize=(12, 3.8), sharey=True)
    extent = [first["s_grid"][0], first["s_grid"][-1], first["y_grid"][0], first["y_grid"][-1]]
    for ax, model in zip(axes, ("true", "lscde", "gp"), strict=True):
        dens = np.array(first["density"][model]).T
        ax.imshow(dens, origin="lower", extent=extent, aspect="auto", cmap="viridis")
        ax.set_title(f"{labels[model]} (held-out log-lik {first['loglik'][model]:.2f})")
        ax.set_xlabel("s")
    axes[0].set_ylabel("s'")
    fig.suptitle(f"Continuous chain walk, {variant}: p(s' | s, a = {config.action:g}), trial 0")
    return [stats.save_figure(fig, pathlib.Path(out_dir) / f"{name}.png", dpi=110)]


# ------------------------------------------------------- the figures' entry points
def density_figure(name: str, variant: str) -> tuple:
    """``Config, run_trial, summarize, plot`` of Figure 10.2 or 10.3 (``name``) on the
    ``variant`` transitions; the functions are :func:`functools.partial` objects of this
    module's, so the process pool and Ray pickle them by reference."""
    return (DensityConfig, functools.partial(density_trial, variant), density_summary,
            functools.partial(density_plot, name, variant))  # fmt: skip


def returns_figure(name: str, variant: str, claims) -> tuple:
    """``Config, run_trial, summarize, plot`` of Figure 10.4 or 10.5; ``claims`` as in
    :func:`summarize`."""
    return (ReturnsConfig, functools.partial(run_trial, variant),
            functools.partial(summarize, claims=claims),
            functools.partial(plot, name, variant))  # fmt: skip


def schedule_figure(name: str, variant: str) -> tuple:
    """``Config, run_trial, summarize, plot`` of Figure 10.6 or 10.7."""
    return (ScheduleConfig, functools.partial(schedule_trial, variant), schedule_summary,
            functools.partial(schedule_plot, name, variant))  # fmt: skip
