"""A primal-dual interior point for the absolute and pinball losses (Frisch-Newton).

The absolute and pinball programs of ch. 6 are the linear programs of quantile regression, and
the method quantile regression uses for them is the primal-dual interior point of Koenker &
Portnoy (1997), "The Gaussian hare and the Laplacian tortoise" (R ``quantreg``'s ``"fn"``):
Mehrotra's predictor-corrector on the program in its bounded-variable form

    min_z  a^T u + b^T v + z^T P z   s.t.  X z - u + v = r,  u, v >= 0,

whose dual variable ``y`` (one per row) lives in the box ``-a <= y <= b``. Every Newton step
eliminates ``u``, ``v``, ``y`` and the slacks and leaves one dense ``k x k`` system
``(X^T D X + 2 P) dz = ...`` with a positive diagonal ``D``: one BLAS-3 product and one
Cholesky factorisation per iteration (the predictor and the corrector share the factor). A
general conic solver instead factorises the sparse KKT matrix of all ``T + k`` variables, in
which the dense ``T x k`` block of the design makes the factorisation its whole cost.

Conventions:

- ``a_t`` (cost of over-prediction, ``e_t = x_t^T z - r_t > 0``) and ``b_t`` (of
  under-prediction) are per row; the absolute loss has ``a = b = w``, the book's pinball
  ``a = 2 tau w``, ``b = 2 (1 - tau) w`` (see :mod:`statrl_drake.value.robust`).
- ``P`` is diagonal (ridge in an orthonormal basis); LASSO enters as ``k`` extra rows
  ``theta_j = 0`` with ``a = b = lam``, whose cost is ``lam |theta_j|``.
- The start is primal and dual feasible: ``z`` from least squares, ``u - v = X z - r`` with a
  positive shift, ``y = 0`` (strictly inside its box since ``a, b > 0``). Without ``P`` the
  primal and dual take their own step lengths, as in Koenker & Portnoy; with ``P`` one common
  step.
- Stopping: primal and dual residuals and the complementarity gap, each relative, below
  ``tol`` (the same criterion as Clarabel's ``tol_gap_rel`` / ``tol_feas``). Without ``P``
  the program is an LP, and the vertex the interior point converged to is then computed
  exactly from the ``k`` rows it interpolates (kept when its objective is not higher).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import linalg

__all__ = ["FNResult", "frisch_newton"]

# Fraction of the step to the boundary. Koenker & Portnoy take 0.99995; with a ridge penalty
# (one common step) that hugged the boundary and stalled at a relative gap of 4e-7 on a
# 60 x 6 test problem, while 0.99 converges there in 13 iterations and costs no iteration on
# the acrobot's LP (21).
_STEP = 0.99


@dataclass(frozen=True)
class FNResult:
    """``z`` at the optimum, the dual ``y``, the iterations taken and whether it converged."""

    z: np.ndarray
    y: np.ndarray
    iterations: int
    converged: bool
    solve_time: float
    gap: float


def _max_step(x: np.ndarray, dx: np.ndarray) -> float:
    """The largest ``alpha <= 1`` with ``x + alpha dx >= 0``."""
    neg = dx < 0
    if not neg.any():
        return 1.0
    return float(min(1.0, np.min(-x[neg] / dx[neg])))


def _normal_matrix(x: np.ndarray, d: np.ndarray, p2: np.ndarray | None) -> np.ndarray:
    """``X^T diag(d) X + 2 P`` (one symmetric rank-k update, the iteration's cost)."""
    xs = x * np.sqrt(d)[:, None]
    m = linalg.blas.dsyrk(1.0, xs, trans=1, lower=0)
    if p2 is not None:
        m[np.diag_indices_from(m)] += p2
    return m


def _factor(m: np.ndarray):
    """Cholesky of the normal matrix; near the optimum ``D`` spans many orders of magnitude,
    so a failed factorisation is retried with a growing diagonal shift (relative 1e-14 up)."""
    scale = max(float(np.max(np.abs(np.diag(m)))), 1e-300)
    shift = 0.0
    for _ in range(8):
        try:
            if shift:
                m = m.copy()
                m[np.diag_indices_from(m)] += shift
            return linalg.cho_factor(m, lower=False, overwrite_a=False, check_finite=False)
        except linalg.LinAlgError:
            shift = 1e-14 * scale if shift == 0.0 else shift * 100.0
    raise linalg.LinAlgError("the normal matrix X^T D X is not positive definite")


def _direction(x, factor, d, point, res, rcu, rcv):
    """The Newton direction for complementarity targets ``rcu``, ``rcv`` (see the derivation:
    ``(X^T D X + 2P) dz = -r_d + X^T D g`` with ``D = (U/S_u + V/S_v)^-1``)."""
    u, v, su, sv = point
    rp, rd, rsu, rsv = res
    g = -rp - (rcu + u * rsu) / su + (rcv + v * rsv) / sv
    dz = linalg.cho_solve(factor, -rd + x.T @ (d * g), check_finite=False)
    dy = d * (g - x @ dz)
    dsu = dy + rsu
    dsv = -dy + rsv
    du = -(rcu + u * dsu) / su
    dv = -(rcv + v * dsv) / sv
    return dz, dy, du, dv, dsu, dsv


def _steps(point, delta, common: bool) -> tuple[float, float]:
    """Primal and dual step lengths to the boundary (one common step when ``common``)."""
    u, v, su, sv = point
    du, dv, dsu, dsv = delta
    ap = min(_max_step(u, du), _max_step(v, dv))
    ad = min(_max_step(su, dsu), _max_step(sv, dsv))
    if common:
        ap = ad = min(ap, ad)
    return ap, ad


def frisch_newton(
    x: np.ndarray,
    r: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    p_diag: np.ndarray | None = None,
    *,
    tol: float = 1e-8,
    max_iter: int = 200,
) -> FNResult:
    """Minimise ``sum_t [a_t (e_t)_+ + b_t (e_t)_-] + z^T diag(p) z`` over ``z``, ``e = X z - r``.

    Parameters
    ----------
    x:
        ``(T, k)`` design (best conditioned, e.g. orthonormal columns).
    r:
        ``(T,)`` targets.
    a, b:
        ``(T,)`` positive costs of over- and under-prediction.
    p_diag:
        Optional ``(k,)`` non-negative diagonal of the quadratic penalty ``P``.
    tol, max_iter:
        Relative tolerance of the residuals and of the gap; iteration cap.

    Returns
    -------
    FNResult
        ``converged`` is ``False`` when ``max_iter`` was reached first (the caller decides).
    """
    t0 = time.perf_counter()
    n, k = x.shape
    p2 = None if p_diag is None or not np.any(p_diag) else 2.0 * np.asarray(p_diag, float)
    # Start: least squares (ridge-damped when penalised), then a shifted split of e.
    m0 = _normal_matrix(x, np.ones(n), p2)
    z = linalg.cho_solve(_factor(m0), x.T @ r)
    e = x @ z - r
    shift = max(0.1 * float(np.mean(np.abs(e))), 1e-6 * (1.0 + float(np.max(np.abs(r)))))
    u = np.maximum(e, 0.0) + shift
    v = np.maximum(-e, 0.0) + shift
    y = np.zeros(n)
    su, sv = a + y, b - y
    norm_r = 1.0 + float(np.linalg.norm(r))
    norm_c = 1.0 + float(np.linalg.norm(a)) + float(np.linalg.norm(b))
    converged, gap = False, np.inf
    it = 0
    for it in range(1, max_iter + 1):
        rp = x @ z - u + v - r
        rd = -(x.T @ y) if p2 is None else p2 * z - x.T @ y
        rsu = a + y - su
        rsv = b - y - sv
        comp = float(u @ su + v @ sv)
        pobj = float(a @ u + b @ v) + (0.0 if p2 is None else 0.5 * float(z @ (p2 * z)))
        gap = comp / (1.0 + abs(pobj))
        if (
            np.linalg.norm(rp) / norm_r < tol
            and (np.linalg.norm(rd) + np.linalg.norm(rsu) + np.linalg.norm(rsv)) / norm_c < tol
            and gap < tol
        ):
            converged = True
            it -= 1
            break
        d = 1.0 / (u / su + v / sv)
        factor = _factor(_normal_matrix(x, d, p2))
        point = (u, v, su, sv)
        res = (rp, rd, rsu, rsv)
        # Predictor (affine scaling), then Mehrotra's centring and second-order correction.
        dz, dy, du, dv, dsu, dsv = _direction(x, factor, d, point, res, u * su, v * sv)
        ap, ad = _steps(point, (du, dv, dsu, dsv), p2 is not None)
        mu = comp / (2 * n)
        mu_aff = float((u + ap * du) @ (su + ad * dsu) + (v + ap * dv) @ (sv + ad * dsv)) / (2 * n)
        sigma = (mu_aff / mu) ** 3
        rcu = u * su + du * dsu - sigma * mu
        rcv = v * sv + dv * dsv - sigma * mu
        dz, dy, du, dv, dsu, dsv = _direction(x, factor, d, point, res, rcu, rcv)
        ap, ad = _steps(point, (du, dv, dsu, dsv), p2 is not None)
        ap, ad = min(1.0, _STEP * ap), min(1.0, _STEP * ad)
        z = z + ap * dz
        u = u + ap * du
        v = v + ap * dv
        y = y + ad * dy
        su = su + ad * dsu
        sv = sv + ad * dsv
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(y))):
            break
    if converged and p2 is None:
        z = _vertex(x, r, a, b, z)
    return FNResult(z, y, it, converged, time.perf_counter() - t0, gap)


def _vertex(x, r, a, b, z):
    """The LP's optimal vertex next to the interior point's ``z``, when it is one.

    An LP optimum at a vertex interpolates ``k`` rows exactly; the interior point stops at a
    tolerance short of it (on a one-parameter quantile 1e-7 from the order statistic). The
    ``k`` rows of smallest ``|e_t|`` are taken as those rows and solved exactly; the vertex
    replaces ``z`` only when its objective is not higher (else the optimum is a face and
    ``z`` stays).
    """
    k = x.shape[1]

    def objective(zz):
        e = x @ zz - r
        return float(a @ np.maximum(e, 0.0) + b @ np.maximum(-e, 0.0))

    rows = np.argpartition(np.abs(x @ z - r), k - 1)[:k] if k < x.shape[0] else None
    if rows is None:
        return z
    try:
        zv = np.linalg.solve(x[rows], r[rows])
    except np.linalg.LinAlgError:
        return z
    if np.all(np.isfinite(zv)) and objective(zv) <= objective(z):
        return zv
    return z
