"""CPU time of an LSCDE fit (book §10.1.3) at the 9-joint humanoid's size, as ratios to one
Gram product measured in the same process.

Run ``python -m statrl_drake.experiments.bench.bench_lscde`` (``--before CHECKOUT`` also
measures another checkout, e.g. a frozen copy of an earlier commit, in a child process of
the same run). Synthetic transitions with the dimensions of §11.3.2's 9-joint case (27
inputs -> 18 outputs): ``x ~ N(0, I)``, ``y = tanh(x W)`` plus §11.3.2's bimodal noise
(N(0, .034^2) w.p. .6, N(-.087, .034^2) w.p. .4) per coordinate.

It prints, for each checkout measured (CPU seconds of this process, BLAS threads stated):

- one Gram product ``K_x^T K_x`` (n x B -> B x B), measured before and after the fits
  (their mean is the unit: the machine's speed drifts during a run);
- the fixed ``(sigma, lam)`` fit against the target ``<= 2`` Gram products;
- the K-fold cross-validated fit over a ``sigmas x lams`` grid (default 9 x 9, 5 folds,
  log loss) against the target ``<= 5`` Gram products per width, the ``(sigma, lam)`` it
  chose, its held-out loss and how many B x B Cholesky factorisations it made;
- (this checkout only) one ``eigh`` and one Cholesky factorisation of a B x B ``U-hat``: the
  price of the eigendecomposition route, one ``eigh`` per (width, fold) for the whole
  ``lam`` path, against the route taken (per (width, fold), one factorisation at the middle
  ``lam`` and block CG preconditioned by it for the others, a factorisation of their own
  for a ``lam`` where CG does not converge);
- (this checkout only) at ``--check-n`` samples and centres, the default cross-validation
  against the dense path (every ``(width, fold, lam)`` by its own Cholesky solve): the
  chosen ``(sigma, lam)``, the held-out losses of the whole grid and the fitted models'
  held-out log-likelihood.

Defaults: the brief's 5,000 samples and 5,000 centres; ``--n`` and ``--centers`` shrink
them.

Measured (``--before`` a frozen copy of 0.3.0's commit 35bea81, one BLAS thread, a shared
2-core machine at load ~10; the checkout was commit a1cb6de): one Gram product 6.98 s
(before) and 7.59 s (this checkout); the fixed fit 1.86 x and 1.55 x a Gram product; the CV
5.43 x and 4.87 x per width, with 55 and 51 factorisations (45 is one per width and fold),
the same choice (sigma 0.704, lam 10, the grid's largest) and the same held-out loss to ten
digits. One B x B ``eigh`` took 44.6 s, 5.9 Gram products and 14.4 factorisations: the
eigen route (one per width and fold) would cost about 29 Gram products per width, above
the whole budget of 5. At n = B = 1,500 the default path and the dense one chose the same
``(sigma, lam)``; their grid losses differ by up to 2.0e-9 relative (CG and Cholesky each
solve ``U-hat + lam I`` to a backward error of ~1e-15, so on an ill-conditioned system their
solutions agree only to that times the condition number), far below the gap of 0.11
between the best two cells, and the refitted models are the same (test log-likelihood
equal to 12 digits).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.density import LSCDE


def humanoid_like(n: int, dx: int, dy: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Synthetic (s, a) -> s' data with §11.3.2's bimodal Gaussian noise."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, dx))
    w = rng.standard_normal((dx, dy)) / np.sqrt(dx)
    shift = np.where(rng.random((n, dy)) < 0.6, 0.0, -0.087)
    return x, np.tanh(x @ w) + shift + 0.034 * rng.standard_normal((n, dy))


def timed(fn) -> tuple[float, object]:
    """CPU seconds of ``fn()`` (this process): on a shared machine the wall time of the same
    factorisation varied 10x between calls, its CPU time little."""
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def _standardised(a: np.ndarray) -> np.ndarray:
    return (a - a.mean(0)) / a.std(0)


def _kernel(a: np.ndarray, b: np.ndarray, sigma: float) -> np.ndarray:
    d2 = (a**2).sum(1)[:, None] + (b**2).sum(1)[None, :] - 2.0 * a @ b.T
    return np.exp(-np.maximum(d2, 0.0) / (2.0 * sigma**2))


def gram_seconds(x: np.ndarray, b: int, sigma: float) -> float:
    """CPU seconds of one Gram product ``K_x^T K_x`` of the fit's size."""
    xs = _standardised(x)
    idx = np.random.default_rng(0).choice(len(x), size=b, replace=False)
    kx = _kernel(xs, xs[idx], sigma)
    seconds, _ = timed(lambda: kx.T @ kx)
    return seconds


def default_sigmas(x: np.ndarray, y: np.ndarray, b: int, k: int) -> np.ndarray:
    """LSCDE's default grid rule, with ``k`` points: median joint distance x logspace."""
    z = np.hstack([_standardised(x), _standardised(y)])[:b]
    d2 = (z**2).sum(1)[:, None] + (z**2).sum(1)[None, :] - 2.0 * z @ z.T
    med = np.sqrt(np.median(np.maximum(d2, 0.0)[np.triu_indices(len(z), 1)]))
    return med * np.logspace(-1.5, 0.0, k)


def _counting_factorisations():
    """Patch the module whose ``cho_factor`` the ridge solves call (``density.solvers``, or
    ``density.lscde`` in checkouts before it); returns (counter list, undo)."""
    try:
        from statrl_drake.density import solvers as module
    except ImportError:
        from statrl_drake.density import lscde as module
    calls: list[int] = []
    real = module.cho_factor
    module.cho_factor = lambda *a, **k: calls.append(1) or real(*a, **k)

    def undo() -> None:
        module.cho_factor = real

    return calls, undo


def measure(args: argparse.Namespace) -> dict:
    """The fits' CPU times and the Gram product's, in this process (its checkout)."""
    x, y = humanoid_like(args.n, args.dx, args.dy)
    out: dict = {"blas": [(d["internal_api"], d["num_threads"]) for d in threadpool_info()]}
    out["gram_first"] = gram_seconds(x, args.centers, 3.0)
    out["fixed"], _ = timed(
        lambda: LSCDE(n_centers=args.centers, sigma=3.0, lam=0.1, random_state=0).fit(x, y)
    )
    if not args.skip_cv:
        lams = np.logspace(-3, 1, args.grid)
        sigmas = default_sigmas(x, y, args.centers, args.grid)
        est = LSCDE(args.centers, sigmas=sigmas, lams=lams, n_folds=args.folds, random_state=0)
        calls, undo = _counting_factorisations()
        try:
            out["cv"], est = timed(lambda: est.fit(x, y))
        finally:
            undo()
        grid = getattr(est, "cv_losses_", None)
        grid = est.cv_scores_ if grid is None else grid
        out.update(
            sigma=est.sigma_, lam=est.lam_, heldout_loss=float(np.nanmin(grid)),
            factorisations=len(calls), active=int((est.alpha_ > 0).sum()),
        )  # fmt: skip
    out["gram_last"] = gram_seconds(x, args.centers, 3.0)
    out["gram"] = 0.5 * (out["gram_first"] + out["gram_last"])
    return out


def building_blocks(args: argparse.Namespace) -> dict:
    """One ``eigh`` and one Cholesky factorisation of a B x B ``U-hat`` (CPU seconds)."""
    from scipy.linalg import cho_factor, eigh

    x, y = humanoid_like(args.n, args.dx, args.dy)
    xs, ys = _standardised(x), _standardised(y)
    idx = np.random.default_rng(0).choice(len(x), size=args.centers, replace=False)
    kx = _kernel(xs, xs[idx], 1.0)
    u = (kx.T @ kx) / len(x) * _kernel(ys[idx], ys[idx], np.sqrt(2.0))
    del kx
    t_eigh, _ = timed(lambda: eigh(u, driver="evd", check_finite=False))
    a = u + 0.1 * np.eye(len(u))
    t_chol, _ = timed(lambda: cho_factor(a, lower=True, overwrite_a=True, check_finite=False))
    return {"eigh": t_eigh, "cholesky": t_chol}


def dense_check(args: argparse.Namespace) -> dict:
    """The default cross-validation against the dense path at ``check_n`` samples/centres."""
    from statrl_drake.density import solvers

    n = args.check_n
    x, y = humanoid_like(n + 1000, args.dx, args.dy, seed=1)
    x, y, xt, yt = x[:n], y[:n], x[n:], y[n:]
    sigmas = default_sigmas(x, y, n, args.grid)
    kw = dict(n_centers=n, sigmas=sigmas, lams=np.logspace(-3, 1, args.grid),
              n_folds=args.folds, random_state=0)  # fmt: skip
    out = {}
    for path in ("default", "dense"):
        saved = solvers._CG_MIN_CENTRES
        if path == "dense":  # every lam factorised: one Cholesky solve per (width, fold, lam)
            solvers._CG_MIN_CENTRES = sys.maxsize
        try:
            seconds, est = timed(lambda: LSCDE(**kw).fit(x, y))
        finally:
            solvers._CG_MIN_CENTRES = saved
        out[path] = {"seconds": seconds, "sigma": est.sigma_, "lam": est.lam_,
                     "grid": est.cv_losses_, "test": est.score(xt, yt)}  # fmt: skip
    return out


def _report(name: str, m: dict, args: argparse.Namespace) -> None:
    print(f"{name}: BLAS {m['blas']}; one Gram product {m['gram']:.2f} s CPU "
          f"(before the fits {m['gram_first']:.2f}, after {m['gram_last']:.2f})")  # fmt: skip
    fixed = m["fixed"] / m["gram"]
    print(f"  fixed (sigma, lam) fit     {m['fixed']:8.2f} s = {fixed:5.2f} x Gram  "
          f"(target <= 2: {'met' if fixed <= 2 else 'NOT met'})")  # fmt: skip
    if "cv" in m:
        per_width = m["cv"] / (args.grid * m["gram"])
        print(
            f"  {args.folds}-fold CV, {args.grid}x{args.grid} grid  {m['cv']:8.2f} s = "
            f"{per_width:5.2f} x Gram per width  (target <= 5: "
            f"{'met' if per_width <= 5 else 'NOT met'}); chose sigma={m['sigma']:.6g}, "
            f"lam={m['lam']:.6g}, held-out loss {m['heldout_loss']:.10g}, "
            f"{m['factorisations']} factorisations, {m['active']} active centres"
        )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=5000)
    p.add_argument("--centers", type=int, default=5000)
    p.add_argument("--dx", type=int, default=27)
    p.add_argument("--dy", type=int, default=18)
    p.add_argument("--grid", type=int, default=9, help="grid side: grid x grid (sigma, lam)")
    p.add_argument("--folds", type=int, default=5)
    p.add_argument("--skip-cv", action="store_true", help="only the fixed-(sigma, lam) fit")
    p.add_argument("--skip-blocks", action="store_true", help="no eigh / Cholesky timing")
    p.add_argument("--check-n", type=int, default=2000,
                   help="size of the check against the dense path (0: none)")  # fmt: skip
    p.add_argument("--before", help="also measure this checkout (a child process)")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="BLAS threads (0: library default); on this shared 2-core machine the default "
        "of 2 threads thrashes against the other jobs, 1 is faster",
    )
    args = p.parse_args(argv)
    with threadpool_limits(args.threads or None):
        if args.child:
            print(json.dumps(measure(args)))
            return
        run(args, argv if argv is not None else sys.argv[1:])


def run(args: argparse.Namespace, argv: list[str]) -> None:
    import statrl_drake

    here = os.path.dirname(os.path.dirname(os.path.abspath(statrl_drake.__file__)))
    print(f"n={args.n} B={args.centers} dims {args.dx}->{args.dy}; CPU seconds of one process")
    if args.before:
        child = [a for a in argv if not a.startswith("--before")]
        if "--before" in argv:
            i = argv.index("--before")
            child = argv[:i] + argv[i + 2 :]
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.before))
        done = subprocess.run(
            [sys.executable, os.path.abspath(__file__), *child, "--child"],
            capture_output=True, text=True, env=env, cwd="/", check=True,
        )  # fmt: skip
        _report(f"before ({args.before})", json.loads(done.stdout.splitlines()[-1]), args)
    _report(f"this checkout ({here})", measure(args), args)
    if not args.skip_blocks:
        b = building_blocks(args)
        print(
            f"  one B x B eigh {b['eigh']:.2f} s, one Cholesky factorisation "
            f"{b['cholesky']:.2f} s ({b['eigh'] / b['cholesky']:.1f} x): the eigen route, one "
            f"eigh per (width, fold), costs {args.folds} eigh per width"
        )
    if args.check_n:
        c = dense_check(args)
        d, e = c["default"], c["dense"]
        rel = np.nanmax(np.abs(d["grid"] - e["grid"]) / np.abs(e["grid"]))
        flat = np.sort(e["grid"][np.isfinite(e["grid"])].ravel())
        print(
            f"check at n=B={args.check_n}: default path {d['seconds']:.1f} s, dense path "
            f"{e['seconds']:.1f} s; chose (sigma, lam) = ({d['sigma']:.6g}, {d['lam']:.6g}) "
            f"and ({e['sigma']:.6g}, {e['lam']:.6g}): "
            f"{'the same' if (d['sigma'], d['lam']) == (e['sigma'], e['lam']) else 'DIFFERENT'}"
        )
        print(
            f"  held-out losses of the grid: largest relative difference {rel:.2e} (gap "
            f"between the best two {flat[1] - flat[0]:.2e}); best {np.nanmin(d['grid']):.12g} "
            f"and {np.nanmin(e['grid']):.12g}; test log-likelihood {d['test']:.12g} and "
            f"{e['test']:.12g}"
        )


if __name__ == "__main__":
    main()
