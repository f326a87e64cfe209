"""Table 9.1: variance and bias of REINFORCE, REINFORCE-OB, PGPE and PGPE-OB gradients.

Book §9.2.4.2 on the 1-D task of §9.2.4.1 (:class:`~statrl_drake.envs.toy.LinearToyTask`:
``s' = s + a + eps``, ``eps ~ N(0, 0.5^2)``, ``r = exp(-s^2/2 - a^2/2) + 1``, ``s_1 ~
N(0, 1)``, ``gamma = 0.9``). For each trajectory length ``T`` in {10, 50}:

- the policy is held fixed during the measurement (no learning): REINFORCE uses the Gaussian
  policy ``a ~ N(mu s, sigma^2)`` (eq. 7.1), PGPE the deterministic ``a = theta s`` with
  ``theta ~ N(eta, tau^2)`` (eq. 9.2). The book does not state the values; we use
  ``mu = eta = -0.8`` (the middle of the starts of Figure 9.3 and of the "good" initial range
  of Figure 9.4) and ``sigma = tau = 1`` (the initial deviation of §9.2.4.3);
- one *run* draws ``N = 100`` episodes and estimates the gradient with and without the
  optimal baseline (the same episodes for both: REINFORCE / REINFORCE-OB share them, PGPE /
  PGPE-OB share theirs), and draws ``N = 1000`` fresh episodes for the same method's
  reference estimate, which the book regards as the true gradient;
- over 100 runs, the *variance* is the variance of the ``N = 100`` estimates of each
  component (``d/d mu`` or ``d/d eta``, and ``d/d sigma`` or ``d/d tau``), and the *bias* the
  mean, over runs, of ``(N = 100 estimate) - (N = 1000 estimate)``, signed, per component.

One trial is one such 100-run table; ``summary.json`` gives, per method and ``T``, the mean
and standard deviation over trials (``var_mean``, ``var_std``, ``bias_mean``, ``bias_std``,
each ``[mean component, deviation component]``), next to the book's numbers (``book_table``,
copied from Table 9.1). Since this task's expected returns have a closed form
(:meth:`~statrl_drake.envs.toy.LinearToyTask.gaussian_policy_gradient`,
:meth:`~statrl_drake.envs.toy.LinearToyTask.prior_gradient`), the summary also gives the bias
against the *exact* gradient (``bias_exact_mean``), which the book could not compute, and the
ratios behind the book's claims (``claims``).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np

from statrl_drake.envs.toy import LinearStateFeatures, LinearToyTask
from statrl_drake.policies import DeterministicLinearPolicy, GaussianLinearPolicy, GaussianPrior
from statrl_drake.search.pgpe import pgpe_gradient
from statrl_drake.search.reinforce import reinforce_gradient

NAME = "table9_1"
REPRODUCES = (
    "Table 9.1: variance and bias of REINFORCE(-OB) and PGPE(-OB) gradient estimates on the "
    "1-D task, T = 10 and 50"
)

METHODS = ("REINFORCE", "REINFORCE-OB", "PGPE", "PGPE-OB")
COMPONENTS = ("mu/eta", "sigma/tau")

BOOK_TABLE = {
    # method: T: (variance [mu/eta, sigma/tau], bias [mu/eta, sigma/tau]), book Table 9.1
    "REINFORCE": {"10": ([13.257, 26.917], [-0.310, -1.510]),
                  "50": ([188.386, 278.310], [-1.813, -5.175])},
    "REINFORCE-OB": {"10": ([0.091, 0.120], [0.067, 0.129]),
                     "50": ([0.545, 0.900], [-0.299, -0.201])},
    "PGPE": {"10": ([0.971, 1.686], [-0.069, 0.132]),
             "50": ([1.657, 3.372], [-0.105, -0.329])},
    "PGPE-OB": {"10": ([0.037, 0.069], [-0.016, 0.051]),
                "50": ([0.085, 0.182], [0.048, -0.078])},
}  # fmt: skip


@dataclass
class Config:
    """Settings of Table 9.1 (defaults: the book's protocol, our choice of parameters)."""

    n_trials: int = 20
    """Independent replicates of the whole 100-run table (the book shows one)."""
    horizons: tuple[int, ...] = (10, 50)
    """Trajectory lengths T."""
    n_runs: int = 100
    """Runs over which variance and bias are computed."""
    n_episodes: int = 100
    """N, episodes per gradient estimate."""
    n_reference: int = 1000
    """Episodes of the reference estimate the book treats as the true gradient."""
    mean: float = -0.8
    """mu (REINFORCE) and eta (PGPE) during the measurement (not stated by the book)."""
    deviation: float = 1.0
    """sigma (REINFORCE) and tau (PGPE) during the measurement (not stated by the book)."""
    gamma: float = 0.9
    noise_std: float = 0.5

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2, n_runs=10, n_episodes=20, n_reference=100)


def _estimates(config: Config, horizon: int, rng: np.random.Generator) -> dict:
    """Per method, the ``(n_runs, 2)`` estimates with ``N`` episodes and the references."""
    env = LinearToyTask(noise_std=config.noise_std, gamma=config.gamma)
    features = LinearStateFeatures()
    gaussian = GaussianLinearPolicy(features, 1, [[config.mean]], config.deviation)
    deterministic = DeterministicLinearPolicy(features)
    prior = GaussianPrior([config.mean], config.deviation)
    n, n_ref = config.n_episodes, config.n_reference
    out = {m: {"small": [], "reference": []} for m in METHODS}
    for _ in range(config.n_runs):
        episodes = env.rollout(gaussian, n + n_ref, horizon, rng)
        for method, baseline in (("REINFORCE", "none"), ("REINFORCE-OB", "optimal")):
            for key, part in (("small", slice(0, n)), ("reference", slice(n, n + n_ref))):
                est = reinforce_gradient(episodes[part], gaussian, config.gamma, baseline)
                out[method][key].append(est.grad)
        episodes = env.rollout(deterministic, n + n_ref, horizon, rng, param_sampler=prior)
        returns, thetas = episodes.returns(config.gamma), episodes.policy_params
        for method, baseline in (("PGPE", "none"), ("PGPE-OB", "optimal")):
            for key, part in (("small", slice(0, n)), ("reference", slice(n, n + n_ref))):
                est = pgpe_gradient(returns[part], thetas[part], prior, baseline)
                out[method][key].append(est.grad)
    return {m: {k: np.array(v) for k, v in d.items()} for m, d in out.items()}


def _exact(config: Config, horizon: int) -> dict:
    env = LinearToyTask(noise_std=config.noise_std, gamma=config.gamma)
    g_reinforce = env.gaussian_policy_gradient(config.mean, config.deviation, horizon)
    g_pgpe = env.prior_gradient(config.mean, config.deviation, horizon)
    return {
        "REINFORCE": g_reinforce,
        "REINFORCE-OB": g_reinforce,
        "PGPE": g_pgpe,
        "PGPE-OB": g_pgpe,
    }


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One replicate of the table: variance and bias of every method, for every T."""
    rng = np.random.default_rng(seed)
    result: dict = {m: {} for m in METHODS}
    for horizon in config.horizons:
        estimates = _estimates(config, horizon, rng)
        exact = _exact(config, horizon)
        for method in METHODS:
            small, reference = estimates[method]["small"], estimates[method]["reference"]
            result[method][str(horizon)] = {
                "variance": small.var(axis=0, ddof=1),
                "bias": (small - reference).mean(axis=0),
                "bias_exact": small.mean(axis=0) - exact[method],
                "exact_gradient": exact[method],
            }
    return result


def summarize(config: Config, trials: list[dict]) -> dict:
    """Mean and spread over trials of every cell, beside the book's Table 9.1."""
    table: dict = {m: {} for m in METHODS}
    for method in METHODS:
        for horizon in map(str, config.horizons):
            cells = [t[method][horizon] for t in trials]
            var = np.array([c["variance"] for c in cells])
            bias = np.array([c["bias"] for c in cells])
            exact_bias = np.array([c["bias_exact"] for c in cells])
            ddof = 1 if len(cells) > 1 else 0
            table[method][horizon] = {
                "var_mean": var.mean(axis=0).tolist(),
                "var_std": var.std(axis=0, ddof=ddof).tolist(),
                "bias_mean": bias.mean(axis=0).tolist(),
                "bias_std": bias.std(axis=0, ddof=ddof).tolist(),
                "bias_exact_mean": exact_bias.mean(axis=0).tolist(),
                "exact_gradient": list(cells[0]["exact_gradient"]),
            }
    book = {
        m: {t: {"var": list(v), "bias": list(b)} for t, (v, b) in per_t.items()}
        for m, per_t in BOOK_TABLE.items()
    }
    return {
        "components": list(COMPONENTS),
        "horizons": list(config.horizons),
        "table": table,
        "book_table": book,
        "claims": _claims(config, table),
        "settings": {"mean": config.mean, "deviation": config.deviation, "N": config.n_episodes,
                     "N_reference": config.n_reference, "runs": config.n_runs},
    }  # fmt: skip


def _claims(config: Config, table: dict) -> dict:
    """The ratios behind the book's statements about Table 9.1."""

    def var(method, horizon):
        return np.array(table[method][str(horizon)]["var_mean"])

    t_lo, t_hi = min(config.horizons), max(config.horizons)
    out = {
        f"variance_growth_T{t_lo}_to_T{t_hi}": {
            m: (var(m, t_hi) / var(m, t_lo)).tolist() for m in METHODS
        },
        "baseline_variance_reduction": {
            base: {str(t): (var(base, t) / var(base + "-OB", t)).tolist() for t in config.horizons}
            for base in ("REINFORCE", "PGPE")
        },
        "reinforce_over_pgpe_variance": {
            str(t): (var("REINFORCE", t) / var("PGPE", t)).tolist() for t in config.horizons
        },
    }
    growth = out[f"variance_growth_T{t_lo}_to_T{t_hi}"]
    reduction = out["baseline_variance_reduction"]
    out["holds"] = {
        "reinforce_variance_grows_much_faster_with_T_than_pgpe": bool(
            min(growth["REINFORCE"]) > 2.0 * max(growth["PGPE"])
        ),
        "optimal_baseline_cuts_variance_tenfold_or_more": bool(
            all(min(v) >= 10.0 for per_t in reduction.values() for v in per_t.values())
        ),
        "reinforce_variance_above_pgpe": bool(
            all(min(v) > 1.0 for v in out["reinforce_over_pgpe_variance"].values())
        ),
    }
    return out


def _cell(values, fmt="{:.3f}") -> str:
    return " / ".join(fmt.format(v) for v in values)


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """The table as the book lays it out (ours beside the book's), and a variance bar chart."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir = pathlib.Path(out_dir)
    horizons = [str(t) for t in summary["horizons"]]
    n_trials = len(trials)
    fig = Figure(figsize=(12.5, 1.6 + 2.0 * len(horizons)))
    FigureCanvasAgg(fig)
    for i, horizon in enumerate(horizons):
        ax = fig.add_subplot(len(horizons), 1, i + 1)
        ax.axis("off")
        rows = []
        for method in METHODS:
            ours = summary["table"][method][horizon]
            book = summary["book_table"].get(method, {}).get(horizon)
            rows.append([
                method,
                _cell(ours["var_mean"]),
                _cell(book["var"]) if book else "-",
                _cell(ours["bias_mean"]),
                _cell(book["bias"]) if book else "-",
                _cell(ours["bias_exact_mean"]),
            ])  # fmt: skip
        table = ax.table(
            cellText=rows,
            colLabels=[
                "Method",
                "Variance (ours)",
                "Variance (book)",
                "Bias vs N=1000 (ours)",
                "Bias (book)",
                "Bias vs exact (ours)",
            ],
            loc="center",
            cellLoc="center",
        )
        table.auto_set_font_size(False)
        table.set_fontsize(9)
        table.scale(1.0, 1.4)
        ax.set_title(
            f"({'ab'[i] if i < 2 else i}) Trajectory length T = {horizon}   "
            f"[cells: mu, eta / sigma, tau]",
            fontsize=10,
        )
    fig.suptitle(
        f"Table 9.1: variance and bias of gradient estimates (N = {config.n_episodes}, "
        f"{config.n_runs} runs; ours: mean of {n_trials} replicates)",
        fontsize=11,
    )
    fig.tight_layout()
    table_path = out_dir / "table9_1.png"
    fig.savefig(table_path, dpi=120)

    fig = Figure(figsize=(10, 4))
    FigureCanvasAgg(fig)
    for j, component in enumerate(COMPONENTS):
        ax = fig.add_subplot(1, 2, j + 1)
        width = 0.8 / (2 * len(horizons))
        x = np.arange(len(METHODS))
        for i, horizon in enumerate(horizons):
            ours = [summary["table"][m][horizon]["var_mean"][j] for m in METHODS]
            err = [summary["table"][m][horizon]["var_std"][j] for m in METHODS]
            book = [summary["book_table"][m][horizon]["var"][j] for m in METHODS]
            ax.bar(x + (2 * i) * width, ours, width, yerr=err, label=f"ours T={horizon}")
            ax.bar(x + (2 * i + 1) * width, book, width, alpha=0.5, hatch="//",
                   label=f"book T={horizon}")  # fmt: skip
        ax.set_yscale("log")
        ax.set_xticks(x + width * (len(horizons) - 0.5), METHODS, fontsize=8)
        ax.set_ylabel("variance of the gradient estimate")
        ax.set_title(f"w.r.t. {component}")
        ax.grid(alpha=0.3, axis="y")
    fig.axes[0].legend(fontsize=7)
    fig.tight_layout()
    bars_path = out_dir / "table9_1_variance.png"
    fig.savefig(bars_path, dpi=120)
    return [table_path, bars_path]
