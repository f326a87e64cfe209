"""epsilon-neighbour kernel density estimation (eps-KDE), book §10.1.2."""

from __future__ import annotations

import numpy as np

from statrl_drake.density.base import DensityMixin
from statrl_drake.density.kernels import (
    log_mixture_density,
    mixture_criterion,
    sample_categorical,
    sq_dist,
)
from statrl_drake.density.registry import register
from statrl_drake.density.validation import (
    STANDARDISATION,
    check_fitted,
    check_x,
    check_xy,
    make_folds,
    positive_grid,
    standardiser,
)
from statrl_drake.io import Fitted, Saveable

__all__ = ["EpsNeighbourKDE"]


@register("eps_kde")
class EpsNeighbourKDE(DensityMixin, Saveable):
    """eps-neighbour KDE of §10.1.2.

    ``p-hat(y|x) = 1/|I(x)| sum_{i in I(x)} N(y; y_i, h^2 I)`` where ``I(x)`` holds the
    training samples with ``||x - x_i|| <= eps``. Distances and widths are in standardised
    units (zero mean, unit variance per coordinate of ``x`` and of ``y``). When no training
    input lies within ``eps`` of a query, ``I(x)`` falls back to its nearest training
    sample so the estimate stays a density (the book leaves this case open).

    Parameters
    ----------
    eps : float, optional
        Neighbourhood radius; ``None``: K-fold cross-validation over ``epss``.
    h : float, optional
        Gaussian width in ``y`` (the book's sigma); ``None``: cross-validation over ``hs``.
    epss : array_like, optional
        Candidate radii. Default: the 2, 5, 10, 20, 35 and 50 % quantiles of the pairwise
        distances between standardised training inputs.
    hs : array_like, optional
        Candidate widths. Default ``logspace(-1.5, 0, 7)``.
    n_folds : int
        Folds for cross-validation.
    cv_loss : {"auto", "squared", "kl"}
        Held-out criterion minimised by cross-validation: ``"squared"``, the criterion of
        :meth:`cde_error` (the book's least-squares cross-validation, §11.3.1), ``"kl"``, the
        held-out negative mean log-density, or ``"auto"`` (default): ``"squared"`` unless
        the outputs have ties and least-squares CV picks the narrowest ``h`` candidate, in
        which case ``"kl"``. Why: with an atom in the outputs (a value held by several
        samples: whole numbers, a cap, the zeros of a zero-inflated target) the squared-loss
        criterion has no minimum in ``h`` -- a spike of mass ``m`` on the atom lowers it by
        about ``0.52 m^2 / h`` -- so its minimiser at the lower edge of the grid is that
        divergence, not a width the data support; the log-loss stays bounded because a
        missed held-out point costs without limit. On continuous outputs (no ties) ``"auto"``
        is the book's criterion exactly. ``cv_loss_`` records the criterion used.
        Measured on Tables 11.1 / 11.2's rows (no reduction, 10 splits,
        ``experiments/bench/study_lscde.py``), ``"kl"`` everywhere raised the held-out
        log-likelihood on all six rows (Housing -0.10 -> 0.45, Auto MPG 0.31 -> 0.82) and
        worsened the squared-loss error on all six (Housing -1.46 -> -1.38, Auto MPG -1.69
        -> -1.56, 9 joints -1773 -> -980): each criterion wins by its own measure, which is
        why ``"auto"`` switches only where the squared loss has diverged. On the same three
        UCI rows (10 splits) ``"auto"`` against ``"squared"``: Housing and Concrete
        unchanged (no split triggers the switch); Auto MPG, where some splits collapse,
        error -1.69 -> -1.71 and log-likelihood 0.31 +- 0.37 -> 0.78 +- 0.03.
    h_floor : {"ties"} or float or None
        Lower bound on the cross-validated ``h`` (standardised units). Candidates below it
        are dropped (if none is left, the bound itself is the only candidate); an explicit
        ``h`` is never bounded. ``"ties"`` (default): half the data's resolution at its
        ties, :func:`tie_resolution` of the standardised outputs, 0 when no output value
        repeats. Why: when outputs have ties (integer-valued or zero-inflated targets) a
        held-out point often equals a training output exactly, where the squared loss
        earns ``-p-hat ~ -1/h`` without bound while a missed point costs at most 0, so
        least-squares CV drives ``h`` to the smallest candidate; the estimate then looks
        excellent by that criterion and its held-out log-likelihood is hopeless. A
        Gaussian comb over atoms spaced ``r`` with ``h = r / 2`` is flat to about 1.4%
        (ripple ``2 exp(-2 pi^2 h^2 / r^2)``), a density of the underlying continuous
        variable rather than of the atoms. It fixes integer-valued outputs (held-out
        log-likelihood on Poisson counts -73 -> -2.5, ``tests/test_kde_ties.py``) but not
        an atom next to continuous values (zero-inflated outputs) nor outputs heaped on
        whole numbers among a few decimals (Auto MPG: the bound is below every candidate);
        there ``cv_loss="auto"`` is the guard. ``None``: no bound.
    random_state : int or numpy.random.Generator, optional
        Seeds the fold split.
    input_scales : None, "lscde" or array_like (d_x,)
        Per-input scales ``s_j`` of the neighbourhood ``||(x - x_i) / s|| <= eps`` (in
        standardised units, normalised to geometric mean 1 so that the ``eps`` grid keeps
        its meaning). ``None`` (default, the book): all 1. ``"lscde"``: the input widths
        of ``LSCDE(widths="per_input")`` fitted to the same data (100 centres), so an input
        that LSCDE's cross-validation ignores is in effect dropped from the distance.

    Attributes
    ----------
    x_train_, y_train_ : ndarray
        Standardised training samples.
    eps_, h_ : float
        The radius and width in use.
    h_floor_ : float
        The lower bound applied to the ``h`` candidates (0: none).
    cv_loss_ : {"squared", "kl"} or None
        The criterion that chose ``eps_`` and ``h_`` (``None``: both were given).
    cv_losses_ : ndarray (len(epss), len(hs)) or None
        Mean held-out ``cv_loss_`` of every candidate pair (lower is better; ``cv_scores_``,
        its name before, reads it with a ``DeprecationWarning``).
    input_scales_ : ndarray (d_x,)
        The scales used (folded into ``x_scale_``, which is the deviation times them).
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, size=(100, 1))
    >>> Y = X + 0.1 * rng.normal(size=(100, 1))
    >>> model = EpsNeighbourKDE(random_state=0).fit(X, Y)
    >>> near, far = model.log_density([[0.0], [0.0]], [[0.0], [0.8]])
    >>> bool(near > far), model.sample(np.zeros((2, 1)), rng=1).shape
    (True, (2, 1))
    """

    def __init__(
        self,
        eps: float | None = None,
        h: float | None = None,
        epss=None,
        hs=None,
        n_folds: int = 5,
        random_state=None,
        cv_loss: str = "auto",
        h_floor="ties",
        input_scales=None,
    ) -> None:
        self.eps = eps
        self.h = h
        self.epss = epss
        self.hs = hs
        self.n_folds = n_folds
        self.random_state = random_state
        self.cv_loss = cv_loss
        self.h_floor = h_floor
        self.input_scales = input_scales

    def fit(self, X, Y) -> EpsNeighbourKDE:
        """Store the standardised samples; choose ``eps`` and ``h`` by CV where not given.

        Parameters
        ----------
        X : array_like (n, dx)
        Y : array_like (n, dy)

        Returns
        -------
        self : EpsNeighbourKDE
        """
        X, Y = check_xy(X, Y)
        rng = np.random.default_rng(self.random_state)
        self.x_mean_, self.x_scale_ = standardiser(X)
        self.y_mean_, self.y_scale_ = standardiser(Y)
        self.input_scales_ = self._input_scales(X, Y)
        # the neighbourhood is ||(x - x_i) / s||: the scales are folded into x_scale_
        self.x_scale_ = self.x_scale_ * self.input_scales_
        xs = (X - self.x_mean_) / self.x_scale_
        ys = (Y - self.y_mean_) / self.y_scale_
        d2 = sq_dist(xs, xs)
        if self.eps is not None:
            epss = positive_grid([self.eps], "eps")
        elif self.epss is not None:
            epss = positive_grid(self.epss, "epss")
        else:
            d = np.sqrt(d2[np.triu_indices(len(xs), 1)])
            epss = np.quantile(d, [0.02, 0.05, 0.1, 0.2, 0.35, 0.5])
            epss = np.unique(np.maximum(epss, 1e-12))
        if self.cv_loss not in ("auto", "squared", "kl"):
            raise ValueError(f"cv_loss must be 'auto', 'squared' or 'kl', got {self.cv_loss!r}")
        self.h_floor_ = self._h_floor(ys)
        if self.h is not None:
            hs = positive_grid([self.h], "h")
        else:
            hs = np.logspace(-1.5, 0.0, 7) if self.hs is None else positive_grid(self.hs, "hs")
            hs = hs[hs >= self.h_floor_]
            if hs.size == 0:
                hs = np.array([self.h_floor_])
        if len(epss) > 1 or len(hs) > 1:
            folds = make_folds(len(xs), self.n_folds, rng)
            loss = "squared" if self.cv_loss == "auto" else self.cv_loss
            scores = _cv_losses(d2, ys, folds, epss, hs, loss)
            if self.cv_loss == "auto":
                j = np.unravel_index(np.argmin(scores), scores.shape)[1]
                if len(hs) > 1 and j == 0 and tie_resolution(ys) > 0:
                    loss = "kl"
                    scores = _cv_losses(d2, ys, folds, epss, hs, loss)
            self.cv_loss_ = loss
            self.cv_losses_ = scores
            i, j = np.unravel_index(np.argmin(self.cv_losses_), self.cv_losses_.shape)
            self.eps_, self.h_ = float(epss[i]), float(hs[j])
        else:
            self.cv_loss_ = None
            self.cv_losses_ = None
            self.eps_, self.h_ = float(epss[0]), float(hs[0])
        self.x_train_, self.y_train_ = xs, ys
        return self

    def _input_scales(self, X, Y) -> np.ndarray:
        """Per-input scales of the neighbourhood (geometric mean 1), checked."""
        dx = X.shape[1]
        if self.input_scales is None:
            return np.ones(dx)
        if isinstance(self.input_scales, str):
            if self.input_scales != "lscde":
                raise ValueError(
                    f"input_scales must be None, 'lscde' or {dx} positive numbers, "
                    f"got {self.input_scales!r}"
                )
            from statrl_drake.density.lscde import LSCDE

            seed = np.random.default_rng(self.random_state).integers(2**31)
            w = LSCDE(widths="per_input", random_state=int(seed)).fit(X, Y).input_widths_
        else:
            w = np.atleast_1d(np.asarray(self.input_scales, dtype=float))
            if w.shape != (dx,) or not np.all(np.isfinite(w) & (w > 0)):
                raise ValueError(f"input_scales must be {dx} finite positive numbers, got {w}")
        return w / np.exp(np.mean(np.log(w)))

    def _h_floor(self, ys: np.ndarray) -> float:
        if self.h_floor is None:
            return 0.0
        if isinstance(self.h_floor, str):
            if self.h_floor != "ties":
                raise ValueError(f"h_floor must be 'ties', a number or None, got {self.h_floor!r}")
            return 0.5 * tie_resolution(ys)
        floor = float(self.h_floor)
        if not (np.isfinite(floor) and floor >= 0):
            raise ValueError(f"h_floor must be finite and >= 0, got {self.h_floor}")
        return floor

    FITTED = {
        "x_train_": Fitted("array", ("n", "dx")),
        "y_train_": Fitted("array", ("n", "dy")),
        **STANDARDISATION,
        "eps_": Fitted("number", positive=True),
        "h_": Fitted("number", positive=True),
        "h_floor_": Fitted("number", default=lambda e, d: 0.0),
        "input_scales_": Fitted("array", ("dx",), default=lambda e, d: np.ones(d["dx"])),
        "cv_loss_": Fitted("value", nullable=True, choices=("squared", "kl")),
        "cv_losses_": Fitted("array", finite=False, nullable=True, old_names=("cv_scores_",)),
    }
    """The fitted state saved and loaded (:class:`~statrl_drake.io.Saveable`): the
    standardised samples and widths."""

    def _log_weights(self, X) -> np.ndarray:
        check_fitted(self, "x_train_")
        X = check_x(X, self.x_train_.shape[1])
        xs = (X - self.x_mean_) / self.x_scale_
        return _neighbour_log_weights(sq_dist(xs, self.x_train_), self.eps_)

    def _standardise_y(self, Y, n: int) -> np.ndarray:
        Y = check_x(Y, self.y_train_.shape[1], name="Y")
        if Y.shape[0] != n:
            raise ValueError(f"Y has {Y.shape[0]} rows, expected {n} to match X")
        return (Y - self.y_mean_) / self.y_scale_

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | x_i)`` in the original units of ``Y``, shape ``(n,)``."""
        log_w = self._log_weights(X)
        ys = self._standardise_y(Y, log_w.shape[0])
        return log_mixture_density(log_w, self.y_train_, ys, self.h_) - np.sum(
            np.log(self.y_scale_)
        )

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """Table 11.1's held-out error ``1/2 mean ∫p-hat^2 dy - mean p-hat(y_i|x_i)``.

        Closed form, original units, lower is better (see :meth:`LSCDE.cde_error`; what
        :meth:`score` used to return).
        """
        log_w = self._log_weights(X)
        ys = self._standardise_y(Y, log_w.shape[0])
        crit = mixture_criterion(log_w, self.y_train_, ys, self.h_)
        return float(crit / np.prod(self.y_scale_))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw a neighbour uniformly, then ``y = y_j + h eps``; original units, ``(n, dy)``."""
        rng = np.random.default_rng(rng)
        log_w = self._log_weights(X)
        y = self.y_train_[sample_categorical(log_w, rng)]
        ys = y + self.h_ * rng.standard_normal(y.shape)
        return self.y_mean_ + self.y_scale_ * ys


def _cv_losses(d2, ys, folds, epss, hs, loss: str) -> np.ndarray:
    """Mean held-out ``loss`` ("squared" or "kl") of every ``(eps, h)`` over ``folds``."""
    scores = np.zeros((len(epss), len(hs)))
    for f in folds:
        tr = np.setdiff1d(np.arange(len(ys)), f)
        d2_f = d2[np.ix_(f, tr)]
        for i, e in enumerate(epss):
            log_w = _neighbour_log_weights(d2_f, e)
            for j, hh in enumerate(hs):
                if loss == "squared":
                    scores[i, j] += mixture_criterion(log_w, ys[tr], ys[f], hh)
                else:
                    scores[i, j] -= log_mixture_density(log_w, ys[tr], ys[f], hh).mean()
    return scores / len(folds)


def tie_resolution(Y: np.ndarray) -> float:
    """The data's resolution at its ties: 0 if no value of any column repeats.

    Per column, for every value that occurs more than once, the distance to the nearest
    other value of that column; the smallest of those is the column's resolution (the step
    of an integer-valued column; the gap between an atom, e.g. the zeros of a zero-inflated
    target, and the nearest other value). Returns the largest over columns: a kernel
    narrower than it can put a spike on some column's atoms.
    """
    out = 0.0
    for col in np.asarray(Y, dtype=float).T:
        values, counts = np.unique(col, return_counts=True)
        if values.size < 2 or not np.any(counts > 1):
            continue
        gaps = np.diff(values)
        nearest = np.minimum(np.r_[np.inf, gaps], np.r_[gaps, np.inf])
        out = max(out, float(nearest[counts > 1].min()))
    return out


def _neighbour_log_weights(d2: np.ndarray, eps: float) -> np.ndarray:
    """Log of uniform weights over ``{i: d_i <= eps}`` (nearest sample if empty)."""
    inside = d2 <= eps**2
    empty = ~inside.any(axis=1)
    if np.any(empty):
        inside[empty, np.argmin(d2[empty], axis=1)] = True
    counts = inside.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore"):
        return np.where(inside, -np.log(counts), -np.inf)
