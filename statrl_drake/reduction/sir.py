"""Sliced inverse regression (SIR, Li 1991): a classical sufficient-dimension-reduction baseline.

Not a method of the book: the outside reference for SCE / SMI in Tables 11.1 / 11.2. With
the inputs whitened, ``u = Sigma^{-1/2} (x - mean)``, the inverse regression curve
``E[u | y]`` lies in the central subspace (under the linearity condition, e.g. elliptical
``x``); SIR estimates it by the slice means ``m_h`` of ``u`` over ``H`` slices of ``y`` and
takes the top eigenvectors of ``M = sum_h p_h m_h m_h^T``. A one-dimensional ``y`` is sliced
by its rank into near-equal slices (ties kept together); a multi-dimensional ``y`` by
k-means on its standardised coordinates (a common extension). SIR cannot see directions
along which ``E[u | y]`` is flat, e.g. ``y = x1^2 + e`` with symmetric ``x1``.

:class:`SIRReducer` has the reducer interface of :class:`statrl_drake.reduction.SCEReducer`
(``components_`` acting on standardised inputs, ``components_path_`` for every candidate
dimension, ``subspace_`` in the original coordinates), so ``ReducedDensity(...,
select="estimator")`` chooses its dimension by the estimator's cross-validation, as for
SCE and SMI.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.vq import kmeans2

from statrl_drake.density.base import ParamsMixin
from statrl_drake.density.solvers import symmetric_eigh
from statrl_drake.density.validation import as_2d, check_x, check_xy, standardiser
from statrl_drake.reduction.reducers import component_candidates

__all__ = ["SIRReducer"]


class SIRReducer(ParamsMixin):
    """Sliced inverse regression.

    Parameters
    ----------
    n_components : int, optional
        ``d_z``. ``None``: a projection for every value of ``candidate_components`` is kept
        in ``components_path_`` and ``components_`` is the largest (SIR's eigenvalues do not
        choose a dimension here; ``ReducedDensity(select="estimator")`` does).
    n_slices : int
        Slices ``H`` of ``y`` (at most ``n / 2``).
    candidate_components : array_like of int, optional
        Dimensions kept when ``n_components=None``; default ``1 .. d_x``.
    random_state : int or numpy.random.Generator, optional
        Seeds the k-means slicing of a multi-dimensional ``y``.

    Attributes
    ----------
    directions_ : ndarray (d_x, d_x)
        Columns: the SIR directions in standardised input coordinates, by decreasing
        eigenvalue.
    eigenvalues_ : ndarray (d_x,)
        The eigenvalues of ``M``, decreasing.
    components_ : ndarray, shape ``(n_components_, d_x)``
        Orthonormal rows spanning the leading directions, acting on standardised inputs.
    components_path_ : dict
        ``d -> components`` for every candidate dimension.
    subspace_ : ndarray, shape ``(n_components_, d_x)``
        Orthonormal basis of the subspace of the original inputs (for ``Error_DR``).
    n_components_ : int
    slices_ : ndarray of int (n,)
    x_mean_, x_scale_ : ndarray (d_x,)
    """

    def __init__(
        self,
        n_components: int | None = None,
        n_slices: int = 10,
        candidate_components=None,
        random_state=None,
    ) -> None:
        self.n_components = n_components
        self.n_slices = n_slices
        self.candidate_components = candidate_components
        self.random_state = random_state

    def fit(self, X, Y) -> SIRReducer:
        """Whiten, slice, eigendecompose the slice-mean covariance."""
        X, Y = check_xy(X, Y)
        n, d_x = X.shape
        h = int(self.n_slices)
        if not 2 <= h <= n // 2:
            raise ValueError(f"n_slices must be in [2, n/2 = {n // 2}], got {self.n_slices}")
        dims = self._dims(d_x)
        self.x_mean_, self.x_scale_ = standardiser(X)
        xs = (X - self.x_mean_) / self.x_scale_
        e, q = symmetric_eigh(np.cov(xs, rowvar=False).reshape(d_x, d_x))
        keep = e > 1e-10 * max(float(e.max()), 1e-300)  # collinear inputs: a pseudo-inverse
        inv_sqrt = (q[:, keep] / np.sqrt(e[keep])) @ q[:, keep].T
        u = xs @ inv_sqrt
        self.slices_ = self._slice(Y, h)
        m = np.zeros((d_x, d_x))
        for s in np.unique(self.slices_):
            rows = self.slices_ == s
            mean = u[rows].mean(axis=0)
            m += rows.mean() * np.outer(mean, mean)
        ev, vec = symmetric_eigh(m)
        order = np.argsort(ev)[::-1]
        self.eigenvalues_ = ev[order]
        # back to standardised x: beta = Sigma^{-1/2} eta spans the central subspace there
        self.directions_ = inv_sqrt @ vec[:, order]
        self.components_path_ = {d: _row_basis(self.directions_[:, :d].T) for d in dims}
        self.n_components_ = dims[-1]
        self.components_ = self.components_path_[self.n_components_]
        self.subspace_ = _row_basis(self.components_ / self.x_scale_[None, :])
        return self

    def _dims(self, d_x: int) -> list[int]:
        return component_candidates(self.n_components, self.candidate_components, d_x)

    def _slice(self, Y: np.ndarray, h: int) -> np.ndarray:
        if Y.shape[1] == 1:
            # slices by rank; a tie never straddles two slices
            values, inverse = np.unique(Y[:, 0], return_inverse=True)
            cum = np.cumsum(np.bincount(inverse)) / len(Y)
            edges = np.searchsorted(cum, np.arange(1, h) / h)
            return np.searchsorted(np.unique(edges), np.arange(len(values)))[inverse]
        ys = (Y - Y.mean(axis=0)) / np.where(Y.std(axis=0) > 0, Y.std(axis=0), 1.0)
        rng = np.random.default_rng(self.random_state)
        _, labels = kmeans2(ys, h, minit="++", seed=rng)
        return labels

    def transform(self, X) -> np.ndarray:
        """``z = W (x - x_mean_) / x_scale_`` for each row, shape ``(n, n_components_)``."""
        if not hasattr(self, "components_"):
            raise RuntimeError("SIRReducer is not fitted; call fit(X, Y) first")
        X = check_x(as_2d(X, "X"), self.components_.shape[1])
        return ((X - self.x_mean_) / self.x_scale_) @ self.components_.T

    def fit_transform(self, X, Y) -> np.ndarray:
        """``fit(X, Y).transform(X)``."""
        return self.fit(X, Y).transform(X)


def _row_basis(A: np.ndarray) -> np.ndarray:
    """Orthonormal rows spanning the row space of ``A``."""
    q, r = np.linalg.qr(A.T)
    return (q * np.where(np.diag(r) < 0, -1.0, 1.0)).T
