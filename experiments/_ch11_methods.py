"""The methods of Tables 11.1 and 11.2 (§11.3) and one run of them on a split.

One *run* (one trial of the runner) takes a data set, draws ``n`` samples at random for
fitting and keeps the rest as the ``n'`` test samples, fits the six combinations
{SCE, SMI, no reduction} x {LSCDE, eps-KDE} on the same training samples and records, per
method, the held-out CDE error of §11.3.1, the held-out mean log-likelihood
``mean log p-hat(y|x)`` beside it (the error alone can look excellent for a collapsed
estimate, see :class:`statrl_drake.density.EpsNeighbourKDE`'s ``h_floor``), and the
dimension of ``z`` the method chose. Two outside references can be added to a table's
``methods`` (:data:`OUTSIDE_METHODS`): SIR + LSCDE and statsmodels' conditional KDE.

A method that raises, or whose error or log-likelihood is not finite, is a failed cell
(its message recorded); the run's other cells stand, and the summary's means are over the
runs where the method succeeded, with the count of failures beside them.

Units of the error
------------------
The error is ``1/2 mean_i ∫ p-hat(y | x_i)^2 dy - mean_i p-hat(y_i | x_i)`` over the test
samples. It is not invariant to the scale of ``y`` (a density scales by ``1/prod(scale)``),
so it has to be stated in some units. Every method is fitted to, and scored on, the same
coordinates: ``x`` and ``y`` standardised with the mean and standard deviation of the
*training* split (test samples use the same map). ``error`` is in those standardised units.

The book does not state its units. Its magnitudes fit ``y`` rescaled to the unit interval
(each output divided by its range): a conditional spread of 3 mpg in Auto MPG, whose mpg
spans 37.6, gives about ``-1/(4 sqrt(pi) 0.08) = -1.8`` there, the book's -1.75 to -1.85,
but ``-0.37`` in standardised units. We therefore also give ``error_unit_range``, the same
error for ``y`` divided per output by its range over the whole data set (an exact change of
variables: ``error * prod(sd_train / range)^-1``). That is our reading of the book's units,
not something it says; the tables compare the book's numbers with ``error_unit_range``.

Choosing the dimension
----------------------
Table 11.2 gives different chosen dimensions for LSCDE and eps-KDE after the same reducer,
so the dimension must have been chosen with the estimator. Each reducer is fitted once per
run on the training split, for every candidate dimension (``1 .. d_x``; ``d_x`` is
``W = I``); each estimator is then fitted on ``z`` of every candidate and keeps the
dimension with its lowest K-fold cross-validation error
(``ReducedDensity(reducer, estimator, select="estimator", prefit=True)``). That error is
each estimator's own cross-validation criterion: with the package defaults the held-out
log-loss for LSCDE (``cv_loss="kl"``) and the squared loss of §11.3.1 for eps-KDE; the
reported test error is always the squared loss.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

REDUCERS: tuple[str, ...] = ("sce", "smi", "none", "sir")
"""Reducers in the order they are fitted (and their seeds drawn); ``sir`` (sliced inverse
regression) is outside the book and last, so adding it leaves the book's methods' seeds."""
ESTIMATORS: tuple[str, ...] = ("lscde", "kde", "smkde", "lscdepi")
"""Estimators; ``smkde`` (statsmodels' conditional KDE, ``cv_ml``) and ``lscdepi`` (LSCDE
with a width per input and output coordinate, ``widths="per_input"``) are outside the
book."""
METHODS: tuple[str, ...] = tuple(
    f"{r}_{e}" for r in ("sce", "smi", "none") for e in ("lscde", "kde")
)
"""The book's six method keys ``<reducer>_<estimator>`` in its column order (the default)."""
OUTSIDE_METHODS: tuple[str, ...] = ("sir_lscde", "none_smkde", "none_lscdepi")
"""Outside references, run when listed in a table's ``methods``: SIR + LSCDE (a classical
sufficient-dimension-reduction baseline, :class:`statrl_drake.reduction.SIRReducer`),
statsmodels' ``KDEMultivariateConditional`` with ``cv_ml`` bandwidths (``peers`` extra) and
LSCDE with per-input widths (the Config's ``lscde_options`` and ``widths="per_input"``)."""
ALL_METHODS: tuple[str, ...] = METHODS + OUTSIDE_METHODS
REDUCED_METHODS: tuple[str, ...] = tuple(m for m in METHODS if not m.startswith("none"))
"""The book's methods with a reducer (their dimensions are Table 11.2)."""


# -------------------------------------------------------------------------- the methods
@dataclass
class MethodSettings:
    """What the six methods are run with (a part of each table's Config)."""

    dims: list[int] | None = None
    """Candidate dimensions of ``z`` (None: ``1 .. d_x``; ``d_x`` itself is ``W = I``)."""
    reducer_options: dict | None = None
    """Keyword arguments of the SCE / SMI reducers (default: the package's, i.e. 3 restarts,
    at most 50 geodesic updates, 100 centres)."""
    lscde_options: dict | None = None
    """Keyword arguments of LSCDE (default: the package's, i.e. 100 centres, 9 x 9 CV grid)."""
    kde_options: dict | None = None
    """Keyword arguments of eps-KDE (default: the package's 6 x 7 CV grid)."""


TABLE_LSCDE_OPTIONS: dict = {"n_centers": None}
"""LSCDE's options in Tables 11.1 / 11.2 (their Configs' ``lscde_options`` default): every
training pair a kernel centre, the book's ``B = M`` (§10.1.3), instead of the package's 100.

Why, from ``experiments/bench/study_lscde.py`` (plain LSCDE, 5 splits per row, unit-range
error / held-out log-likelihood; 100 centres -> all): Concrete (n = 300) -0.91 / 0.34 ->
-1.12 / 0.57 (the book: -1.11); 4 joints (n = 200) +5.5 +- 11.9 (runs from -25 to +48) /
2.79 -> -50.7 +- 6.1 (every run negative) / 3.40; 9 joints (n = 500) -585 / 4.21 -> -1166 /
5.37; Housing, Auto MPG and 2 joints (n = 100) unchanged. On artificial data with known
densities at n = 400 (Figure 11.2's (a) and (b), and a bimodal conditional; 5 data sets
each) the error went -0.08 -> -0.10, -0.12 -> -0.16, -0.16 -> -0.22 and the
log-likelihood rose on all three. One CV fit costs 0.9 s at Concrete's size, 1.4 s at
n = 400 and 2.6 s at 9 joints (0.2 s with 100 centres).

Kept as they are, also from that study: the held-out log-loss as the CV criterion (with
100 centres the book's squared loss was worse on 4 of 6 rows, exploded at 4 and 9 joints
(+3,309 and +5e8) and gave a lower log-likelihood on 5 of 6); one width for ``x`` and
``y`` (with all centres ``widths="separate"`` lowered the error on Auto MPG -1.80 -> -1.90,
2 joints -5.75 -> -8.94 and 4 joints -50.7 -> -68.3 and raised the log-likelihood on 5 of 6
rows, but worsened Concrete, -1.12 -> -0.99, and at 9 joints chose narrow output widths in
2 of 5 runs whose squared-loss error, which scales like ``sigma_y^-18`` there, became
+150,367 and -34,778 against about -1,200; at 10-14 times the cost); the width and
ridge grids and the standardisation (3 splits of the UCI rows: a wider or an absolute width
grid moved the error by at most 0.15 either way; fitting in raw units was far worse on
Housing and Auto MPG, -1.02 and -0.38 against -1.48 and -1.81).
"""


@dataclass
class TableMethods:
    """The fields of the chapter-11 tables' Configs that say which methods run and with what
    options (Tables 11.1 / 11.2 and the CDE panel subclass their Configs from it)."""

    methods: tuple[str, ...] = METHODS
    """Which methods to run: the book's six (default) and any of ``OUTSIDE_METHODS``."""
    dims: list[int] | None = None
    """Candidate dimensions of z for the reduced methods; None: 1 .. d_x."""
    reducer_options: dict | None = None
    """Options of the SCE / SMI reducers (None: the package's defaults)."""
    lscde_options: dict | None = field(default_factory=lambda: dict(TABLE_LSCDE_OPTIONS))
    """Options of LSCDE: every training pair a centre (:data:`TABLE_LSCDE_OPTIONS` says
    why); None: the package's defaults (100 centres)."""
    kde_options: dict | None = None
    """Options of eps-KDE (None: the package's defaults)."""

    def settings(self) -> MethodSettings:
        """The settings :func:`evaluate_split` runs the methods with."""
        return MethodSettings(
            dims=self.dims,
            reducer_options=self.reducer_options,
            lscde_options=self.lscde_options,
            kde_options=self.kde_options,
        )


def make_estimator(kind: str, seed: int, settings: MethodSettings):
    """A fresh LSCDE, eps-KDE or statsmodels KDE (each chooses its own widths in ``fit``)."""
    from statrl_drake.density import make_estimator

    if kind == "lscde":
        return make_estimator("lscde", random_state=seed, **(settings.lscde_options or {}))
    if kind == "kde":
        return make_estimator("eps_kde", random_state=seed, **(settings.kde_options or {}))
    if kind == "smkde":
        return make_estimator("statsmodels_kde")
    if kind == "lscdepi":
        options = {**(settings.lscde_options or {}), "widths": "per_input"}
        return make_estimator("lscde", random_state=seed, **options)
    raise ValueError(f"unknown estimator {kind!r}; expected one of {ESTIMATORS}")


def candidate_dims(d_x: int, dims: Sequence[int] | None) -> list[int]:
    """The dimensions tried: ``dims`` within ``1 .. d_x`` (all of ``1 .. d_x`` if None)."""
    if dims is None:
        return list(range(1, d_x + 1))
    out = sorted({int(d) for d in dims if 1 <= int(d) <= d_x})
    if not out:
        raise ValueError(f"no candidate dimension in {list(dims)} fits d_x = {d_x}")
    return out


def fit_reducer(kind: str, X, Y, seed: int, settings: MethodSettings):
    """A fitted SCE or SMI reducer with the projection of every candidate dimension.

    ``n_components=None`` makes :class:`~statrl_drake.reduction.SCEReducer` (or
    ``SMIReducer``) fit every candidate ``d`` (its ``components_path_``); the estimators
    then choose among them (:func:`fit_method`).
    """
    from statrl_drake.reduction import SCEReducer, SIRReducer, SMIReducer

    if kind == "sir":
        return SIRReducer(
            candidate_components=candidate_dims(X.shape[1], settings.dims), random_state=seed
        ).fit(X, Y)
    cls = {"sce": SCEReducer, "smi": SMIReducer}.get(kind)
    if cls is None:
        raise ValueError(f"unknown reducer {kind!r}; expected 'sce', 'smi' or 'sir'")
    return cls(
        n_components=None,
        candidate_components=candidate_dims(X.shape[1], settings.dims),
        random_state=seed,
        **(settings.reducer_options or {}),
    ).fit(X, Y)


def fit_method(reducer, estimator: str, X, Y, seed: int, settings: MethodSettings):
    """``ReducedDensity`` of a fitted reducer (or None) and a fresh estimator, fitted.

    With a reducer, ``select="estimator"``: the estimator is fitted on ``z`` of every
    candidate dimension and the one with its lowest cross-validation score
    (``min(cv_scores_)``, the K-fold held-out CDE error at its best widths) is kept. That
    is done per estimator, as Table 11.2's different dimensions for LSCDE and eps-KDE after
    the same reducer imply. The projections were fitted on all of ``X``, so the folds score
    the estimator, not the reducer; every dimension is treated alike in that respect.
    """
    from statrl_drake.reduction import ReducedDensity

    model = ReducedDensity(
        reducer,
        make_estimator(estimator, seed, settings),
        select="estimator",
        prefit=reducer is not None,
    )
    return model.fit(X, Y)


def evaluate_split(
    X: np.ndarray,
    Y: np.ndarray,
    n_train: int,
    n_test: int | None,
    rng: np.random.Generator,
    settings: MethodSettings,
    methods: Sequence[str] = METHODS,
    y_range: np.ndarray | None = None,
) -> dict:
    """One run: a random split, all methods fitted and scored on it.

    ``n_train`` samples for fitting, ``n_test`` of the rest (all of them if None) for the
    error. Both are standardised with the training split's means and deviations. Each
    reducer is fitted once on the training split (all candidate dimensions) and shared by
    its estimators; each estimator then picks its dimension by its cross-validation
    (:func:`fit_method`).
    ``y_range`` is the per-output range used for ``error_unit_range`` (default: the range
    of ``Y``).

    A method that raises (a reducer's or estimator's fit, or its scoring; e.g. a LAPACK
    error) or whose held-out error or log-likelihood is not finite is a *failed cell*:
    ``{"failed": "<ExceptionType>: <message>", "stage": "reducer" | "estimator"}``. The
    other methods of the run are unaffected; the summary counts the failures. An
    ``ImportError`` (a missing optional package) is a configuration error and is raised.

    Returns
    -------
    dict
        ``{method: {"error", "error_unit_range", "loglik", "loglik_unit_range", "dim",
        "seconds", "cpu_seconds", "cv"}}`` and ``"reducer_seconds": {reducer: s}``;
        ``loglik`` is the mean held-out ``log p-hat(y | x)`` (higher is better) in the same
        units as ``error``; ``cv`` (the estimator's cross-validation score per candidate
        dimension) only for the reduced methods; ``seconds`` (wall) and ``cpu_seconds``
        (this process's CPU time, all its threads) exclude the reducer's fit, which is in
        ``reducer_seconds`` and ``reducer_cpu_seconds``.
    """
    n = X.shape[0]
    if not 2 <= n_train < n:
        raise ValueError(f"n_train must be in [2, {n}), got {n_train}")
    unknown = sorted(set(methods) - set(ALL_METHODS))
    if unknown:
        raise ValueError(f"unknown methods {unknown}; expected some of {ALL_METHODS}")
    perm = rng.permutation(n)
    train, test = perm[:n_train], perm[n_train:]
    if n_test is not None:
        test = test[:n_test]
    x_mean, x_sd = _standardiser(X[train])
    y_mean, y_sd = _standardiser(Y[train])
    xs, ys = (X - x_mean) / x_sd, (Y - y_mean) / y_sd
    y_range = np.ptp(Y, axis=0) if y_range is None else np.asarray(y_range, dtype=float)
    to_unit_range = float(np.prod(y_range / y_sd))
    log_to_unit_range = float(np.sum(np.log(y_range / y_sd)))
    out: dict = {"reducer_seconds": {}, "reducer_cpu_seconds": {}}
    for reducer in REDUCERS:
        wanted = [m for m in ALL_METHODS if m in methods and m.startswith(reducer + "_")]
        if not wanted:
            continue
        seed = int(rng.integers(2**31 - 2))
        t0, c0 = time.perf_counter(), time.process_time()
        fitted, failure = None, None
        if reducer != "none":
            try:
                fitted = fit_reducer(reducer, xs[train], ys[train], seed, settings)
            except ImportError:
                raise
            except Exception as err:  # noqa: BLE001 - recorded as the cells' failure
                failure = {"failed": _describe(err), "stage": "reducer"}
        out["reducer_seconds"][reducer] = time.perf_counter() - t0
        out["reducer_cpu_seconds"][reducer] = time.process_time() - c0
        for method in wanted:
            estimator = method.split("_")[1]
            seed = int(rng.integers(2**31 - 2))  # drawn even for a failed cell: seeds stay put
            if failure is not None:
                out[method] = dict(failure)
                continue
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                model = fit_method(fitted, estimator, xs[train], ys[train], seed, settings)
                error = float(model.cde_error(xs[test], ys[test]))
                loglik = float(np.mean(model.log_density(xs[test], ys[test])))
                if not (math.isfinite(error) and math.isfinite(loglik)):
                    raise FloatingPointError(
                        f"held-out error {error}, log-likelihood {loglik}: not finite"
                    )
            except ImportError:
                raise
            except Exception as err:  # noqa: BLE001 - recorded as the cell's failure
                out[method] = {"failed": _describe(err), "stage": "estimator"}
                continue
            dim, cv = model.n_components_, model.selection_scores_
            out[method] = {
                "error": error,
                "error_unit_range": error * to_unit_range,
                "loglik": loglik,
                "loglik_unit_range": loglik + log_to_unit_range,
                "dim": int(dim),
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0,
            }
            if cv is not None:
                out[method]["cv"] = {str(d): float(v) for d, v in cv.items()}
    return out


def _describe(err: BaseException) -> str:
    """``"<ExceptionType>: <first line of the message>"`` (at most 300 characters)."""
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}"[:300]


def _standardiser(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, sd = A.mean(axis=0), A.std(axis=0)
    return mean, np.where(sd > 0, sd, 1.0)
