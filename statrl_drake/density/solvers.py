"""The ridge solves of LSCDE (book §10.1.3) and their held-out criteria.

``alpha(lam) = max(0, (U-hat + lam I)^-1 h-hat)`` for a path of ``lam`` values
(:func:`alpha_path`), the eigendecomposition that does not give up on badly scaled kernel
matrices (:func:`symmetric_eigh`) and the cross-validation criteria of every ``lam`` of a
fold at once (:func:`heldout_lscde`, :func:`heldout_lscde_nll`).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eigh
from scipy.special import logsumexp

from statrl_drake.density.kernels import log_mixture_weights, mixture_criterion, sq_dist

__all__ = ["alpha_path", "heldout_lscde", "heldout_lscde_nll", "symmetric_eigh"]


_CHOLESKY_MAX_LAMS = 12
"""Up to this many ``lam`` values, solve by Cholesky factorisations instead of one ``eigh``.

A B x B ``eigh`` costs about 12 Cholesky factorisations of the same size (scipy/OpenBLAS,
measured by ``experiments/bench/bench_lscde.py``)."""
_ILL_CONDITIONED = 1e12
_CG_MAX_ITER = 40
"""Preconditioned CG iterations tried for one ``lam`` before factorising it directly.

An iteration on the block of the other ``lam`` costs about ``4 B^2`` flops per ``lam``
against ``B^3 / 3`` for a factorisation. On the 9-joint humanoid's synthetic data
(``bench_lscde``, 2,500 samples and centres, 9 x 9 grid, 5 folds) 20 iterations left 5
``lam`` to their own factorisations (51 in all), 40 none (46: one per width and fold and
the final fit), and the cross-validation took 10 % less CPU time with the same choice; at
5,000 samples and centres 51 factorisations instead of 55."""
_CG_MIN_CENTRES = 1000
"""Below this many centres every ``lam`` is factorised: an iteration of CG costs about
``6 B^2`` flops against ``B^3 / 3`` for a factorisation, so ``_CG_MAX_ITER`` failed
iterations waste a third of a factorisation at ``B = 1000`` and more below."""
_BATCHED_CRITERION_MIN_CENTRES = 1000
"""From this many centres cross-validation scores all ``lam`` of a fold at once, in linear
space with a log-space fallback (:func:`heldout_lscde_nll`, :func:`heldout_lscde`: two
``(n_fold, B) x (B, n_lam)`` products); below it, one ``lam`` at a time in log space, as
the stored ch. 10 and 11 runs were computed (the two agree to about 1e-15 relative)."""
_CG_TOL = 1e-15
"""CG stops at a normwise backward error ``||r|| / (||A|| ||x|| + ||h||)`` below this (with
``||U||_inf`` for ``||U||_2``), about that of a Cholesky solve: on kernel matrices with
``B = 1500`` the solutions agree with the factorised ones to ~1e-13 relative."""


def alpha_path(u: np.ndarray, h: np.ndarray, lams, warn: bool = False) -> np.ndarray:
    """``max(0, (U + lam I)^-1 h)`` for every ``lam``; shape ``(B, len(lams))``.

    Few positive ``lam``: :func:`_shifted_solves` (one Cholesky factorisation, the other
    ``lam`` by CG preconditioned with it, a factorisation of their own where CG is slow).
    Otherwise (or if a factorisation fails) one eigendecomposition
    ``U = Q diag(e) Q^T`` serves the whole path,
    ``(U + lam I)^-1 h = Q diag(1 / (e + lam)) Q^T h``; ``lam = 0`` on a singular ``U``
    gives the minimum-norm solution. ``warn``: a RuntimeWarning when ``U + lam I`` has a
    condition number above 1e12 (the solution is then dominated by rounding).
    """
    lams = np.asarray(lams, dtype=float)
    if len(lams) <= _CHOLESKY_MAX_LAMS and np.all(lams > 0):
        try:
            return np.maximum(0.0, _shifted_solves(u, h, lams, warn))
        except np.linalg.LinAlgError:
            pass  # U + lam I numerically indefinite: the eigen path below handles it
    e, q = symmetric_eigh(u)
    qh = q.T @ h
    denom = e[:, None] + lams[None, :]
    tiny = np.finfo(float).eps * max(float(np.abs(e).max()), 1e-300) * len(e)
    if warn:
        for lam in lams:
            _warn_conditioning((e.max() + lam) / max(e.min() + lam, tiny), lam)
    inv = np.where(np.abs(denom) > tiny, 1.0 / np.where(denom == 0, 1.0, denom), 0.0)
    return np.maximum(0.0, q @ (inv * qh[:, None]))


def _shifted_solves(u: np.ndarray, h: np.ndarray, lams: np.ndarray, warn: bool) -> np.ndarray:
    """``(U + lam I)^-1 h`` for a few positive ``lam``, without a factorisation per ``lam``.

    The middle ``lam`` of the grid is solved by Cholesky; every other ``lam`` then by
    conjugate gradients preconditioned with that factor and started from its solution, all
    in one block (:func:`_block_pcg`): the preconditioned matrix has eigenvalues
    ``(e + lam) / (e + lam0)``, all near 1 where ``e >> lam, lam0`` and near
    ``lam / lam0`` where ``e << lam, lam0``, so CG needs a few iterations unless many
    eigenvalues of ``U`` lie between the two. A ``lam`` whose CG does not reach the
    backward error of a Cholesky solve (``_CG_TOL``) in ``_CG_MAX_ITER`` iterations is
    redone in a sweep outwards from the middle, on each side: the first such ``lam`` is
    factorised and preconditions the next ones, and so on. At most two factors are held at
    a time. Below ``_CG_MIN_CENTRES`` centres every ``lam`` is factorised.
    ``LinAlgError`` if a factorisation fails.
    """
    b = len(h)
    out = np.empty((b, len(lams)))

    def factorise(j: int):
        a = u.copy()
        a.flat[:: b + 1] += lams[j]
        c = cho_factor(a, lower=True, overwrite_a=True, check_finite=False)
        if warn:
            d = np.abs(np.diag(c[0]))
            _warn_conditioning((d.max() / d.min()) ** 2, lams[j])
        out[:, j] = cho_solve(c, h, check_finite=False)
        return c

    if b < _CG_MIN_CENTRES:
        for j in range(len(lams)):
            factorise(j)
        return out
    order = np.argsort(lams, kind="stable")
    m = (len(lams) - 1) // 2
    mid = int(order[m])
    mid_factor = factorise(mid)
    norm_u = float(np.abs(u).sum(axis=1).max())
    norm_h = float(np.linalg.norm(h))
    # every other lam in one block with the middle factor; what it leaves unsolved is
    # swept outwards, side by side, each failure factorised and preconditioning the rest
    others = [int(j) for j in order if j != mid]
    if not others:
        return out
    xs, ok = _block_pcg(u, lams[others], h, mid_factor, out[:, mid], norm_u, norm_h)
    for col, j in enumerate(others):
        if ok[col]:
            out[:, j] = xs[:, col]
    unsolved = {j for col, j in enumerate(others) if not ok[col]}
    for side in (order[m + 1 :], order[:m][::-1]):
        factor, start, pending = None, out[:, mid], [int(j) for j in side if j in unsolved]
        while pending:
            if factor is None:
                factor = factorise(pending[0])
                start, pending = out[:, pending[0]], pending[1:]
                continue
            xs, ok = _block_pcg(u, lams[pending], h, factor, start, norm_u, norm_h)
            for col, j in enumerate(pending):
                if ok[col]:
                    out[:, j] = xs[:, col]
            failed = [j for col, j in enumerate(pending) if not ok[col]]
            if not failed:
                break
            # the failed lam nearest the factorised one gets its own factor, which then
            # preconditions the other failed ones
            factor = factorise(failed[0])
            start, pending = out[:, failed[0]], failed[1:]
    return out


def _block_pcg(u, lams, h, factor, x0, norm_u: float, norm_h: float):
    """CG on ``(U + lam_k I) x_k = h`` for every ``lam_k`` at once, preconditioned by
    ``factor`` and started at ``x0``.

    Each column runs its own CG; the products with ``U`` and the triangular solves are
    done for all columns together (one pass over each B x B matrix per iteration instead of
    one per ``lam``). Returns ``(X (B, k), converged (k,))``: a column that has not reached
    ``_CG_TOL`` in ``_CG_MAX_ITER`` iterations, or whose CG broke down, is not converged.
    """
    lams = np.asarray(lams, dtype=float)
    x = np.repeat(x0[:, None], len(lams), axis=1)
    r = h[:, None] - (u @ x + lams * x)
    z = cho_solve(factor, r, check_finite=False)
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    converged = np.zeros(len(lams), dtype=bool)
    failed = np.zeros(len(lams), dtype=bool)
    for iteration in range(_CG_MAX_ITER + 1):
        # ||U||_inf bounds ||U||_2 (U is symmetric)
        bound = _CG_TOL * ((norm_u + lams) * np.linalg.norm(x, axis=0) + norm_h)
        converged |= ~failed & (np.linalg.norm(r, axis=0) <= bound)
        failed |= ~converged & ~(rz > 0)
        active = ~(converged | failed)
        if not active.any() or iteration == _CG_MAX_ITER:
            break
        ap = u @ p + lams * p
        curv = np.einsum("ij,ij->j", p, ap)
        failed |= active & ~(curv > 0)
        active &= ~failed
        step = np.where(active, rz / np.where(active, curv, 1.0), 0.0)
        x += step * p
        r -= step * ap
        z = cho_solve(factor, r, check_finite=False)
        rz_new = np.einsum("ij,ij->j", r, z)
        beta = np.where(active, rz_new / np.where(active, rz, 1.0), 0.0)
        p *= beta
        p += z
        rz = np.where(active, rz_new, rz)
    return x, converged


_EIGH_DRIVERS = ("evd", "evr", "ev")
"""LAPACK symmetric eigensolvers tried in turn by :func:`symmetric_eigh`."""


def symmetric_eigh(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``eigh`` of a finite symmetric matrix that does not give up on badly scaled ones.

    First LAPACK's divide and conquer (``driver="evd"``, the fastest; numpy's ``eigh`` is
    the same family). Kernel Gram products with narrow widths have many exact zeros and
    subnormal entries, on which its iteration can stop with "Eigenvalues did not
    converge" (seen in about 1 of 9 SMI fits on integer-valued regression data); then
    the relatively robust representations driver (``"evr"``) and the QR iteration
    (``"ev"``) are tried, first on ``u`` and then on ``u`` with its subnormal entries set
    to 0 (a change below ``2.3e-308`` per entry, far under the rounding of any entry that
    matters). Only when all of those fail is ``LinAlgError`` raised, naming what was tried.

    Returns
    -------
    (eigenvalues ascending, eigenvectors as columns)
    """
    errors = []
    flushed = None
    for matrix in ("as given", "subnormals flushed"):
        if matrix == "subnormals flushed":
            flushed = np.where(np.abs(u) < np.finfo(float).tiny, 0.0, u)
            if np.array_equal(flushed, u):
                break
        a = u if flushed is None else flushed
        for driver in _EIGH_DRIVERS:
            try:
                return eigh(a, driver=driver, check_finite=False)
            except (np.linalg.LinAlgError, ValueError) as err:
                errors.append(f"{driver} ({matrix}): {err}")
    raise np.linalg.LinAlgError(
        f"symmetric eigendecomposition of a {u.shape} matrix failed: " + "; ".join(errors)
    )


def _warn_conditioning(cond: float, lam: float) -> None:
    if not cond < _ILL_CONDITIONED:
        warnings.warn(
            f"LSCDE: U-hat + lam I is ill-conditioned (condition number ~{cond:.1e} at "
            f"lam={lam:g}); consider a larger lam",
            RuntimeWarning,
            stacklevel=3,
        )


def heldout_lscde(log_kx, ly, alphas, Yc, Y, sigma: float) -> np.ndarray:
    """The LSCDE criterion of every column of ``alphas`` (B, L) on held-out pairs; (L,).

    For ``p-hat(y|z) = sum_b a_b K_b(z) L_b(y) / ((sqrt(2 pi) s)^dy sum_b a_b K_b(z))`` the
    integral ``∫ p-hat^2 dy`` is ``(K a)^T E (K a) / norm^2`` with the ``E`` of U-hat, so all
    ``lam`` are scored with a few matrix products. Both ratios are invariant to rescaling a
    row of ``K``, so each row is divided by its largest entry first (no underflow for far
    queries); a pair whose active centres still underflow is scored in log space.
    """
    dy = Y.shape[1]
    kx = np.exp(log_kx - log_kx.max(axis=1, keepdims=True))
    E = (np.sqrt(np.pi) * sigma) ** dy * np.exp(-sq_dist(Yc, Yc) / (4.0 * sigma**2))
    den = (np.sqrt(2.0 * np.pi) * sigma) ** dy * (kx @ alphas)
    num = (kx * ly) @ alphas
    out = np.empty(alphas.shape[1])
    for j in range(alphas.shape[1]):
        act = alphas[:, j] > 0
        if not np.any(act):
            out[j] = np.inf
        elif np.all(den[:, j] > 1e-250):
            w = kx * (alphas[:, j] / den[:, j, None])  # normalised before squaring
            out[j] = np.mean(0.5 * np.sum((w @ E) * w, axis=1) - num[:, j] / den[:, j])
        else:
            log_w = log_mixture_weights(log_kx[:, act], np.log(alphas[act, j]))
            out[j] = mixture_criterion(log_w, Yc[act], Y, sigma)
    return out


def heldout_lscde_nll(log_kx, ly, alphas, Yc, Y, sigma: float, per_point: bool = False):
    """Held-out ``-mean log p-hat(y_i|z_i)`` of every column of ``alphas`` (B, L); (L,).

    Fast path in linear space with each row of ``K`` divided by its largest entry (the
    ratio ``p-hat`` is invariant to it); a column with an underflowing numerator or
    denominator is redone in log space (``logsumexp`` over the centres). ``per_point``:
    every pair's ``-log p-hat``, ``(n, L)``, instead of the mean.
    """
    dy = Y.shape[1]
    const = dy * np.log(np.sqrt(2.0 * np.pi) * sigma)
    kx = np.exp(log_kx - log_kx.max(axis=1, keepdims=True))
    num, den = (kx * ly) @ alphas, kx @ alphas
    out = np.empty((Y.shape[0], alphas.shape[1]))
    for j in range(alphas.shape[1]):
        act = alphas[:, j] > 0
        if not np.any(act):
            out[:, j] = np.inf
        elif np.all(num[:, j] > 1e-290) and np.all(den[:, j] > 1e-290):
            out[:, j] = -(np.log(num[:, j]) - np.log(den[:, j])) + const
        else:
            log_a = np.log(alphas[act, j])
            log_ly = -sq_dist(Y, Yc[act]) / (2.0 * sigma**2)
            log_num = logsumexp(log_kx[:, act] + log_ly + log_a, axis=1)
            log_den = logsumexp(log_kx[:, act] + log_a, axis=1)
            out[:, j] = -(log_num - log_den) + const
    return out if per_point else out.mean(axis=0)
