"""Least-squares conditional density estimation (LSCDE), book §10.1.3.

The model is ``p-hat(y|x) = alpha^T phi(x, y) / alpha^T ∫phi(x, y'') dy''`` with Gaussian
kernels centred on subsampled training pairs ``(u_l, v_l)``, inputs and outputs both
standardised to zero mean and unit variance per coordinate. The book's kernel has one
width ``sigma`` for ``x`` and ``y`` (the default, ``widths="shared"``); ``widths="separate"``
gives the input kernel its own width ``sigma`` and the output kernel ``sigma_y``, each
chosen by cross-validation (the product kernel of Sugiyama et al. 2010 allows it; the
conditional is often much narrower in ``y`` than the input kernel should be wide).
``widths="per_input"`` gives every input and output coordinate its own width,
``exp(-sum_j (x_j - u_j)^2 / (2 sigma_j^2))`` (§10.1.3 allows different widths for ``s``,
``a`` and ``s'``), found by a coordinate-wise search on the cross-validated loss started
from the shared width; an input whose width grows to a thousand times the shared one is
in effect ignored.

Which to use: ``"shared"`` is the book's estimator, and what its tables and figures run.
``"per_input"`` is for inputs of unequal relevance or scale -- transition inputs mixing
positions, velocities and commands, regression data with uninformative attributes -- and
costs about 1.5-15x a shared fit (it grows with the number of coordinates); where one
width suits every coordinate it returns the shared model, up to the search's tolerance.

After normalisation the estimate is a Gaussian mixture in ``y``: with
``w_l(x) ∝ alpha_l exp(-||x - u_l||^2 / (2 sigma^2))`` it reads
``sum_l w_l(x) N(y; v_l, sigma_y^2 I)``. Every quantity here (log-density, the held-out
criterion, sampling) is computed from that form in log space, so a query far from all the
centres still gets finite weights.

The input checks are those of :mod:`statrl_drake.density.validation`, the kernel and mixture
arithmetic that of :mod:`statrl_drake.density.kernels` and the ridge solves those of
:mod:`statrl_drake.density.solvers`.
"""

from __future__ import annotations

import numpy as np

from statrl_drake.density._sampling import (
    _SAMPLERS,
    _draw_centres,
    _draw_truncated,
    _inverse_cdf,
    _sample_coef,
)
from statrl_drake.density._widths import search_widths
from statrl_drake.density.base import DensityMixin
from statrl_drake.density.kernels import (
    log_gauss_kernel,
    log_mixture_density,
    log_mixture_weights,
    median_grid,
    mixture_criterion,
    sq_dist,
)
from statrl_drake.density.registry import register
from statrl_drake.density.solvers import (
    _BATCHED_CRITERION_MIN_CENTRES,
    alpha_path,
    heldout_lscde,
    heldout_lscde_nll,
)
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

__all__ = ["LSCDE"]


@register("lscde")
class LSCDE(DensityMixin, Saveable):
    """Least-squares conditional density estimator (book §10.1.3, Sugiyama et al. 2010).

    Parameters
    ----------
    n_centers : int or None
        Number ``B`` of kernel centres, subsampled without replacement from the training
        pairs (all pairs when ``n < n_centers``). ``None``: every training pair, the
        book's ``B = M`` (§10.1.3). On Table 11.1's Concrete row (n = 300) plain LSCDE's
        unit-range error was -0.91 with 100 centres and -1.12 with all 300 (the book:
        -1.11; 5 splits, ``experiments/bench/study_lscde.py``).
    sigma : float, optional
        Kernel width ``kappa`` of §10.1.3 in standardised units (with
        ``widths="separate"``: the input kernel's width). ``None``: chosen by K-fold
        cross-validation over ``sigmas``.
    lam : float, optional
        Ridge parameter ``lambda >= 0``. ``None``: chosen by cross-validation over ``lams``.
    sigmas : array_like, optional
        Candidate widths. Default: the median pairwise distance of the standardised joint
        vectors ``(x, y)`` (over the centres; of ``x`` alone with ``widths="separate"``)
        times ``logspace(-1.5, 0, 9)``.
    widths : {"shared", "separate", "per_input"}
        One width for inputs and outputs (the book), or a separate output width
        ``sigma_y``. Cross-validation then searches the product of the two grids (cost:
        one Gram matrix per input width, as before, and ``len(sigmas_y)`` times the solves).
        ``"per_input"``: one width per input and per output coordinate. Unless given
        (``input_widths``, ``output_widths``), they are searched from the shared width the
        ``"shared"`` grid chooses: coordinate by coordinate in log width, each coordinate
        first tried dropped (``1e3`` times the shared width) and then stepped by a factor
        2 (later sqrt 2, 2^(1/4)) while the held-out ``cv_loss`` falls by more than 1e-3,
        each trial scored over the three ``lam`` of the grid nearest the current best
        (the whole grid again after each sweep). Every trial is one Gram product per fold
        and three solves, so the ``lam`` path costs what it costs for one shared width.
        ``cv_losses_`` keeps the shared grid's losses; ``width_search_`` records the
        search. The ridge is that of §10.1.3 with ``U-hat``'s factor
        ``prod_k sqrt(pi) sigma_yk``.
    input_widths, output_widths : array_like, optional
        Fixed widths ``(d_x,)`` and ``(d_y,)`` in standardised units (``widths="per_input"``
        only; both or neither). Equal widths give exactly the shared-width model.
    width_sweeps : int
        Sweeps of the per-input search over all coordinates (it stops earlier when the
        smallest step moves nothing).
    sigma_y, sigmas_y : optional
        The output width, or its candidates (default: the median pairwise distance of the
        standardised ``y`` centres times ``logspace(-1.5, 0, 9)``); ``widths="separate"``
        only.
    standardize : bool
        Standardise inputs and outputs per coordinate before fitting (default). ``False``
        fits in the data's own units, as the book's experiments state them (e.g. degrees and
        degrees per second). The default width grid is relative to the median pairwise
        distance, so a unit then matters through the coordinates' relative scales (angles
        against velocities) and through ``lam``: a unit ``c`` times smaller scales U-hat
        by ``c^dy``, so the same ``lam`` regularises ``c^dy`` times less.
    lams : array_like, optional
        Candidate ridge parameters. Default ``logspace(-3, 1, 9)``.
    n_folds : int
        Number of cross-validation folds.
    cv_loss : {"kl", "squared"}
        Held-out criterion minimised by cross-validation: ``"kl"``, the negative mean
        log-density of the normalised estimate, ``-score`` (the default of the authors' MATLAB
        LSCDE code, ``loss_type='KL'``); ``"squared"``, the squared loss of
        :meth:`cde_error`. The squared loss is unbounded below when the outputs have point
        masses (e.g. next states clipped onto a box boundary, as in the §10.3.1 chain walk,
        ~30% of them): a held-out point on an atom earns ``-p-hat ~ -1/sigma`` while a
        point the narrow estimate misses costs at most 0, so it pulls ``sigma`` towards the
        smallest candidates; the log loss charges the missed points ``-log p-hat``.
    random_state : int or numpy.random.Generator, optional
        Seeds the centre subsample and the fold split.
    sampler : {"exact", "truncated"}
        How :meth:`sample` picks the mixture component. ``"exact"``: from every active
        centre's float32 weight (the sampler of version 0.2). ``"truncated"``: from the
        centres whose weight is at least ``sampler_tol / B_active`` times the row's largest
        (found from the same float32 log-weights, so no exponential, cumulative sum or
        categorical search is spent on the others). Each dropped centre weighs less than
        ``sampler_tol / B_active`` of the kept mass, so the mass dropped from a row, which
        is exactly the total variation distance between the truncated and the exact
        component distribution (and so between the two distributions of the draw
        ``y | x``), is at most ``sampler_tol``; :meth:`sample_components` returns the
        bound of every row. Over a model rollout of ``T`` steps the distance between the
        two trajectory distributions is at most ``T * sampler_tol``. It pays only where few
        weights pass the cut: at the 9-joint humanoid's size (27 inputs, 4,781 active
        centres, ``sigma`` 1.07, the queries of one M-PGPE update) 21.6% pass at
        ``sampler_tol = 1e-4`` and the update was 1.19x faster (14.3 against 12.0 s CPU,
        ``experiments/bench/bench_mpgpe.py``); where most pass (wide kernels, queries among
        the centres) it is slower than the exact sampler (0.44x in
        ``bench_mpgpe_sampling.py``'s synthetic model, 1,000 centres, ``sigma = 3``). Hence the
        exact sampler stays the default. No spatial index finds the kept centres faster
        than the matrix product in 27 dimensions: a KD-tree's nearest-neighbour query alone
        took 5x the exact sampler's time, and clusters of centres or projections on the
        centres' principal axes exclude almost none (``bench_mpgpe.py --indexes``).
    sampler_tol : float
        The truncated sampler's bound on the dropped mass per row, in ``(0, 1)``.

    Attributes
    ----------
    alpha_ : ndarray (B,)
        Non-negative coefficients ``alpha-hat_b = max(0, alpha-tilde_b)``.
    centers_x_, centers_y_ : ndarray (B, dx), (B, dy)
        Centres ``u_l``, ``v_l`` in standardised units (all ``B``, pruned or not).
    active_ : ndarray of int (B_active,)
        Indices of the centres with ``alpha_ > 0``. Prediction (``log_density``, ``score``,
        ``cde_error``, ``sample``) uses only these: a centre with ``alpha = 0`` adds nothing
        to the mixture, so the pruned model is the same density, computed on fewer centres.
    active_centers_x_, active_centers_y_, active_log_alpha_ : ndarray
        The pruned centres and ``log alpha`` (contiguous copies), float64.
    sample_coef_ : ndarray float32 (dx + 2, B_active padded to a multiple of 64)
        Mixture log-weights as one matrix product for :meth:`sample`:
        ``[x, ||x||^2, 1] @ sample_coef_ = log alpha_l - ||x - u_l||^2 / (2 sigma^2)`` up
        to ``max log alpha`` (padding columns are ``-1e30``, weight 0).
    sigma_, sigma_y_, lam_ : float
        The input width, the output width (``sigma_`` itself with shared widths) and the
        ridge parameter used for ``alpha_``. With ``widths="per_input"`` the kernels are
        these widths on coordinates divided by ``input_widths_ / sigma_`` (folded into
        ``x_scale_`` and ``y_scale_``, which then are the data's deviation times that
        ratio), so prediction and sampling run the shared-width code unchanged.
    input_widths_, output_widths_ : ndarray (d_x,), (d_y,)
        The width of every input and output coordinate in standardised units (all
        ``sigma_`` / ``sigma_y_`` without per-input widths).
    width_search_ : dict or None
        The per-input search: ``initial`` and ``final`` cross-validated criterion, per
        sweep its step (in log width), moves and criterion, and ``evaluations`` (``None``
        when nothing was searched).
    cv_losses_ : ndarray or None
        Mean held-out loss (``cv_loss``, standardised units, lower is better) of
        every candidate, shape ``(len(sigmas), len(lams))`` with shared widths and
        ``(len(sigmas), len(sigmas_y), len(lams))`` with separate ones; ``None`` when
        nothing was left to choose. ``cv_scores_``, its name before, reads it with a
        ``DeprecationWarning`` (and files saved under that name load).
    x_mean_, x_scale_, y_mean_, y_scale_ : ndarray
        The standardisation (zeros and ones with ``standardize=False``).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, size=(200, 1))
    >>> Y = X + 0.1 * rng.normal(size=(200, 1))
    >>> model = LSCDE(n_centers=50, random_state=0).fit(X, Y)
    >>> model.sample(np.zeros((3, 1)), rng=1).shape
    (3, 1)
    >>> near, far = model.log_density([[0.0], [0.0]], [[0.0], [0.8]])
    >>> bool(near > far)
    True
    """

    def __init__(
        self,
        n_centers: int | None = 100,
        sigma: float | None = None,
        lam: float | None = None,
        sigmas=None,
        lams=None,
        n_folds: int = 5,
        cv_loss: str = "kl",
        random_state=None,
        widths: str = "shared",
        sigma_y: float | None = None,
        sigmas_y=None,
        standardize: bool = True,
        sampler: str = "exact",
        sampler_tol: float = 1e-4,
        input_widths=None,
        output_widths=None,
        width_sweeps: int = 4,
    ) -> None:
        self.n_centers = n_centers
        self.sigma = sigma
        self.lam = lam
        self.sigmas = sigmas
        self.lams = lams
        self.n_folds = n_folds
        self.cv_loss = cv_loss
        self.random_state = random_state
        self.widths = widths
        self.sigma_y = sigma_y
        self.sigmas_y = sigmas_y
        self.standardize = standardize
        self.sampler = sampler
        self.sampler_tol = sampler_tol
        self.input_widths = input_widths
        self.output_widths = output_widths
        self.width_sweeps = width_sweeps

    # ------------------------------------------------------------------ fitting
    def fit(self, X, Y) -> LSCDE:
        """Fit ``alpha`` in closed form, choosing ``sigma``/``lam`` by CV where not given.

        For a width ``sigma`` (book §10.1.3, with ``kappa = sigma``)::

            U-hat = (sqrt(pi) sigma)^dy exp(-||v_l - v_l'||^2 / (4 sigma^2))
                    * mean_m K_x(x_m)_l K_x(x_m)_l'
            h-hat = mean_m phi(x_m, y_m)
            alpha = max(0, (U-hat + lam I)^-1 h-hat)

        (``h-hat`` is the book's ``v-hat``.) The whole ``lam`` path of one ``sigma`` is
        solved by one Cholesky factorisation per ``lam``; from 1,000 centres by one
        factorisation at the middle ``lam`` and preconditioned CG for the others
        (:func:`_shifted_solves`); for long ``lam`` grids by one eigendecomposition of
        ``U-hat``. The centres are drawn once from
        all of ``X, Y`` and shared by every fold, as in Sugiyama et al. (2010).
        Cross-validation scores each ``(sigma, lam)`` by the held-out ``cv_loss`` of the
        normalised estimate.

        Parameters
        ----------
        X : array_like (n, dx)
        Y : array_like (n, dy)

        Returns
        -------
        self : LSCDE
        """
        X, Y = check_xy(X, Y)
        if self.cv_loss not in ("kl", "squared"):
            raise ValueError(f"cv_loss must be 'kl' or 'squared', got {self.cv_loss!r}")
        if self.widths not in _WIDTHS:
            raise ValueError(f"widths must be one of {_WIDTHS}, got {self.widths!r}")
        if self.widths != "separate" and (self.sigma_y is not None or self.sigmas_y is not None):
            raise ValueError("sigma_y/sigmas_y need widths='separate'")
        per_input = self.widths == "per_input"
        given = self._given_widths(X.shape[1], Y.shape[1])
        if per_input and (self.sigma is not None or self.sigmas is not None) and given:
            raise ValueError("give either input_widths/output_widths or sigma/sigmas")
        self._check_sampler()
        n = X.shape[0]
        rng = np.random.default_rng(self.random_state)
        if self.n_centers is not None and int(self.n_centers) < 1:
            raise ValueError(f"n_centers must be >= 1 or None, got {self.n_centers}")
        if self.standardize:
            self.x_mean_, self.x_scale_ = standardiser(X)
            self.y_mean_, self.y_scale_ = standardiser(Y)
        else:
            self.x_mean_, self.x_scale_ = np.zeros(X.shape[1]), np.ones(X.shape[1])
            self.y_mean_, self.y_scale_ = np.zeros(Y.shape[1]), np.ones(Y.shape[1])
        self._base_x_scale, self._base_y_scale = self.x_scale_, self.y_scale_
        Xs = (X - self.x_mean_) / self.x_scale_
        Ys = (Y - self.y_mean_) / self.y_scale_
        if given:
            # the widths given: the model is the shared-width one at their geometric mean
            # on coordinates divided by width / mean (equal widths: exactly the shared model)
            ref = float(np.exp(np.mean(np.log(np.r_[given[0], given[1]]))))
            Xs, Ys = self._rescale(Xs, Ys, given[0] / ref, given[1] / ref)
        # U-hat's factor prod_k sqrt(pi) w_k is (sqrt(pi) sigma)^dy on the rescaled
        # outputs: lam is divided by prod(w_k / sigma) so that it is the ridge of §10.1.3
        lam_factor = 1.0 / float(np.prod(given[1] / ref)) if given else 1.0
        b = n if self.n_centers is None else min(int(self.n_centers), n)
        idx = np.sort(rng.choice(n, size=b, replace=False))
        self._centre_rows = idx
        self.centers_x_ = Xs[idx].copy()
        self.centers_y_ = Ys[idx].copy()

        separate = self.widths == "separate"
        sigmas = np.array([ref]) if given else self._sigma_grid()
        sigmas_y = self._sigma_y_grid() if separate else None
        lams = self._lam_grid()
        n_y = 1 if sigmas_y is None else len(sigmas_y)
        folds = None
        if len(sigmas) > 1 or n_y > 1 or len(lams) > 1:
            folds = make_folds(n, self.n_folds, rng)
            scores = np.array(
                [
                    self._cv_path(
                        Xs, Ys, s, [s] if sigmas_y is None else sigmas_y, lams * lam_factor,
                        folds,
                    )
                    for s in sigmas
                ]
            )  # (n_sigma, n_y, n_lam)
            i, k, j = np.unravel_index(np.nanargmin(scores), scores.shape)
            if not np.isfinite(scores[i, k, j]):
                raise RuntimeError("LSCDE cross-validation: no (sigma, lam) gave a density")
            self.cv_losses_ = scores if separate else scores[:, 0, :]
            self.sigma_, self.lam_ = float(sigmas[i]), float(lams[j])
            self.sigma_y_ = float(sigmas_y[k]) if separate else self.sigma_
        else:
            self.cv_losses_ = None
            self.sigma_, self.lam_ = float(sigmas[0]), float(lams[0])
            self.sigma_y_ = float(sigmas_y[0]) if separate else self.sigma_
        self.width_search_ = None
        if per_input and not given:
            if folds is None:
                folds = make_folds(n, self.n_folds, rng)
            wx, wy, self.lam_, self.width_search_ = search_widths(
                self, Xs, Ys, self.sigma_, lams, folds
            )
            r, q = wx / self.sigma_, wy / self.sigma_
            Xs, Ys = self._rescale(Xs, Ys, r, q)
            self.centers_x_ /= r
            self.centers_y_ /= q
            lam_factor = 1.0 / float(np.prod(q))
        ratio_x = self.x_scale_ / self._base_x_scale
        ratio_y = self.y_scale_ / self._base_y_scale
        self.input_widths_ = self.sigma_ * ratio_x
        self.output_widths_ = self.sigma_y_ * ratio_y
        del self._base_x_scale, self._base_y_scale, self._centre_rows

        kx = self._log_kx(Xs, self.sigma_)
        np.exp(kx, out=kx)
        gram = kx.T @ kx
        gram /= n
        ky = self._log_ky(Ys, self.sigma_y_)
        np.exp(ky, out=ky)
        ky *= kx
        h = ky.mean(axis=0)
        del ky, kx
        u = self._u_matrix(gram, self.sigma_y_)
        alpha = alpha_path(u, h, [self.lam_ * lam_factor], warn=True)[:, 0]
        if not np.any(alpha > 0):
            raise RuntimeError(
                f"LSCDE: all coefficients are zero for sigma={self.sigma_}, "
                f"sigma_y={self.sigma_y_}, lam={self.lam_}"
            )
        self.alpha_ = alpha
        self._set_active()
        return self

    def _set_active(self) -> None:
        """Prune the centres with ``alpha = 0`` and build the float32 sampling matrix."""
        self.active_ = np.flatnonzero(self.alpha_ > 0)
        self.active_centers_x_ = np.ascontiguousarray(self.centers_x_[self.active_])
        self.active_centers_y_ = np.ascontiguousarray(self.centers_y_[self.active_])
        self.active_log_alpha_ = np.log(self.alpha_[self.active_])
        self.sample_coef_ = _sample_coef(
            self.active_centers_x_, self.active_log_alpha_, self.sigma_
        )

    def _given_widths(self, dx: int, dy: int):
        """``(input_widths, output_widths)`` as arrays when given, else ``None`` (checked)."""
        if self.input_widths is None and self.output_widths is None:
            return None
        if self.widths != "per_input":
            raise ValueError("input_widths/output_widths need widths='per_input'")
        if self.input_widths is None or self.output_widths is None:
            raise ValueError("give both input_widths and output_widths (or neither)")
        wx = np.atleast_1d(np.asarray(self.input_widths, dtype=float))
        wy = np.atleast_1d(np.asarray(self.output_widths, dtype=float))
        for name, w, d in (("input_widths", wx, dx), ("output_widths", wy, dy)):
            if w.shape != (d,) or not np.all(np.isfinite(w) & (w > 0)):
                raise ValueError(f"{name} must be {d} finite positive widths, got {w}")
        return wx, wy

    def _rescale(self, Xs, Ys, r: np.ndarray, q: np.ndarray):
        """Fold per-coordinate width ratios into the standardisation: a Gaussian of width
        ``sigma * r_j`` in coordinate ``j`` is one of width ``sigma`` in ``x_j / r_j``."""
        self.x_scale_ = self.x_scale_ * r
        self.y_scale_ = self.y_scale_ * q
        return Xs / r, Ys / q


    FITTED = {
        "centers_x_": Fitted("array", ("B", "dx")),
        "centers_y_": Fitted("array", ("B", "dy")),
        **STANDARDISATION,
        "sigma_": Fitted("number", positive=True),
        "sigma_y_": Fitted("number", positive=True),
        "lam_": Fitted("number"),
        # files written before per-input widths: every width is the shared one
        "input_widths_": Fitted("array", ("dx",), default=lambda e, d: np.full(d["dx"], e.sigma_)),
        "output_widths_": Fitted(
            "array", ("dy",), default=lambda e, d: np.full(d["dy"], e.sigma_y_)
        ),
        "alpha_": Fitted("array", ("B",)),
        "cv_losses_": Fitted("array", finite=False, nullable=True, old_names=("cv_scores_",)),
        "width_search_": Fitted("value", nullable=True, default=lambda e, d: None),
    }
    """The fitted state saved and loaded (:class:`~statrl_drake.io.Saveable`); the pruned
    centres and the sampling matrix are rebuilt from ``alpha_`` on load, as ``fit`` builds
    them."""

    def _restore(self) -> None:
        self._check_sampler()
        if np.any(self.alpha_ < 0) or not np.any(self.alpha_ > 0):
            raise ValueError("alpha_ must be non-negative with at least one positive entry")
        self._set_active()

    def _sigma_grid(self) -> np.ndarray:
        if self.sigma is not None:
            return positive_grid([self.sigma], "sigma")
        if self.sigmas is not None:
            return positive_grid(self.sigmas, "sigmas")
        if self.widths == "separate":
            return median_grid(self.centers_x_)
        return median_grid(np.hstack([self.centers_x_, self.centers_y_]))

    def _sigma_y_grid(self) -> np.ndarray:
        if self.sigma_y is not None:
            return positive_grid([self.sigma_y], "sigma_y")
        if self.sigmas_y is not None:
            return positive_grid(self.sigmas_y, "sigmas_y")
        return median_grid(self.centers_y_)

    def _lam_grid(self) -> np.ndarray:
        if self.lam is not None:
            grid = np.atleast_1d(np.asarray(self.lam, dtype=float))
        elif self.lams is not None:
            grid = np.atleast_1d(np.asarray(self.lams, dtype=float))
        else:
            grid = np.logspace(-3, 1, 9)
        if grid.ndim != 1 or grid.size == 0 or not np.all(np.isfinite(grid) & (grid >= 0)):
            raise ValueError(f"lam/lams must be finite and >= 0, got {grid}")
        return grid

    def _log_kx(self, Xs: np.ndarray, sigma: float) -> np.ndarray:
        return log_gauss_kernel(Xs, self.centers_x_, sigma)

    def _log_ky(self, Ys: np.ndarray, sigma: float) -> np.ndarray:
        return log_gauss_kernel(Ys, self.centers_y_, sigma)

    def _u_matrix(self, gram: np.ndarray, sigma: float) -> np.ndarray:
        """``U-hat`` from the x-kernel Gram average: the analytic y-integral of §10.1.3."""
        u = sq_dist(self.centers_y_, self.centers_y_)
        # _u_factor(u, sigma) * gram, in place in the same order (x / -c == -x / c exactly)
        np.divide(u, -4.0 * sigma**2, out=u)
        np.exp(u, out=u)
        np.multiply((np.sqrt(np.pi) * sigma) ** self.centers_y_.shape[1], u, out=u)
        return np.multiply(u, gram, out=u)

    def _u_factor(self, vv: np.ndarray, sigma: float) -> np.ndarray:
        """``U-hat / gram``: ``(sqrt(pi) sigma)^dy exp(-||v_l - v_l'||^2 / (4 sigma^2))``."""
        dy = self.centers_y_.shape[1]
        return (np.sqrt(np.pi) * sigma) ** dy * np.exp(-vv / (4.0 * sigma**2))

    def _cv_path(
        self, Xs, Ys, sigma, sigmas_y, lams, folds, cx=None, cy=None, batched=None,
        centre_rows=None, per_point: bool = False,
    ) -> np.ndarray:
        """Mean held-out criterion ``(len(sigmas_y), len(lams))`` of every output width and
        ``lam`` for one input width ``sigma`` over the folds (centres ``cx, cy``: by default
        the fitted ones; the per-input width search passes rescaled copies).

        ``centre_rows`` (the sample each centre is, ``(B,)``): each fold's model then
        leaves out the centres that are its held-out samples, so that no held-out point is
        scored by a kernel sitting on itself (the per-input search, :mod:`statrl_drake.density._widths`).
        """
        cx = self.centers_x_ if cx is None else cx
        cy = self.centers_y_ if cy is None else cy
        log_kx = log_gauss_kernel(Xs, cx, sigma)
        kx = np.exp(log_kx)
        # One Gram per fold; a training Gram is the total minus its fold's. U-hat depends
        # on the fold through this Gram, so each fold needs its own solves. ``k.T @ k`` of
        # one array runs as a symmetric rank-k update (half a general product). The Grams
        # depend on the input width only: every output width reuses them.
        grams = []
        for f in folds:
            k = kx[f]
            grams.append(k.T @ k)
        total_gram = sum(grams)
        n = Xs.shape[0]
        if batched is None:
            batched = cx.shape[0] >= _BATCHED_CRITERION_MIN_CENTRES
        heldout = heldout_lscde_nll if self.cv_loss == "kl" else heldout_lscde
        vv = sq_dist(cy, cy)
        scores = np.zeros((len(sigmas_y), len(lams)))
        points = np.zeros((len(sigmas_y), n, len(lams))) if per_point else None
        for i, sy in enumerate(sigmas_y):
            ly = np.exp(log_gauss_kernel(Ys, cy, sy))
            phi = kx * ly
            total_h = phi.sum(axis=0)
            y_factor = self._u_factor(vv, sy)
            for f, g in zip(folds, grams, strict=True):
                n_tr = n - len(f)
                u = np.subtract(total_gram, g)
                u /= n_tr
                np.multiply(y_factor, u, out=u)
                h = (total_h - phi[f].sum(axis=0)) / n_tr
                if centre_rows is not None:
                    keep = np.flatnonzero(~np.isin(centre_rows, f))
                    alphas = alpha_path(u[np.ix_(keep, keep)], h[keep], lams)
                    args = (log_kx[np.ix_(f, keep)], ly[np.ix_(f, keep)], alphas, cy[keep], Ys[f])
                    if per_point:
                        points[i, f] = heldout_lscde_nll(*args, sy, per_point=True)
                        continue
                    scores[i] += heldout(*args, sy) / len(folds)
                    continue
                alphas = alpha_path(u, h, lams)
                if batched:  # every lam of the fold scored at once, by two matrix products
                    crit = heldout(log_kx[f], ly[f], alphas, cy, Ys[f], sy)
                    scores[i] += crit / len(folds)
                    continue
                for j in range(len(lams)):
                    crit = self._criterion(log_kx[f], Ys[f], alphas[:, j], sy, cy)
                    scores[i, j] += crit / len(folds)
        return points if per_point else scores

    def _criterion(self, log_kx, Ys, alpha, sigma_y, cy=None) -> float:
        """The held-out ``cv_loss`` of one ``alpha``, in log space over its active centres."""
        cy = self.centers_y_ if cy is None else cy
        act = alpha > 0
        if not np.any(act):
            return np.inf
        log_w = log_mixture_weights(log_kx[:, act], np.log(alpha[act]))
        if self.cv_loss == "kl":
            return -float(np.mean(log_mixture_density(log_w, cy[act], Ys, sigma_y)))
        return mixture_criterion(log_w, cy[act], Ys, sigma_y)

    # ---------------------------------------------------------------- inference
    def _log_weights(self, X) -> np.ndarray:
        """Standardised mixture log-weights ``log w_l(x)`` over the active centres."""
        check_fitted(self, "alpha_")
        X = check_x(X, self.centers_x_.shape[1])
        xs = (X - self.x_mean_) / self.x_scale_
        log_kx = -sq_dist(xs, self.active_centers_x_) / (2.0 * self.sigma_**2)
        return log_mixture_weights(log_kx, self.active_log_alpha_)

    def log_density(self, X, Y) -> np.ndarray:
        """``log p-hat(y_i | x_i)`` in the original units of ``Y``.

        The normaliser is the analytic one of §10.1.3,
        ``∫ alpha^T phi(x, y'') dy'' = (sqrt(2 pi) sigma_y)^dy sum_l alpha_l K_x(x)_l``, and the
        Jacobian ``1 / prod(y_scale_)`` of the standardisation is applied.

        Parameters
        ----------
        X : array_like (n, dx)
        Y : array_like (n, dy)

        Returns
        -------
        ndarray (n,)
        """
        log_w = self._log_weights(X)
        ys = self._standardise_y(Y, log_w.shape[0])
        return log_mixture_density(log_w, self.active_centers_y_, ys, self.sigma_y_) - np.sum(
            np.log(self.y_scale_)
        )

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)

    def cde_error(self, X, Y) -> float:
        """Held-out squared-loss error of Table 11.1 / §11.3.1 (lower is better).

        ``1/2 mean_i ∫ p-hat(y|x_i)^2 dy - mean_i p-hat(y_i|x_i)`` in the original units of
        ``Y``, in closed form: for the mixture ``sum_l w_l N(y; v_l, sigma^2 I)`` the
        integral is ``w^T G w`` with ``G_ll' = N(v_l; v_l', 2 sigma^2 I)``. What
        :meth:`score` used to return.
        """
        log_w = self._log_weights(X)
        ys = self._standardise_y(Y, log_w.shape[0])
        crit = mixture_criterion(log_w, self.active_centers_y_, ys, self.sigma_y_)
        return float(crit / np.prod(self.y_scale_))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw ``y ~ p-hat(y | x_i)`` for each row of ``X`` (§10.1.3: sampling is direct).

        Picks centre ``l`` with probability ``w_l(x) ∝ alpha_l K_x(x)_l``
        (:meth:`sample_components`, by the ``sampler`` chosen), draws
        ``y_s = v_l + sigma_y eps`` with ``eps ~ N(0, I)`` and returns
        ``y_mean_ + y_scale_ * y_s``. Random numbers used, in order: ``rng.random(n)``
        (the centre), then ``rng.standard_normal((n, dy))``; the same seed gives the same
        samples, and both samplers read the same numbers (with one seed their draws differ
        only in the rows where truncation moved the pick, at most ``sampler_tol`` of them
        in expectation).

        Parameters
        ----------
        X : array_like (n, dx)
        rng : numpy.random.Generator or seed

        Returns
        -------
        ndarray (n, dy)
        """
        rng = np.random.default_rng(rng)
        pick, _ = self.sample_components(X, rng)
        v = self.active_centers_y_[pick]
        ys = v + self.sigma_y_ * rng.standard_normal(v.shape)
        return self.y_mean_ + self.y_scale_ * ys

    def sample_components(self, X, rng=None) -> tuple[np.ndarray, np.ndarray]:
        """The mixture component of each row's draw and the bound on the mass dropped.

        ``"exact"``: the weights are computed in float32 from one matrix product with
        ``sample_coef_`` (``||x - u||^2 = ||x||^2 - 2 x.u + ||u||^2``), in row chunks small
        enough to stay in cache, over the active centres only. The centre is drawn by
        inverting the cumulative weights in two levels: a block of 64 centres from the
        block sums, then a centre inside the block.

        ``"truncated"``: the same float32 log-weights ``z_l`` (the matrix product is the
        whole cost that remains), in larger chunks; a centre is kept when
        ``z_l >= max_l' z_l' + log(sampler_tol / B_active)``, and only the kept ones are
        exponentiated and searched. The bound returned for a row is
        ``(B_active - kept) * sampler_tol / B_active * exp(max z) / sum_kept exp(z)``,
        at least the dropped mass (the total variation distance to the exact component
        distribution) and at most ``sampler_tol``.

        With either sampler a row whose weights all underflow in float32 (largest weight
        under 1e-20: an ``x`` far from every centre) is redone exactly in float64 log space
        (its bound is 0), so every row gets a valid draw. Uses ``rng.random(n)``.

        Parameters
        ----------
        X : array_like (n, dx)
        rng : numpy.random.Generator or seed

        Returns
        -------
        pick : ndarray of int (n,)
            Indices into the active centres (``active_centers_y_``, ``active_``).
        dropped : ndarray (n,)
            The bound on each row's dropped mass (zeros with ``sampler="exact"``).
        """
        rng = np.random.default_rng(rng)
        check_fitted(self, "alpha_")
        self._check_sampler()
        X = check_x(X, self.centers_x_.shape[1])
        xs = (X - self.x_mean_) / self.x_scale_
        u = rng.random(xs.shape[0])
        if self.sampler == "exact":
            pick, lost = _draw_centres(xs, self.sample_coef_, self.active_.size, u)
            dropped = np.zeros(xs.shape[0])
        else:
            pick, dropped, lost = _draw_truncated(
                xs, self.sample_coef_, self.active_.size, u, float(self.sampler_tol)
            )
        if lost.size:
            log_w = log_mixture_weights(
                -sq_dist(xs[lost], self.active_centers_x_) / (2.0 * self.sigma_**2),
                self.active_log_alpha_,
            )
            w = np.exp(log_w)
            pick[lost] = _inverse_cdf(w, u[lost] * w.sum(1))
            dropped[lost] = 0.0
        return pick, dropped

    def _check_sampler(self) -> None:
        if self.sampler not in _SAMPLERS:
            raise ValueError(f"sampler must be one of {_SAMPLERS}, got {self.sampler!r}")
        tol = self.sampler_tol
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1:
            raise ValueError(f"sampler_tol must be a number in (0, 1), got {tol!r}")

    def _standardise_y(self, Y, n: int) -> np.ndarray:
        Y = check_x(Y, self.centers_y_.shape[1], name="Y")
        if Y.shape[0] != n:
            raise ValueError(f"Y has {Y.shape[0]} rows, expected {n} to match X")
        return (Y - self.y_mean_) / self.y_scale_


_WIDTHS = ("shared", "separate", "per_input")
"""The values of ``LSCDE(widths=...)``."""

