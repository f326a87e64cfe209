"""Why plain LSCDE is weaker than Table 11.1's: one hypothesis per variant, measured.

Run
``python -m statrl_drake.experiments.bench.study_lscde [--splits K --rows housing,concrete,...]``.
Every variant is plain LSCDE (no reduction) fitted to the same splits, so the differences
are the variant's alone:

- rows ``housing``, ``auto_mpg``, ``concrete``: Table 11.1's protocol
  (:func:`statrl_drake.experiments._ch11_methods.evaluate_split`'s split and
  standardisation, the book's ``n``,
  all other samples held out), error and log-likelihood in unit-range units;
- rows ``fig11_2a``, ``fig11_2b``: §11.3.1's artificial data (5 inputs ``N(0, I)``,
  ``y = x1 + x1^2 + x1^3 + e`` and ``y = x1^2 + x2^2 + e``, ``e ~ N(0, 1/16)``), n = 100
  (``--n-synthetic``),
  1,000 test samples, in ``y``'s own units; the true conditional density is known, so the
  oracle's expected error ``-1 / (4 sqrt(pi) 0.25) = -0.564`` and log-likelihood
  ``-log(0.25 sqrt(2 pi)) - 1/2 = -0.03`` are the floor and the ceiling;
- rows ``joints2``, ``joints4``, ``joints9``: Table 11.2's humanoid transitions
  (:func:`statrl_drake.experiments._ch11_data.collect_humanoid`, 500 / 1,000 / 1,500
  transitions of which 100 / 200 / 500 fitted), error and log-likelihood in unit-range units;
- row ``bimodal``: 2 inputs ``U[-2, 2]``, ``y = sin(2 x1) +- 0.8`` (equal weights)
  ``+ N(0, 0.15^2)``; oracle log-likelihood and error computed from the true mixture.

The variants: ``default`` (one width, held-out log-loss, 100 centres, the package's grids,
standardised); ``squared`` (the book's squared-loss CV); ``separate`` (own widths for ``x``
and ``y``) and ``separate_squared``; ``centres50`` and ``centres_all`` (``B`` = 50 or
every training sample, the book's ``B = M``), ``centres_all_squared``,
``centres_all_separate``; ``grid_wide`` (widths ``median x logspace(-2, 0.5, 11)``, ridge
``logspace(-4, 1, 11)``); ``grid_absolute`` (widths ``logspace(-1.5, 1.5, 9)`` in
standardised units, not relative to the median distance); ``raw_units``
(``standardize=False``); and outside references: eps-KDE (default: ``cv_loss="auto"`` with
the ties floor; ``eps_kde_squared``: squared-loss CV with the floor; ``eps_kde_kl``:
log-likelihood CV; ``eps_kde_bare``: squared-loss CV, no floor), statsmodels'
``KDEMultivariateConditional`` with ``bw="cv_ml"`` (when installed) and ``lscde_ard``.

Prints one markdown table per measure (mean over splits, with the standard error) and the
mean fit time. One process, one BLAS thread.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from statrl_drake.experiments import _ch11_data, _ch11_report, stats
from threadpoolctl import threadpool_limits

from statrl_drake.density import LSCDE, EpsNeighbourKDE
from statrl_drake.density.kernels import sq_dist

VARIANTS = {
    "default": {},
    "squared": {"cv_loss": "squared"},
    "separate": {"widths": "separate"},
    "separate_squared": {"widths": "separate", "cv_loss": "squared"},
    "centres50": {"n_centers": 50},
    "centres_all": {"n_centers": 10**6},
    "centres_all_squared": {"n_centers": 10**6, "cv_loss": "squared"},
    "centres_all_separate": {"n_centers": 10**6, "widths": "separate"},
    "grid_wide": "wide",
    "grid_absolute": {"sigmas": np.logspace(-1.5, 1.5, 9)},
    "raw_units": {"standardize": False},
}
PEERS = ("eps_kde", "eps_kde_squared", "eps_kde_kl", "eps_kde_bare", "statsmodels", "lscde_ard")
"""Outside references; ``lscde_ard``: LSCDE (no standardisation of its own) on the inputs
divided by statsmodels' per-coordinate ``cv_ml`` bandwidths, i.e. LSCDE with the peer's
relevance weighting of the inputs (a diagnostic, not a method)."""
SYNTHETIC = ("fig11_2a", "fig11_2b", "bimodal")
HUMANOID = {"joints2": (2, 500, 100), "joints4": (4, 1000, 200), "joints9": (9, 1500, 500)}
"""Table 11.2's rows: joints, transitions collected, of which fitted (as ``table11_2``)."""


def synthetic(name: str, n: int, rng: np.random.Generator):
    """``(X, Y, log p(y|x))`` of an artificial row (the density is known)."""
    if name in ("fig11_2a", "fig11_2b"):
        x = rng.standard_normal((n, 5))
        f = x[:, 0] + x[:, 0] ** 2 + x[:, 0] ** 3 if name == "fig11_2a" else (x[:, :2] ** 2).sum(1)
        y = f + 0.25 * rng.standard_normal(n)
        logp = -0.5 * ((y - f) / 0.25) ** 2 - np.log(0.25 * np.sqrt(2 * np.pi))
        return x, y[:, None], logp
    x = rng.uniform(-2, 2, size=(n, 2))
    m = np.sin(2 * x[:, 0])
    sign = np.where(rng.random(n) < 0.5, 1.0, -1.0)
    y = m + 0.8 * sign + 0.15 * rng.standard_normal(n)
    comp = [-0.5 * ((y - m - s) / 0.15) ** 2 for s in (0.8, -0.8)]
    logp = np.logaddexp(*comp) + np.log(0.5) - np.log(0.15 * np.sqrt(2 * np.pi))
    return x, y[:, None], logp


def oracle(name: str) -> tuple[float, float]:
    """The true density's expected error ``-1/2 E ∫p^2 dy`` and log-likelihood (Monte Carlo)."""
    rng = np.random.default_rng(123)
    _, _, logp = synthetic(name, 200_000, rng)
    if name == "bimodal":
        # ∫p^2 for a two-component equal mixture with separated means (overlap negligible
        # at 1.6 / (0.15 sqrt 2) = 7.5 deviations): 2 * 0.25 / (2 sqrt(pi) 0.15)
        sq = 0.5 / (2 * np.sqrt(np.pi) * 0.15)
    else:
        sq = 1 / (2 * np.sqrt(np.pi) * 0.25)
    return -0.5 * sq, float(logp.mean())


def make(variant: str, seed: int, Xtr, Ytr):
    if variant == "eps_kde":
        return EpsNeighbourKDE(random_state=seed)
    if variant == "eps_kde_squared":
        return EpsNeighbourKDE(random_state=seed, cv_loss="squared")
    if variant == "eps_kde_kl":
        return EpsNeighbourKDE(random_state=seed, cv_loss="kl")
    if variant == "eps_kde_bare":
        return EpsNeighbourKDE(random_state=seed, h_floor=None, cv_loss="squared")
    if variant in ("statsmodels", "lscde_ard"):
        from statrl_drake.density.peers import StatsmodelsConditionalKDE

        peer = StatsmodelsConditionalKDE()
        return peer if variant == "statsmodels" else _ArdLSCDE(peer, seed)
    options = VARIANTS[variant]
    if options == "wide":
        z = np.hstack([Xtr, Ytr])[:100]
        d = np.sqrt(sq_dist(z, z)[np.triu_indices(len(z), 1)])
        options = {
            "sigmas": np.median(d) * np.logspace(-2, 0.5, 11),
            "lams": np.logspace(-4, 1, 11),
        }
    return LSCDE(random_state=seed, **options)


class _ArdLSCDE:
    """LSCDE on ``x / h_x`` with ``h_x`` statsmodels' ``cv_ml`` input bandwidths."""

    def __init__(self, peer, seed: int) -> None:
        self.peer, self.seed = peer, seed

    def fit(self, X, Y):
        self.peer.fit(X, Y)
        self.scale_ = self.peer.x_scale_ * self.peer.bw_x_
        self.lscde_ = LSCDE(standardize=False, random_state=self.seed)
        self.lscde_.fit((X - self.peer.x_mean_) / self.scale_, Y)
        return self

    def _x(self, X):
        return (X - self.peer.x_mean_) / self.scale_

    def cde_error(self, X, Y):
        return self.lscde_.cde_error(self._x(X), Y)

    def log_density(self, X, Y):
        return self.lscde_.log_density(self._x(X), Y)


def run_row(row: str, n_splits: int, variants, root_seed: int = 0, n_synthetic: int = 100):
    """``{variant: [(error, loglik, seconds, widths)]}`` over the splits."""
    out = {v: [] for v in variants}
    for split in range(n_splits):
        rng = np.random.default_rng([root_seed, split, sum(map(ord, row))])
        if row in SYNTHETIC:
            X, Y, _ = synthetic(row, n_synthetic, rng)
            Xte, Yte, _ = synthetic(row, 1000, rng)
            to_unit, log_to_unit = 1.0, 0.0
            raw = (X, Y, Xte, Yte)
            std = raw
        else:
            if row in HUMANOID:
                joints, n_samples, n_train = HUMANOID[row]
                Xall, Yall = _ch11_data.collect_humanoid(joints, n_samples, 10, rng)
            else:
                Xall, Yall = _ch11_data.load_uci(row)
                n_train = _ch11_data.UCI[row].n_train
            perm = rng.permutation(len(Xall))
            tr, te = perm[:n_train], perm[n_train:]
            xm, xs = Xall[tr].mean(0), Xall[tr].std(0)
            ym, ys = Yall[tr].mean(0), Yall[tr].std(0)
            xs, ys = np.where(xs > 0, xs, 1), np.where(ys > 0, ys, 1)
            Xs, Ys = (Xall - xm) / xs, (Yall - ym) / ys
            std = (Xs[tr], Ys[tr], Xs[te], Ys[te])
            raw = (Xall[tr], Yall[tr], Xall[te], Yall[te])
            y_range = np.ptp(Yall, axis=0)
            to_unit = float(np.prod(y_range / ys))
            log_to_unit = float(np.sum(np.log(y_range / ys)))
        for v in variants:
            if v == "raw_units" and row not in SYNTHETIC:
                Xtr, Ytr, Xte_, Yte_ = raw
                unit, log_unit = (
                    float(np.prod(np.ptp(Yall, axis=0))),
                    float(np.sum(np.log(np.ptp(Yall, axis=0)))),
                )
            else:
                Xtr, Ytr, Xte_, Yte_ = std
                unit, log_unit = to_unit, log_to_unit
            t0 = time.perf_counter()
            try:
                model = make(v, split, Xtr, Ytr).fit(Xtr, Ytr)
                err = float(model.cde_error(Xte_, Yte_)) * unit
                ll = float(np.mean(model.log_density(Xte_, Yte_))) + log_unit
                widths = (getattr(model, "sigma_", np.nan), getattr(model, "sigma_y_", np.nan))
            except Exception as exc:  # noqa: BLE001 - a study records what failed
                err, ll, widths = np.nan, np.nan, (np.nan, np.nan)
                print(f"  {row} {v} split {split}: {type(exc).__name__}: {exc}", flush=True)
            out[v].append((err, ll, time.perf_counter() - t0, widths))
            print(
                f"  {row} split {split} {v}: error {err:.3f} loglik {ll:.3f} "
                f"{out[v][-1][2]:.1f} s widths {widths[0]:.3g} {widths[1]:.3g}",
                flush=True,
            )
    return out


def _cell(values) -> str:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "-"
    mean, se = stats.mean_se(v)
    return f"{mean:.2f}({se:.2f})"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--splits", type=int, default=5)
    parser.add_argument("--rows", default="housing,auto_mpg,concrete,fig11_2a,fig11_2b,bimodal")
    parser.add_argument("--variants", default=",".join(list(VARIANTS) + list(PEERS)))
    parser.add_argument(
        "--n-synthetic", type=int, default=100, help="training n of artificial rows"
    )
    args = parser.parse_args(argv)
    rows = [r for r in args.rows.split(",") if r]
    variants = [v for v in args.variants.split(",") if v]
    results = {}
    with threadpool_limits(1):
        for row in rows:
            results[row] = run_row(row, args.splits, variants, n_synthetic=args.n_synthetic)
    for k, title in ((0, "held-out error (Table 11.1's criterion, lower is better)"),
                     (1, "held-out log-likelihood (higher is better)"),
                     (2, "fit seconds")):  # fmt: skip
        print(f"\n### {title}, {args.splits} splits\n")
        print("| variant | " + " | ".join(rows) + " |")
        print("|---|" + "---|" * len(rows))
        for v in variants:
            print(
                f"| {v} | "
                + " | ".join(_cell([r[k] for r in results[row][v]]) for row in rows)
                + " |"
            )
        if k < 2:
            cells = []
            for row in rows:
                if row in SYNTHETIC:
                    cells.append(f"{oracle(row)[k]:.2f}")
                else:
                    book = _ch11_report.BOOK_TABLE_11_1[row]
                    cells.append(f"{book[3]['none_lscde'][0] * book[2]:.2f}" if k == 0 else "-")
            print("| oracle / book | " + " | ".join(cells) + " |")
    print("\n### chosen widths (mean sigma, sigma_y in standardised units)\n")
    for row in rows:
        for v in ("default", "separate", "separate_squared", "squared"):
            if v in variants:
                w = np.array([r[3] for r in results[row][v]], dtype=float)
                print(
                    f"{row} {v}: sigma {np.nanmean(w[:, 0]):.3f} sigma_y {np.nanmean(w[:, 1]):.3f}"
                )


if __name__ == "__main__":
    main()
