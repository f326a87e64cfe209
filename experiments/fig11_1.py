"""Figure 11.1: plain LSCDE vs SCE-LSCDE when the output depends on one of five inputs (§11.3.1).

Inputs ``x ~ N(0, I_5)``; only ``x1`` matters, ``x2..x5`` are standard Gaussian noise. The
book does not give its two data sets' formulas, so we use two with visibly non-Gaussian
conditionals:

- ``bimodal``:        y = x1 + s + N(0, 0.2^2),  s = +1 or -1 with probability 1/2;
- ``heteroscedastic``: y = sin(2 x1) + (0.05 + 0.3 |x1|) N(0, 1).

Each trial fits LSCDE to ``n = 200`` pairs on all five inputs and SCE-LSCDE (SCE with
``d_z = 1``, then LSCDE on ``z``), and scores both on 1000 fresh pairs by the held-out CDE
error of §11.3.1 (lower is better) and the mean test log-likelihood. The figure shows the
training pairs ``(x1, y)`` of trial 0 with the true and estimated ``p(y|x)`` drawn at
``x = (x1, 0, 0, 0, 0)`` — the centre of the noise inputs, the most favourable slice for
plain LSCDE. Book's claim: plain LSCDE does poorly because of the noise inputs; SCE-LSCDE
gives much better estimates.

Outside references beside the book's two (``methods``): ``sir_lscde``, sliced inverse
regression (:class:`statrl_drake.reduction.SIRReducer`, ``d_z = 1``) then LSCDE, a classical
sufficient-dimension-reduction baseline; and ``smkde``, statsmodels' conditional KDE with
one likelihood-cross-validated bandwidth per input (:class:`statrl_drake.density.peers.
StatsmodelsConditionalKDE`, the ``peers`` extra), which can shrink the noise inputs' weight
without any projection. Without statsmodels the ``smkde`` line is left out of the run.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from scipy import stats
from statrl_drake.experiments.stats import mean_se, pyplot, save_figure

from statrl_drake.density import LSCDE
from statrl_drake.reduction import ReducedDensity, SCEReducer, SIRReducer, subspace_error

NAME = "fig11_1"
REPRODUCES = "Figure 11.1: plain LSCDE vs SCE-LSCDE, output depends on 1 of 5 inputs"

DATASETS = ("bimodal", "heteroscedastic")
METHODS = ("lscde", "sce_lscde")
"""The book's two methods (drawn as density images)."""
OUTSIDE = ("sir_lscde", "smkde")
"""Outside references (their errors are reported, not drawn)."""
LABELS = {
    "lscde": "LSCDE (5 inputs)",
    "sce_lscde": "SCE-LSCDE",
    "sir_lscde": "SIR-LSCDE",
    "smkde": "statsmodels KDE (cv_ml)",
}
BOOK_CLAIM = (
    "Plain LSCDE performs poorly because of the 4 irrelevant noise inputs; "
    "SCE-LSCDE gives much better conditional density estimates."
)


@dataclass
class Config:
    """Settings of Figure 11.1 (the book gives none; ours)."""

    n_trials: int = 20
    """Independent data sets (the figure shows trial 0; the summary averages all)."""
    n: int = 200
    """Training pairs."""
    n_test: int = 1000
    """Test pairs for the held-out errors."""
    grid: int = 61
    """Grid points per axis of the density images."""
    n_restarts: int = 3
    """SCE random restarts."""
    datasets: tuple[str, ...] = DATASETS
    """Which data sets to run."""
    methods: tuple[str, ...] = METHODS + OUTSIDE
    """Methods scored; the book's two are always fitted (the figure draws them)."""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=1, n=60, n_test=100, grid=15, n_restarts=1)


def make_data(dataset: str, n: int, rng: np.random.Generator):
    """``(x (n, 5), y (n, 1))``."""
    x = rng.standard_normal((n, 5))
    x1 = x[:, 0]
    if dataset == "bimodal":
        y = x1 + np.where(rng.random(n) < 0.5, 1.0, -1.0) + 0.2 * rng.standard_normal(n)
    elif dataset == "heteroscedastic":
        y = np.sin(2.0 * x1) + (0.05 + 0.3 * np.abs(x1)) * rng.standard_normal(n)
    else:
        raise ValueError(f"dataset must be one of {DATASETS}, got {dataset!r}")
    return x, y[:, None]


def true_density(dataset: str, x1: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``p(y | x)``, which depends on ``x1`` only."""
    if dataset == "bimodal":
        return 0.5 * (stats.norm.pdf(y, x1 + 1.0, 0.2) + stats.norm.pdf(y, x1 - 1.0, 0.2))
    return stats.norm.pdf(y, np.sin(2.0 * x1), 0.05 + 0.3 * np.abs(x1))


def _grid(config: Config, dataset: str):
    x1 = np.linspace(-2.5, 2.5, config.grid)
    y = (
        np.linspace(-4.0, 4.0, config.grid)
        if dataset == "bimodal"
        else np.linspace(-2.5, 2.5, config.grid)
    )
    return x1, y


def _methods(config: Config) -> tuple[str, ...]:
    """The book's two, then the requested outside ones that can run here."""
    unknown = [m for m in config.methods if m not in LABELS]
    if unknown:
        raise ValueError(f"unknown methods {unknown}; choose from {list(LABELS)}")
    extra = [m for m in OUTSIDE if m in config.methods]
    if "smkde" in extra:
        try:
            import statsmodels  # noqa: F401
        except ImportError:
            extra.remove("smkde")
    return METHODS + tuple(extra)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Every data set from its own stream; ``progress(done, total)`` after each."""
    streams = np.random.SeedSequence(seed).spawn(len(config.datasets))
    methods = _methods(config)
    out: dict = {}
    for dataset, ss in zip(config.datasets, streams, strict=True):
        rng = np.random.default_rng(ss)
        x, y = make_data(dataset, config.n, rng)
        x_te, y_te = make_data(dataset, config.n_test, rng)
        fit_seed = int(rng.integers(2**32))
        models = {
            "lscde": ReducedDensity(None, LSCDE(random_state=fit_seed)).fit(x, y),
            "sce_lscde": ReducedDensity(
                SCEReducer(n_components=1, n_restarts=config.n_restarts, random_state=fit_seed),
                LSCDE(random_state=fit_seed),
            ).fit(x, y),
        }
        if "sir_lscde" in methods:
            models["sir_lscde"] = ReducedDensity(
                SIRReducer(n_components=1, random_state=fit_seed), LSCDE(random_state=fit_seed)
            ).fit(x, y)
        if "smkde" in methods:
            from statrl_drake.density.peers import StatsmodelsConditionalKDE

            models["smkde"] = StatsmodelsConditionalKDE().fit(x, y)
        g1, gy = _grid(config, dataset)
        X1, YY = np.meshgrid(g1, gy, indexing="ij")
        xq = np.zeros((X1.size, 5))
        xq[:, 0] = X1.ravel()
        entry = {
            "cde_error": {m: models[m].cde_error(x_te, y_te) for m in methods},
            "test_loglik": {m: float(np.mean(models[m].log_density(x_te, y_te))) for m in methods},
            "dr_error": subspace_error(models["sce_lscde"].reducer_.subspace_, np.eye(5)[:1]),
            "sir_dr_error": (
                subspace_error(models["sir_lscde"].reducer_.subspace_, np.eye(5)[:1])
                if "sir_lscde" in models
                else None
            ),
            "true_cde_error": float(
                0.5 * _true_sq_integral(dataset, x_te[:, 0])
                - np.mean(true_density(dataset, x_te[:, 0], y_te[:, 0]))
            ),
            "x1": x[:, 0].tolist(),
            "y": y[:, 0].tolist(),
            "density": {
                m: np.exp(models[m].log_density(xq, YY.reshape(-1, 1))).reshape(X1.shape).tolist()
                for m in METHODS
            },
        }
        out[dataset] = entry
        if progress is not None:
            progress(len(out), len(config.datasets))
    return out


def _true_sq_integral(dataset: str, x1: np.ndarray) -> float:
    """``mean_i ∫ p(y|x_i)^2 dy`` in closed form (Gaussian products)."""
    if dataset == "bimodal":
        s = 0.2
        same = 1.0 / (2.0 * np.sqrt(np.pi) * s)
        cross = stats.norm.pdf(2.0, 0.0, np.sqrt(2.0) * s)
        return float(0.25 * (2.0 * same + 2.0 * cross))
    s = 0.05 + 0.3 * np.abs(x1)
    return float(np.mean(1.0 / (2.0 * np.sqrt(np.pi) * s)))


def _mean_se(values) -> dict:
    mean, se = mean_se(values)
    return {"mean": mean, "se": se}


def summarize(config: Config, trials: list[dict]) -> dict:
    summary: dict = {"book_claim": BOOK_CLAIM, "n": config.n}
    for dataset in config.datasets:
        rows = [t[dataset] for t in trials]
        scored = [m for m in LABELS if all(m in r["cde_error"] for r in rows)]
        summary[dataset] = {
            "cde_error": {m: _mean_se([r["cde_error"][m] for r in rows]) for m in scored},
            "test_loglik": {m: _mean_se([r["test_loglik"][m] for r in rows]) for m in scored},
            "cde_error_true_density": _mean_se([r["true_cde_error"] for r in rows]),
            "sce_dr_error": _mean_se([r["dr_error"] for r in rows]),
            "sce_better_fraction": float(
                np.mean([r["cde_error"]["sce_lscde"] < r["cde_error"]["lscde"] for r in rows])
            ),
        }
        if all(r.get("sir_dr_error") is not None for r in rows):
            summary[dataset]["sir_dr_error"] = _mean_se([r["sir_dr_error"] for r in rows])
    return summary


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    from matplotlib.colors import PowerNorm

    cols = list(config.datasets)
    fig, axes = pyplot().subplots(len(cols), 3, figsize=(13.0, 3.8 * len(cols)), squeeze=False)
    for r, dataset in enumerate(cols):
        t0 = trials[0][dataset]
        g1, gy = _grid(config, dataset)
        X1, YY = np.meshgrid(g1, gy, indexing="ij")
        images = {"true": true_density(dataset, X1, YY)} | {
            m: np.asarray(t0["density"][m]) for m in METHODS
        }
        titles = {"true": "true p(y|x)"} | {
            m: f"{LABELS[m]}: error {summary[dataset]['cde_error'][m]['mean']:.3f}" for m in METHODS
        }
        others = [m for m in OUTSIDE if m in summary[dataset]["cde_error"]]
        if others:
            titles["true"] += "\n" + ", ".join(
                f"{LABELS[m]} {summary[dataset]['cde_error'][m]['mean']:.3f}" for m in others
            )
        # Square-root colour scale capped at the true density's 99th percentile, so the
        # narrow peak of the heteroscedastic set does not wash out the rest.
        norm = PowerNorm(0.5, vmin=0.0, vmax=float(np.quantile(images["true"], 0.99)))
        for c, key in enumerate(("true", *METHODS)):
            ax = axes[r, c]
            ax.pcolormesh(g1, gy, images[key].T, shading="auto", cmap="Greys", norm=norm)
            ax.scatter(t0["x1"], t0["y"], s=4, c="tab:red", alpha=0.6)
            ax.set_xlim(g1[0], g1[-1])
            ax.set_ylim(gy[0], gy[-1])
            ax.set_title(f"{dataset}: {titles[key]}", fontsize=9)
            ax.set_xlabel("x1  (x2..x5 = 0)")
            ax.set_ylabel("y")
    fig.suptitle(
        f"Figure 11.1 (trial 0 shown; errors: mean held-out CDE error over {len(trials)} runs)"
    )
    return [save_figure(fig, pathlib.Path(out_dir) / "fig11_1.png", dpi=110)]
