"""The least-squares criteria that SCE and SMI dimension reduction maximise (book §11.2).

For a projection ``z = W x`` both methods fit a kernel model with Gaussian bases
``phi_b(z, y) = K_b(z) L_b(y)``, ``K_b(z) = exp(-||z - z_b||^2 / (2 sigma^2))``,
``L_b(y) = exp(-||y - y_b||^2 / (2 sigma^2))``, centred on ``B`` subsampled training pairs
``(z_b, y_b) = (W x_b, y_b)``, by the ridge solution ``alpha = (U + lam I)^-1 v`` with

    v_b    = 1/n sum_m K_b(z_m) L_b(y_m)                      (the book's v-hat)
    U_bb'  = 1/n sum_m K_b(z_m) K_b'(z_m) * E_bb'

and maximise ``S(W) = v^T (U + lam I)^-1 v``. The two methods differ only in ``E``, the
``y`` part of ``U``:

- SCE (§11.2.1, LSCDE, Tangkaratt et al. 2015): the ``y``-integral of ``L_b L_b'`` under the
  Lebesgue measure, ``E_bb' = (sqrt(pi) sigma)^dy exp(-||y_b - y_b'||^2 / (4 sigma^2))``.
  Then ``SCE-hat = -S / 2``.
- SMI (§11.2.3, LSMI / LSDR, Suzuki & Sugiyama 2013): the same integral under the empirical
  ``p(y)``, ``E_bb' = 1/n sum_j L_b(y_j) L_b'(y_j)``, which makes ``U`` the LSMI matrix
  ``H-hat`` of the density-ratio model ``r(z, y) = alpha^T phi(z, y)``. Then
  ``SMI-hat = S / 2 - 1 / 2``.

This is the book's remark in §11.2.3 made concrete: SCE integrates ``y`` against a flat
measure where SMI integrates it against ``p(y)``.

The gradient (§11.2.2) with the centres moving with ``W`` (``z_b = W x_b``) and ``sigma``,
``lam`` held fixed is::

    dS/dW = 2 (dv/dW)^T alpha - alpha^T (dU/dW) alpha        (the v-hat and U-hat terms)
          = -(1 / sigma^2) W sum_{m,b} C_mb (x_m - x_b)(x_m - x_b)^T,
    C_mb  = (2/n) alpha_b K_b(z_m) (L_b(y_m) - q_mb),   q = (K * alpha) E,

and the double sum is assembled from four matrix products (no loop over entries or
samples).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve

from statrl_drake.density.kernels import sq_dist
from statrl_drake.value.solvers import guarded_solve

__all__ = ["KINDS", "SubspaceCriterion"]

KINDS = ("sce", "smi")


def y_gram(kind: str, Y: np.ndarray, Yc: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """``L`` (n, B) and the ``y`` factor ``E`` (B, B) of ``U`` for criterion ``kind``."""
    L = np.exp(-sq_dist(Y, Yc) / (2.0 * sigma**2))
    if kind == "sce":
        dy = Y.shape[1]
        E = (np.sqrt(np.pi) * sigma) ** dy * np.exp(-sq_dist(Yc, Yc) / (4.0 * sigma**2))
    elif kind == "smi":
        E = L.T @ L / Y.shape[0]
    else:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    return L, E


def ridge_solve(a: np.ndarray, b: np.ndarray, name: str) -> np.ndarray:
    """Solve the symmetric positive (semi-)definite ``a x = b`` by Cholesky.

    Falls back to :func:`statrl_drake.value.solvers.guarded_solve` (which adds a ridge and
    warns with ``IllConditionedWarning``) when the factorisation fails.
    """
    try:
        x = cho_solve(cho_factor(a, lower=True, check_finite=True), b)
    except LinAlgError:
        x, _ = guarded_solve(a, b, name=name)
    if not np.all(np.isfinite(x)):
        raise FloatingPointError(f"{name}: the solution is not finite")
    return x


class SubspaceCriterion:
    """``S(W) = v(W)^T (U(W) + lam I)^-1 v(W)`` and its gradient, for fixed data and widths.

    Parameters
    ----------
    X : ndarray (n, d_x)
        Inputs (already standardised by the caller).
    Y : ndarray (n, d_y)
        Outputs (already standardised by the caller).
    centers : ndarray of int (B,)
        Indices of the training pairs the kernels are centred on.
    sigma : float
        Shared Gaussian width of the ``z`` and ``y`` kernels.
    lam : float
        Ridge parameter, ``>= 0``.
    kind : {"sce", "smi"}
        Which ``y`` factor ``E`` (see the module docstring).
    """

    def __init__(self, X, Y, centers, sigma: float, lam: float, kind: str = "sce") -> None:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be finite and > 0, got {sigma}")
        if not (np.isfinite(lam) and lam >= 0):
            raise ValueError(f"lam must be finite and >= 0, got {lam}")
        self.X = np.asarray(X, dtype=float)
        self.Y = np.asarray(Y, dtype=float)
        self.centers = np.asarray(centers, dtype=int)
        self.Xc = self.X[self.centers]
        self.sigma = float(sigma)
        self.lam = float(lam)
        self.kind = kind
        self.L, self.E = y_gram(kind, self.Y, self.Y[self.centers], self.sigma)

    def _solve(self, W: np.ndarray):
        W = np.asarray(W, dtype=float)
        if W.ndim != 2 or W.shape[1] != self.X.shape[1]:
            raise ValueError(f"W has shape {W.shape}, expected (d_z, {self.X.shape[1]})")
        n = self.X.shape[0]
        Z = self.X @ W.T
        K = np.exp(-sq_dist(Z, Z[self.centers]) / (2.0 * self.sigma**2))
        U = (K.T @ K / n) * self.E
        v = (K * self.L).mean(axis=0)
        U[np.diag_indices_from(U)] += self.lam
        alpha = ridge_solve(U, v, name=f"{self.kind.upper()} (U + lam I)")
        return K, v, alpha

    def value(self, W: np.ndarray) -> float:
        """``S(W)``."""
        _, v, alpha = self._solve(W)
        return float(v @ alpha)

    def value_and_grad(self, W: np.ndarray) -> tuple[float, np.ndarray]:
        """``S(W)`` and the Euclidean gradient ``dS/dW`` of shape ``(d_z, d_x)``."""
        K, v, alpha = self._solve(W)
        n = self.X.shape[0]
        q = (K * alpha) @ self.E
        C = (2.0 / n) * alpha[None, :] * K * (self.L - q)
        r, c = C.sum(axis=1), C.sum(axis=0)
        P = self.X.T @ (C @ self.Xc)
        M = (self.X.T * r) @ self.X + (self.Xc.T * c) @ self.Xc - P - P.T
        grad = -(np.asarray(W, dtype=float) @ M) / self.sigma**2
        return float(v @ alpha), grad

    def alpha(self, W: np.ndarray) -> np.ndarray:
        """The ridge coefficients ``(U + lam I)^-1 v`` at ``W``."""
        return self._solve(W)[2]
