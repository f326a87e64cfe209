"""Figure 9.2: variance of the gradient estimates along 50 policy updates.

Book §9.2.4.3 on the 1-D task of §9.2.4.1 with ``T = 20`` and ``N = 10``. Each trial draws
an initial mean parameter ``mu_0 ~ U[-3.0, -0.1]`` (``sigma_0 = tau_0 = 1``, the initial
deviation the book uses in Figure 9.3) and runs, from that same start, four learners for 50
updates: REINFORCE and REINFORCE-OB (Gaussian policy ``a ~ N(mu s, sigma^2)``,
:func:`~statrl_drake.search.reinforce.reinforce`) and PGPE and PGPE-OB (``a = theta s``,
``theta ~ N(eta, tau^2)``, :func:`~statrl_drake.search.pgpe.pgpe`). A deviation that an
update makes negative is set to 0.05 (the rule of §9.2.4.3, built into both drivers).

At the parameters before each update (and after the last), the variance of the estimator
is measured over ``n_probe_runs = 50`` independent batches of ``N`` fresh episodes, each
giving one estimate; the figure shows the variance of the component along the *mean*
parameter (``d/d mu`` or ``d/d eta``), averaged over the 20 trials, with its standard error
(the summary adds the median over trials: a few trials dominate the mean, those starting
near ``mu_0 = -3`` whose closed loop ``|1 + mu| > 1`` makes the states, and REINFORCE's
scores, grow geometrically over the 20 steps, and PGPE iterations right after the 0.05
reset of ``tau``, where the score ``(theta - eta) / tau^2`` is large).
The probe episodes are drawn from a separate generator and never used for learning; the
update itself uses the learner's own batch.

The book gives no step size; both drivers take the normalised step ``rho <- rho + eps g /
||g||`` (see :func:`~statrl_drake.search.common.ascent_step`) with ``eps = learning_rate``.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats

from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.search.pgpe import pgpe, pgpe_gradient
from statrl_drake.search.reinforce import reinforce, reinforce_gradient

NAME = "fig9_2"
REPRODUCES = (
    "Figure 9.2: variance of REINFORCE(-OB) and PGPE(-OB) gradient estimates along 50 policy "
    "updates (T = 20, N = 10)"
)

METHODS = {
    # name: (family, baseline)
    "REINFORCE": ("reinforce", "none"),
    "REINFORCE-OB": ("reinforce", "optimal"),
    "PGPE": ("pgpe", "none"),
    "PGPE-OB": ("pgpe", "optimal"),
}


@dataclass
class Config:
    """Settings of Figure 9.2 (defaults: the book's protocol)."""

    n_trials: int = 20
    """Trials, each with its own random initial mean parameter."""
    n_iterations: int = 50
    """Policy updates per learner."""
    n_episodes: int = 10
    """N, episodes per gradient estimate."""
    horizon: int = 20
    """T."""
    n_probe_runs: int = 50
    """Independent estimates the variance is computed from, at every iteration."""
    initial_mean_range: tuple[float, float] = (-3.0, -0.1)
    """mu_0 (and eta_0) is drawn uniformly from this interval."""
    initial_deviation: float = 1.0
    """sigma_0 = tau_0."""
    learning_rate: float = 0.1
    """Length of each normalised step (the book gives none)."""
    gamma: float = 0.9

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_iterations=5, n_probe_runs=5)


def _probe(config, env, family, baseline, params, rng) -> float:
    """Variance of the mean-parameter component over ``n_probe_runs`` fresh estimates."""
    n, runs = config.n_episodes, config.n_probe_runs
    features = LinearStateFeatures()
    grads = []
    if family == "reinforce":
        policy = GaussianLinearPolicy(features, 1, [[params[0]]], params[1])
        episodes = env.rollout(policy, n * runs, config.horizon, rng)
        for i in range(runs):
            batch = episodes[np.arange(i * n, (i + 1) * n)]
            grads.append(reinforce_gradient(batch, policy, config.gamma, baseline).grad[0])
    else:
        prior = GaussianPrior.from_params(params)
        episodes = env.rollout(
            DeterministicLinearPolicy(features), n * runs, config.horizon, rng, param_sampler=prior
        )
        returns = episodes.returns(config.gamma).reshape(runs, n)
        thetas = episodes.policy_params.reshape(runs, n, 1)
        for r, th in zip(returns, thetas, strict=True):
            grads.append(pgpe_gradient(r, th, prior, baseline).grad[0])
    return float(np.var(grads, ddof=1))


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One initial mean parameter; every learner's variance and parameters per iteration."""
    learn_seq, probe_seq, start_seq = np.random.SeedSequence(seed).spawn(3)
    low, high = config.initial_mean_range
    mu0 = float(np.random.default_rng(start_seq).uniform(low, high))
    env = LinearToyTask(gamma=config.gamma)
    features = LinearStateFeatures()
    out: dict = {"initial_mean": mu0}
    common = dict(
        n_iterations=config.n_iterations,
        n_episodes=config.n_episodes,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
    )
    for k, (method, (family, baseline)) in enumerate(METHODS.items()):
        learn_rng = np.random.default_rng(learn_seq.spawn(len(METHODS))[k])
        probe_rng = np.random.default_rng(probe_seq.spawn(len(METHODS))[k])
        start = np.array([mu0, config.initial_deviation])
        variances = [_probe(config, env, family, baseline, start, probe_rng)]

        def probe(step, family=family, baseline=baseline, rng=probe_rng, out=variances):
            out.append(_probe(config, env, family, baseline, step.current.params, rng))

        if family == "reinforce":
            policy = GaussianLinearPolicy(features, 1, [[mu0]], config.initial_deviation)
            result = reinforce(env, policy, rng=learn_rng, baseline=baseline, callback=probe,
                               **common)  # fmt: skip
        else:
            prior = GaussianPrior([mu0], config.initial_deviation)
            result = pgpe(env, DeterministicLinearPolicy(features), prior, rng=learn_rng,
                          baseline=baseline, callback=probe, **common)  # fmt: skip
        out[method] = {
            "variance": variances,
            "params": result.params,
            "resets": int(result.resets.sum()),
        }
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """Mean and standard error over trials of the variance at every iteration."""
    variance_mean, variance_se, variance_median, reduction = {}, {}, {}, {}
    for method in METHODS:
        v = np.array([t[method]["variance"] for t in trials])  # (trials, K + 1)
        variance_mean[method] = v.mean(axis=0).tolist()
        variance_median[method] = np.median(v, axis=0).tolist()
        variance_se[method] = stats.mean_se(v)[1].tolist()
    for base in ("REINFORCE", "PGPE"):
        ratio = np.array(variance_mean[base]) / np.array(variance_mean[base + "-OB"])
        reduction[base] = {"mean_over_iterations": float(ratio.mean()), "min": float(ratio.min())}
    final = {
        m: {
            "mean": float(np.mean([t[m]["params"][-1][0] for t in trials])),
            "deviation": float(np.mean([t[m]["params"][-1][1] for t in trials])),
        }
        for m in METHODS
    }
    return {
        "iterations": list(range(config.n_iterations + 1)),
        "variance_mean": variance_mean,
        "variance_se": variance_se,
        "variance_median": variance_median,
        "baseline_variance_reduction": reduction,
        "final_params_mean": final,
        "initial_means": [t["initial_mean"] for t in trials],
    }


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Two panels as in the book: (a) REINFORCE with/without OB, (b) PGPE with/without OB."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2))
    FigureCanvasAgg(fig)
    x = np.array(summary["iterations"])
    for i, (title, pair) in enumerate(
        [("(a) REINFORCE and REINFORCE-OB", ("REINFORCE", "REINFORCE-OB")),
         ("(b) PGPE and PGPE-OB", ("PGPE", "PGPE-OB"))]
    ):  # fmt: skip
        ax = fig.add_subplot(1, 2, i + 1)
        for method, style in zip(pair, ("-", "--"), strict=True):
            mean = np.array(summary["variance_mean"][method])
            se = np.array(summary["variance_se"][method])
            ax.plot(x, mean, style, label=method)
            ax.fill_between(x, np.maximum(mean - se, 1e-12), mean + se, alpha=0.25)
        ax.set_yscale("log")
        ax.set_xlabel("iteration")
        ax.set_ylabel("variance of the gradient w.r.t. the mean parameter")
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(
        f"Figure 9.2: mean and standard error over {len(trials)} trials "
        f"(T = {config.horizon}, N = {config.n_episodes}, {config.n_probe_runs} runs per point)"
    )
    return [stats.save_figure(fig, pathlib.Path(out_dir) / "fig9_2.png")]
