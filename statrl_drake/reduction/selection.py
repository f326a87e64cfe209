"""K-fold cross-validation of ``(sigma, lam)`` for the SCE and SMI criteria on a projection.

Both score every pair of a ``sigmas x lams`` grid on the held-out folds, with the kernel
centres shared by all folds (as :class:`statrl_drake.density.LSCDE` does):

- :func:`lscde_cv` — the held-out negative log-likelihood (``loss="kl"``) or the held-out
  LSCDE criterion (``loss="squared"``)
  ``1/2 mean_i ∫ p-hat(y|z_i)^2 dy - mean_i p-hat(y_i|z_i)`` of the normalised estimate with
  ``alpha-hat = max(0, alpha-tilde)`` (Table 11.1's error). With the squared loss the
  minimum is the cross-validated SCE estimate: the criterion estimates
  ``SCE(y|z) + 1/2 E_z ∫ (p-hat - p)^2 dy``, so it is comparable across projections,
  widths and dimensions.
- :func:`lsmi_cv` — the held-out LSMI criterion ``1/2 alpha^T H_te alpha - h_te^T alpha``
  of the density-ratio fit (Suzuki & Sugiyama 2013), an estimate of
  ``-SMI(z, y) - 1/2`` plus the fit's squared error.

The ``lam`` path of one ``sigma`` and fold comes from one eigendecomposition
(:func:`ridge_path`: the eigen path of :func:`statrl_drake.density.solvers.alpha_path`
without its clipping).
"""

from __future__ import annotations

import numpy as np

from statrl_drake.density.kernels import sq_dist
from statrl_drake.density.solvers import heldout_lscde, heldout_lscde_nll, symmetric_eigh

__all__ = ["heldout_lscde", "heldout_lscde_nll", "lscde_cv", "lsmi_cv", "ridge_path", "sigma_grid"]


def ridge_path(u: np.ndarray, h: np.ndarray, lams) -> np.ndarray:
    """``(u + lam I)^-1 h`` for every ``lam`` from one ``eigh``; shape ``(B, len(lams))``.

    The eigendecomposition is :func:`statrl_drake.density.solvers.symmetric_eigh`, which
    falls back to other LAPACK drivers where divide and conquer does not converge (SMI's
    ``H-hat``, a product of two kernel Grams, is often full of zeros and subnormals).
    Directions with ``e + lam`` at round-off level (``lam = 0`` on a singular ``u``) are
    dropped, giving the minimum-norm solution instead of an overflow.
    """
    e, q = symmetric_eigh(u)
    qh = q.T @ h
    denom = e[:, None] + np.asarray(lams, dtype=float)[None, :]
    tiny = np.finfo(float).eps * max(float(np.abs(e).max()), 1e-300) * len(e)
    inv = np.where(np.abs(denom) > tiny, 1.0 / np.where(denom == 0, 1.0, denom), 0.0)
    return q @ (inv * qh[:, None])


def sigma_grid(Z: np.ndarray, Y: np.ndarray, centers: np.ndarray, factors) -> np.ndarray:
    """``factors`` times the median distance between centres of the joint vectors ``(z, y)``."""
    joint = np.hstack([Z[centers], Y[centers]])
    d2 = sq_dist(joint, joint)
    iu = np.triu_indices(len(joint), 1)
    med = float(np.sqrt(np.median(d2[iu]))) if len(joint) > 1 else 1.0
    return (med if med > 0 else 1.0) * np.asarray(factors, dtype=float)


def _fold_sums(kx, phi, folds):
    grams = [kx[f].T @ kx[f] for f in folds]
    sums = [phi[f].sum(axis=0) for f in folds]
    return grams, sum(grams), sums, phi.sum(axis=0)


def lscde_cv(Z, Y, centers, sigmas, lams, folds, loss: str = "squared") -> np.ndarray:
    """Mean held-out LSCDE loss, shape ``(len(sigmas), len(lams))`` (lower is better).

    ``loss="squared"``: the criterion of :func:`heldout_lscde`; ``loss="kl"``: the held-out
    negative log-likelihood of :func:`heldout_lscde_nll`. ``inf`` marks a pair whose
    coefficients were all clipped to zero on some fold.
    """
    if loss not in ("squared", "kl"):
        raise ValueError(f"loss must be 'squared' or 'kl', got {loss!r}")
    score = heldout_lscde if loss == "squared" else heldout_lscde_nll
    n, dy = Y.shape
    Zc, Yc = Z[centers], Y[centers]
    dz2, dy2, vv = sq_dist(Z, Zc), sq_dist(Y, Yc), sq_dist(Yc, Yc)
    out = np.zeros((len(sigmas), len(lams)))
    for i, s in enumerate(sigmas):
        log_kx = -dz2 / (2.0 * s**2)
        kx = np.exp(log_kx)
        ly = np.exp(-dy2 / (2.0 * s**2))
        phi = kx * ly
        E = (np.sqrt(np.pi) * s) ** dy * np.exp(-vv / (4.0 * s**2))
        grams, total_g, sums, total_h = _fold_sums(kx, phi, folds)
        for f, g, hf in zip(folds, grams, sums, strict=True):
            n_tr = n - len(f)
            alphas = np.maximum(
                0.0, ridge_path((total_g - g) / n_tr * E, (total_h - hf) / n_tr, lams)
            )
            out[i] += score(log_kx[f], ly[f], alphas, Yc, Y[f], s) / len(folds)
    return out


def lsmi_cv(Z, Y, centers, sigmas, lams, folds) -> np.ndarray:
    """Mean held-out LSMI criterion, shape ``(len(sigmas), len(lams))`` (lower is better)."""
    n = Y.shape[0]
    dz2, dy2 = sq_dist(Z, Z[centers]), sq_dist(Y, Y[centers])
    out = np.zeros((len(sigmas), len(lams)))
    for i, s in enumerate(sigmas):
        kx = np.exp(-dz2 / (2.0 * s**2))
        ly = np.exp(-dy2 / (2.0 * s**2))
        kk = [kx[f].T @ kx[f] for f in folds]
        ll = [ly[f].T @ ly[f] for f in folds]
        hs = [(kx[f] * ly[f]).sum(axis=0) for f in folds]
        kk_t, ll_t, h_t = sum(kk), sum(ll), sum(hs)
        for a, b, c, f in zip(kk, ll, hs, folds, strict=True):
            n_tr, n_te = n - len(f), len(f)
            H_tr = ((kk_t - a) / n_tr) * ((ll_t - b) / n_tr)
            alphas = ridge_path(H_tr, (h_t - c) / n_tr, lams)
            H_te = (a / n_te) * (b / n_te)
            crit = 0.5 * np.einsum("bl,bc,cl->l", alphas, H_te, alphas) - (c / n_te) @ alphas
            out[i] += crit / len(folds)
    return out
