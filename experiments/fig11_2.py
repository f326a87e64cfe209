"""Figure 11.2: SCE vs SMI dimension reduction on two artificial data sets (book §11.3.1).

Inputs ``x ~ N(0, I_5)``, noise ``eps ~ N(0, (1/4)^2)`` and

    (a) y = x1 + x1^2 + x1^3 + eps      (true subspace e_1)
    (b) y = x1^2 + x2^2 + eps           (true subspace span(e_1, e_2))

For every training size ``n`` a trial draws ``n`` training and ``n' = 1000`` test pairs,
fits the SCE and SMI reducers with the true ``d_z`` (the figure compares subspaces of the
right dimension, so we give it; Table 11.2 is where ``d_z`` is cross-validated), and
records

- ``Error_DR = ||W-hat^T W-hat - W*^T W*||_F`` (top row), with ``W-hat`` the reducer's
  subspace in the original input coordinates;
- the held-out CDE error ``1/(2n') sum ∫ p-hat(y|x~_i)^2 dy - 1/n' sum p-hat(y~_i|x~_i)``
  (rows 3 and 4) of LSCDE and eps-KDE after SCE, after SMI, with no reduction and on the
  true subspace (LSCDE*, eps-KDE*). One reducer fit serves both estimators.

The 2nd row's histograms are of ``y`` of the largest training sample of every trial.
Book's claims: SCE and SMI reduce similarly on (a); SCE clearly better on (b), whose ``p(y)``
is sharply peaked; LSCDE beats eps-KDE; SCE-LSCDE close to LSCDE* on both.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.stats import mean_se

from statrl_drake.density import make_estimator
from statrl_drake.reduction import (
    FixedProjection,
    ReducedDensity,
    SCEReducer,
    SMIReducer,
    subspace_error,
)

NAME = "fig11_2"
REPRODUCES = "Figure 11.2: SCE vs SMI dimension reduction and CDE error on artificial data"

DATASETS = ("a", "b")
TRUE_DIMS = {"a": 1, "b": 2}
DATASET_LABELS = {"a": "(a) y = x1 + x1^2 + x1^3 + eps", "b": "(b) y = x1^2 + x2^2 + eps"}
REDUCTIONS = ("sce", "smi", "none", "true")
ESTIMATORS = ("lscde", "kde")
LABELS = {
    ("sce", "lscde"): "SCE-LSCDE",
    ("smi", "lscde"): "SMI-LSCDE",
    ("none", "lscde"): "LSCDE",
    ("true", "lscde"): "LSCDE*",
    ("sce", "kde"): "SCE-eps-KDE",
    ("smi", "kde"): "SMI-eps-KDE",
    ("none", "kde"): "eps-KDE",
    ("true", "kde"): "eps-KDE*",
}
BOOK_CLAIM = (
    "Error_DR: SCE and SMI similar on (a), SCE clearly better than SMI on (b). CDE error: "
    "LSCDE better than eps-KDE overall; on (a) SCE-LSCDE ~ SMI-LSCDE << LSCDE, ~ LSCDE*; "
    "on (b) SCE-LSCDE better than SMI-LSCDE and LSCDE, ~ LSCDE*."
)


@dataclass
class Config:
    """Settings of Figure 11.2 (defaults: the book's protocol where it gives one)."""

    n_trials: int = 20
    """Runs (the book: 20)."""
    sample_sizes: tuple[int, ...] = (50, 100, 200, 300, 400)
    """Training sizes n (the book's axis runs up to the 400 of its histograms)."""
    n_test: int = 1000
    """Test pairs n' for the CDE error (the book: 1000)."""
    noise_sd: float = 0.25
    """Standard deviation of eps."""
    n_restarts: int = 3
    """Random initial projections per reducer fit (not in the book; our choice)."""
    cv_every: int = 5
    """Cross-validate (sigma, lambda) every this many updates (not in the book)."""
    max_iter: int = 50
    """Cap on geodesic updates per restart."""
    datasets: tuple[str, ...] = DATASETS
    """Which data sets to run."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, sample_sizes=(40,), n_test=100, n_restarts=1, max_iter=3
        )


def make_data(dataset: str, n: int, noise_sd: float, rng: np.random.Generator):
    """``(x (n, 5), y (n, 1))`` of data set ``"a"`` or ``"b"``."""
    x = rng.standard_normal((n, 5))
    eps = noise_sd * rng.standard_normal(n)
    if dataset == "a":
        y = x[:, 0] + x[:, 0] ** 2 + x[:, 0] ** 3 + eps
    elif dataset == "b":
        y = x[:, 0] ** 2 + x[:, 1] ** 2 + eps
    else:
        raise ValueError(f"dataset must be 'a' or 'b', got {dataset!r}")
    return x, y[:, None]


def _estimator(name: str, seed: int):
    return make_estimator("lscde" if name == "lscde" else "eps_kde", random_state=seed)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Every data set from its own stream; ``progress(done, total)`` after each sample size
    of each data set."""
    streams = np.random.SeedSequence(seed).spawn(len(config.datasets))
    total, done = len(config.datasets) * len(config.sample_sizes), 0
    out: dict = {}
    for dataset, ss in zip(config.datasets, streams, strict=True):
        rng = np.random.default_rng(ss)
        d_true = TRUE_DIMS[dataset]
        W_true = np.eye(5)[:d_true]
        dr = {"sce": [], "smi": []}
        cde = {f"{r}_{e}": [] for r in REDUCTIONS for e in ESTIMATORS}
        y_hist = None
        for n in config.sample_sizes:
            x, y = make_data(dataset, n, config.noise_sd, rng)
            x_te, y_te = make_data(dataset, config.n_test, config.noise_sd, rng)
            fit_seed = int(rng.integers(2**32))
            kw = dict(
                n_components=d_true,
                n_restarts=config.n_restarts,
                cv_every=config.cv_every,
                max_iter=config.max_iter,
                random_state=fit_seed,
            )
            reducers = {
                "sce": SCEReducer(**kw).fit(x, y),
                "smi": SMIReducer(**kw).fit(x, y),
                "none": FixedProjection().fit(x, y),
                "true": FixedProjection(W_true).fit(x, y),
            }
            for r in ("sce", "smi"):
                dr[r].append(subspace_error(reducers[r].subspace_, W_true))
            for r, red in reducers.items():
                for e in ESTIMATORS:
                    model = ReducedDensity(red, _estimator(e, fit_seed), prefit=True).fit(x, y)
                    cde[f"{r}_{e}"].append(model.cde_error(x_te, y_te))
            y_hist = y[:, 0]
            done += 1
            if progress is not None:
                progress(done, total)
        out[dataset] = {"dr_error": dr, "cde_error": cde, "y": y_hist.tolist()}
    return out


def _mean_se(values) -> tuple[list, list]:
    mean, se = mean_se(values)
    return mean.tolist(), se.tolist()


def summarize(config: Config, trials: list[dict]) -> dict:
    summary: dict = {"sample_sizes": list(config.sample_sizes), "book_claim": BOOK_CLAIM}
    for dataset in config.datasets:
        entry: dict = {"dr_error": {}, "cde_error": {}}
        for r in ("sce", "smi"):
            m, s = _mean_se([t[dataset]["dr_error"][r] for t in trials])
            entry["dr_error"][r] = {"mean": m, "se": s}
        # Paired difference SMI - SCE (> 0: SCE better), per sample size.
        diff = [
            np.subtract(t[dataset]["dr_error"]["smi"], t[dataset]["dr_error"]["sce"])
            for t in trials
        ]
        m, s = _mean_se(diff)
        entry["dr_error_smi_minus_sce"] = {"mean": m, "se": s}
        for key in trials[0][dataset]["cde_error"]:
            m, s = _mean_se([t[dataset]["cde_error"][key] for t in trials])
            entry["cde_error"][key] = {"mean": m, "se": s}
        summary[dataset] = entry
    return summary


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    cols = list(config.datasets)
    fig, axes = plt.subplots(4, len(cols), figsize=(5.0 * len(cols), 13.0), squeeze=False)
    n = np.array(summary["sample_sizes"])
    for c, dataset in enumerate(cols):
        entry = summary[dataset]
        ax = axes[0, c]
        for r, label in (("sce", "SCE"), ("smi", "SMI")):
            stats.errorbar(
                ax, n, entry["dr_error"][r]["mean"], entry["dr_error"][r]["se"], label=label
            )
        ax.set_title(DATASET_LABELS[dataset], fontsize=10)
        ax.set_xlabel("sample size n")
        ax.set_ylabel("Error_DR")
        ax.legend(fontsize=8)
        ax = axes[1, c]
        ys = np.concatenate([t[dataset]["y"] for t in trials])
        ax.hist(ys, bins=40, density=True, color="0.5")
        ax.set_xlabel(f"y (n = {n[-1]}, {len(trials)} runs pooled)")
        ax.set_ylabel("density")
        for row, est in ((2, "lscde"), (3, "kde")):
            ax = axes[row, c]
            for r in REDUCTIONS:
                key = f"{r}_{est}"
                stats.errorbar(
                    ax,
                    n,
                    entry["cde_error"][key]["mean"],
                    entry["cde_error"][key]["se"],
                    label=LABELS[(r, est)],
                    ls=":" if r == "true" else "-",
                )
            ax.set_xlabel("sample size n")
            ax.set_ylabel("Error_CDE")
            ax.legend(fontsize=8)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle(f"Figure 11.2 ({len(trials)} runs; mean and standard error)")
    path = pathlib.Path(out_dir) / "fig11_2.png"
    stats.save_figure(fig, path, dpi=110)
    return [path]
