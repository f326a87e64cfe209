"""Wall time of an LSCDE fit (book §10.1.3) at the 9-joint humanoid's size, and of GP regression.

Run ``python -m statrl_drake.experiments.bench.bench_lscde``. Synthetic transitions with the
dimensions
of §11.3.2's 9-joint case (27 inputs -> 18 outputs): ``x ~ N(0, I)``, ``y = tanh(x W)`` plus
§11.3.2's bimodal noise (N(0, .034^2) w.p. .6, N(-.087, .034^2) w.p. .4) per coordinate.

It prints, measured in the same run:

- the full ``LSCDE.fit`` with K-fold cross-validation over a ``sigmas x lams`` grid
  (default 9 x 9, 5 folds; log-loss CV) and with a fixed ``(sigma, lam)``, against the
  targets: the CV fit within 5 x (one Gram product) per sigma candidate, the fixed fit
  within 2 x one Gram product, and how many B x B Cholesky factorisations the CV needed;
- its building blocks at the same size: the centres' kernel Gram product
  ``K_x^T K_x`` (n x B -> B x B), one ``eigh`` of the B x B matrix ``U-hat`` and one
  held-out criterion evaluation, and for comparison one Cholesky solve of
  ``(U-hat + lam I) alpha = h-hat`` (the eigen path pays off once there are more ``lam``
  values than the eigh costs in Cholesky solves);
- ``GaussianProcessModel.fit`` on the same data (evidence maximised on a subsample).

The defaults are the brief's 5,000 samples and 5,000 centres; ``--n`` and ``--centers``
shrink them. Per ``(sigma, fold)`` the CV fit factorises ``U-hat + lam I`` for the middle
``lam`` and reaches the others by preconditioned CG (B >= 1000; a ``lam`` where CG is slow
gets its own factorisation), so it does about ``len(sigmas) x folds`` factorisations
instead of ``len(sigmas) x folds x len(lams)``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.density import LSCDE, GaussianProcessModel, lscde
from statrl_drake.density.lscde import (
    log_mixture_weights,
    mixture_criterion,
    sq_dist,
)


def humanoid_like(n: int, dx: int, dy: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic (s, a) -> s' data with §11.3.2's bimodal Gaussian noise."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, dx))
    w = rng.standard_normal((dx, dy)) / np.sqrt(dx)
    shift = np.where(rng.random((n, dy)) < 0.6, 0.0, -0.087)
    return x, np.tanh(x @ w) + shift + 0.034 * rng.standard_normal((n, dy))


def timed(fn) -> tuple[float, object]:
    """CPU seconds of ``fn()`` (this process; BLAS runs on one thread): on a shared machine
    the wall time of the same factorisation varied 10x between calls, its CPU time little."""
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def blocks(x: np.ndarray, y: np.ndarray, b: int, sigma: float, n_folds: int) -> dict:
    """Times of the dominant pieces of one LSCDE fit, at the fit's own sizes."""
    rng = np.random.default_rng(0)
    xs = (x - x.mean(0)) / x.std(0)
    ys = (y - y.mean(0)) / y.std(0)
    idx = rng.choice(len(x), size=b, replace=False)
    kx = np.exp(-sq_dist(xs, xs[idx]) / (2 * sigma**2))
    t_gram, gram = timed(lambda: kx.T @ kx)
    u = gram / len(x) * np.exp(-sq_dist(ys[idx], ys[idx]) / (4 * sigma**2))
    t_eigh, _ = timed(lambda: np.linalg.eigh(u))
    # the alternative to one eigh per sigma: one Cholesky solve per lam
    h = kx[:, 0] @ kx / len(x)
    t_chol, _ = timed(lambda: cho_solve(cho_factor(u + 0.1 * np.eye(b)), h))
    n_te = len(x) // n_folds
    log_w = log_mixture_weights(np.log(kx[:n_te] + 1e-300), np.zeros(b))
    t_crit, _ = timed(lambda: mixture_criterion(log_w, ys[idx], ys[:n_te], sigma))
    return {
        "gram": t_gram,
        "eigh": t_eigh,
        "Cholesky solve (one lam)": t_chol,
        "criterion (all centres active)": t_crit,
    }


def default_sigmas(x: np.ndarray, y: np.ndarray, b: int, k: int) -> np.ndarray:
    """LSCDE's default grid rule, with ``k`` points: median joint distance x logspace."""
    z = np.hstack([(x - x.mean(0)) / x.std(0), (y - y.mean(0)) / y.std(0)])[:b]
    med = np.sqrt(np.median(sq_dist(z, z)[np.triu_indices(len(z), 1)]))
    return med * np.logspace(-1.5, 0.0, k)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=5000)
    p.add_argument("--centers", type=int, default=5000)
    p.add_argument("--dx", type=int, default=27)
    p.add_argument("--dy", type=int, default=18)
    p.add_argument("--grid", type=int, default=9, help="grid side: grid x grid (sigma, lam)")
    p.add_argument("--folds", type=int, default=5)
    p.add_argument("--skip-cv", action="store_true", help="only the fixed-(sigma, lam) fit")
    p.add_argument("--skip-gp", action="store_true")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="BLAS threads (0: library default); on this shared 2-core machine the default "
        "of 2 threads thrashes against the other job, 1 is faster",
    )
    args = p.parse_args(argv)
    with threadpool_limits(args.threads or None):
        run(args)


def run(args: argparse.Namespace) -> None:

    x, y = humanoid_like(args.n, args.dx, args.dy)
    blas = [(d["internal_api"], d["num_threads"]) for d in threadpool_info()]
    print(f"n={args.n} B={args.centers} dims {args.dx}->{args.dy}; BLAS {blas}; CPU seconds")

    t_fix, est = timed(
        lambda: LSCDE(n_centers=args.centers, sigma=3.0, lam=0.1, random_state=0).fit(x, y)
    )
    print(f"LSCDE fit, fixed (sigma, lam)            {t_fix:9.2f} s")
    parts = blocks(x, y, args.centers, est.sigma_, args.folds)
    for name, t in parts.items():
        print(f"  one {name:<36} {t:9.2f} s")
    ratio = t_fix / parts["gram"]
    print(
        f"  fit / Gram product                     {ratio:9.1f} x  "
        f"(target <= 2: {'met' if ratio <= 2 else 'NOT met'})"
    )

    if not args.skip_cv:
        lams = np.logspace(-3, 1, args.grid)
        sigmas = default_sigmas(x, y, args.centers, args.grid)
        est = LSCDE(args.centers, sigmas=sigmas, lams=lams, n_folds=args.folds, random_state=0)
        factorisations = []
        real = lscde.cho_factor
        lscde.cho_factor = lambda *a, **k: factorisations.append(1) or real(*a, **k)
        try:
            t_cv, est = timed(lambda: est.fit(x, y))
        finally:
            lscde.cho_factor = real
        print(
            f"LSCDE fit, {args.folds}-fold CV over {args.grid}x{args.grid}       "
            f"{t_cv:9.2f} s  (sigma={est.sigma_:.3g}, lam={est.lam_:.3g}, "
            f"{int((est.alpha_ > 0).sum())} active centres)"
        )
        per_sigma = t_cv / (args.grid * parts["gram"])
        print(
            f"  CV fit / (sigmas x one Gram product)   {per_sigma:9.1f} x  "
            f"(target <= 5: {'met' if per_sigma <= 5 else 'NOT met'})"
        )
        n_fact = len(factorisations)
        direct = args.grid * args.folds * args.grid + 1
        print(
            f"  B x B Cholesky factorisations          {n_fact:9d}    "
            f"(one per (sigma, fold, lam) and the final fit: {direct})"
        )
        # per sigma: fold Grams summing to one full Gram, one factorisation per fold; then
        # the final fit (a Gram and a factorisation)
        chol = parts["Cholesky solve (one lam)"]
        floor = (args.grid + 1) * parts["gram"] + n_fact * chol
        print(
            f"  its Grams and factorisations alone     {floor:9.2f} s  "
            f"({floor / (args.grid * parts['gram']):.1f} x per sigma; the rest: kernels, "
            "CG iterations, held-out criteria)"
        )

    if not args.skip_gp:
        t_gp, gp = timed(lambda: GaussianProcessModel(random_state=0).fit(x, y))
        print(
            f"GP fit (evidence on <= 1000 samples, {args.dy} outputs) {t_gp:9.2f} s "
            f"(LSCDE fixed / GP = {t_fix / t_gp:.2f})"
        )


if __name__ == "__main__":
    main()
