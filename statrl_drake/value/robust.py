"""Policy evaluation under robust losses and least-absolute policy iteration (book ch. 6).

The Bellman-residual estimator of LSPI fits a linear model ``theta^T psi-hat(s, a)`` to the
immediate rewards (§2.2.2). Chapter 6 keeps that model and replaces the squared loss; every
loss below is solved as the convex program the book states, with Clarabel (an interior-point
solver) on sparse constraint matrices: the residual ``e_t = theta^T psi-hat_t - r_t`` enters
each program through the block ``[Psi, -I]``, whose identity parts are stored sparse, so a
program with ``T`` rows holds ``T (B + k)`` numbers, never a dense ``T x T`` matrix.

The absolute and pinball losses (LAPI's and the quantile fits) are by default solved instead
by the interior point of quantile regression (:mod:`statrl_drake.value.frisch_newton`), whose
iteration is one dense ``B x B`` Cholesky: the same optimum, 26-35 times faster at the
acrobot's sizes; ``solver="clarabel"`` keeps the book's program (see :func:`solve_loss`).

===============  =================================  ===========================================
``loss``         objective (sum over rows)          program (book)
===============  =================================  ===========================================
``"squared"``    ``e_t^2``                          closed form of LSPI (§2.2.2), not here
``"absolute"``   ``|e_t|``                          LP, ``-b_t <= e_t <= b_t`` (§6.2.1)
``"huber"``      ``rho_kappa(e_t)``                 QP of Mangasarian & Musicant (§6.4.1)
``"pinball"``    ``2 tau e_t`` / ``2 (tau-1) e_t``  LP, ``b_t/(2(tau-1)) <= e_t <= b_t/(2tau)``
                                                    (§6.4.2)
``"deadzone"``   ``max(|e_t| - epsilon, 0)``        LP, ``-b_t - eps <= e_t <= b_t + eps``,
                                                    ``b_t >= 0`` (§6.4.3)
``"chebyshev"``  ``max_t |e_t|`` (not a sum)        LP, ``-b <= e_t <= b`` (§6.4.4)
``"cvar"``       mean of the worst ``1 - beta``     LP of Rockafellar & Uryasev (§6.4.5)
                 of ``|e_t|``
===============  =================================  ===========================================

Conventions chosen here (the book leaves them open):

- *Per-sample objective.* The separable losses are averaged over the rows, ``(1/T) sum_t
  w_t loss(e_t)`` with optional row weights ``w_t`` (importance weights, or the
  probabilities of an exact distribution times ``T``); Chebyshev is the maximum and CVaR
  its own mean of the tail (the book's objective ``T (1 - beta) alpha + sum_t c_t``
  divided by ``T (1 - beta)``, which is exactly the CVaR). Dividing does not change the
  minimiser; it keeps ``lam`` on the per-sample footing of :mod:`statrl_drake.value.solvers`.
- *Regularisation* as for the squared loss (§2.2.3): ``"ridge"`` adds ``lam ||theta||^2``
  (the LP becomes a QP), ``"lasso"`` adds ``lam ||theta||_1`` through ``-u <= theta <= u``
  and ``lam sum u``.
- *Pinball sign.* The book's residual is prediction minus reward and its loss charges
  ``2 tau`` per unit of over-prediction, so the minimiser is the ``1 - tau`` quantile of the
  rewards (Koenker's check function at level ``1 - tau`` with ``u = r - theta^T psi``). We
  implement the book's loss as printed: ``tau = 0.5`` is the absolute loss, ``tau = 0.1``
  an optimistic (90th-percentile) and ``tau = 0.9`` a pessimistic (10th-percentile) fit.
- *Huber.* ``kappa > 0``: at ``kappa = 0`` the loss is identically zero (the book's limit to
  the absolute loss holds for ``rho / kappa``).

The estimator the book analyses (§6.2.3) converges to the conditional *median* of the reward
under the absolute loss, so the "value" LAPI estimates is the expected sum of median rewards,
not the expected return.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy import sparse

__all__ = [
    "LOSSES",
    "ROBUST_LOSSES",
    "LossProgramError",
    "RobustFit",
    "check_loss",
    "loss_value",
    "solve_loss",
]

ROBUST_LOSSES = ("absolute", "huber", "pinball", "deadzone", "chebyshev", "cvar")
LOSSES = ("squared", *ROBUST_LOSSES)
_PARAMS = {
    "squared": (),
    "absolute": (),
    "huber": ("kappa",),
    "pinball": ("tau",),
    "deadzone": ("epsilon",),
    "chebyshev": (),
    "cvar": ("beta",),
}
_REGULARIZERS = ("none", "ridge", "lasso")


class LossProgramError(RuntimeError):
    """Clarabel did not solve a loss's program; ``status`` is the solver's status string."""

    def __init__(self, message: str, status: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class RobustFit:
    """The solution of one loss program and what the solver reported.

    ``objective`` is the per-sample loss (plus penalty) at ``theta``; ``aux`` holds the
    program's extra scalar (``alpha``, the value-at-risk, for CVaR; ``b``, the worst
    residual, for Chebyshev), else ``nan``.
    """

    theta: np.ndarray
    loss: str
    params: dict
    status: str
    iterations: int
    solve_time: float
    setup_time: float
    objective: float
    aux: float = float("nan")


def check_loss(loss: str, params: Mapping[str, float] | None = None) -> dict:
    """Validate ``loss`` and its parameters; returns the parameters as a plain dict.

    Raises ``ValueError`` naming the bad argument: an unknown loss, a missing or unexpected
    parameter, ``kappa <= 0``, ``tau`` outside ``(0, 1)``, ``epsilon < 0``, ``beta`` outside
    ``[0, 1)``.
    """
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
    given = dict(params or {})
    expected = _PARAMS[loss]
    unknown = sorted(set(given) - set(expected))
    if unknown:
        raise ValueError(
            f"loss={loss!r} takes parameters {expected or '()'}, got unexpected {unknown}"
        )
    missing = [p for p in expected if p not in given]
    if missing:
        raise ValueError(f"loss={loss!r} needs parameter(s) {missing} (e.g. loss_params=...)")
    out = {}
    for name, value in given.items():
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number, got {value!r}") from None
        if not np.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
        out[name] = value
    if loss == "huber" and not out["kappa"] > 0:
        raise ValueError(f"kappa must be > 0 (the Huber threshold), got {out['kappa']}")
    if loss == "pinball" and not 0.0 < out["tau"] < 1.0:
        raise ValueError(f"tau must be in (0, 1), got {out['tau']}")
    if loss == "deadzone" and not out["epsilon"] >= 0:
        raise ValueError(f"epsilon must be >= 0, got {out['epsilon']}")
    if loss == "cvar" and not 0.0 <= out["beta"] < 1.0:
        raise ValueError(f"beta must be in [0, 1), got {out['beta']}")
    return out


def loss_value(
    residuals: np.ndarray,
    loss: str,
    params: Mapping[str, float] | None = None,
    weights: np.ndarray | None = None,
) -> float:
    """The per-sample objective of ``loss`` at residuals ``e = Psi theta - r`` (no penalty).

    Computed directly from its definition (not from the program), so it checks a solution.
    CVaR is the exact discrete CVaR of Rockafellar & Uryasev: ``min_alpha alpha + mean((|e| -
    alpha)_+) / (1 - beta)``, attained at an order statistic of ``|e|``.
    """
    p = check_loss(loss, params)
    e = np.asarray(residuals, dtype=float).reshape(-1)
    w = np.ones_like(e) if weights is None else np.asarray(weights, dtype=float)
    a = np.abs(e)
    if loss == "squared":
        return float(np.mean(w * e**2))
    if loss == "absolute":
        return float(np.mean(w * a))
    if loss == "huber":
        k = p["kappa"]
        return float(np.mean(w * np.where(a <= k, 0.5 * e**2, k * a - 0.5 * k**2)))
    if loss == "pinball":
        tau = p["tau"]
        return float(np.mean(w * np.where(e >= 0, 2 * tau * e, 2 * (tau - 1) * e)))
    if loss == "deadzone":
        return float(np.mean(w * np.maximum(a - p["epsilon"], 0.0)))
    if loss == "chebyshev":
        return float(a[w > 0].max())
    beta = p["beta"]
    candidates = np.unique(a[w > 0])
    tails = (w * np.maximum(a[None, :] - candidates[:, None], 0.0)).mean(axis=1) / (1.0 - beta)
    return float(np.min(candidates + tails))


def _clarabel_settings(tol: float, max_iter: int):
    import clarabel

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.max_iter = int(max_iter)
    settings.tol_gap_abs = settings.tol_gap_rel = tol
    settings.tol_feas = tol
    # faer's supernodal LDL is 1.4x faster than QDLDL on the acrobot's dense 3000 x 405
    # design (28 s against 40 s per absolute-loss solve, one thread, this machine).
    settings.direct_solve_method = "faer"
    settings.max_threads = 1
    return settings


def _program(
    psi: np.ndarray, r: np.ndarray, w: np.ndarray, loss: str, p: dict
) -> tuple[sparse.csc_matrix, np.ndarray, sparse.csc_matrix, np.ndarray, int, int]:
    """The loss's program in Clarabel's form ``min x'Px/2 + q'x  s.t.  A x <= b``.

    Variables ``x = (theta (B), extra)``; returns ``(P, q, A, b, n_extra, n_eq)`` where the
    first ``n_eq`` rows of ``A`` are equalities (none here: every program is inequalities).
    """
    n, bdim = psi.shape
    ps = sparse.csc_matrix(psi)
    eye = sparse.identity(n, format="csc")
    zero_nn = sparse.csc_matrix((n, n))
    if loss in ("absolute", "deadzone", "pinball"):
        # x = (theta, b), one b_t per row.
        if loss == "pinball":
            tau = p["tau"]
            # b >= 2 tau e  and  b >= 2 (tau - 1) e
            up = sparse.hstack([2 * tau * ps, -eye], format="csc")
            lo = sparse.hstack([2 * (tau - 1) * ps, -eye], format="csc")
            b = np.concatenate([2 * tau * r, 2 * (tau - 1) * r])
            a = sparse.vstack([up, lo], format="csc")
        else:
            eps = p.get("epsilon", 0.0)
            up = sparse.hstack([ps, -eye], format="csc")
            lo = sparse.hstack([-ps, -eye], format="csc")
            a = sparse.vstack([up, lo], format="csc")
            b = np.concatenate([r + eps, -r + eps])
            if loss == "deadzone":
                a = sparse.vstack(
                    [a, sparse.hstack([sparse.csc_matrix((n, bdim)), -eye])], format="csc"
                )
                b = np.concatenate([b, np.zeros(n)])
        q = np.concatenate([np.zeros(bdim), w / n])
        return sparse.csc_matrix((bdim + n, bdim + n)), q, a, b, n, 0
    if loss == "huber":
        # x = (theta, b, c): minimise sum b^2/2 + kappa sum c, -c <= e - b <= c.
        kappa = p["kappa"]
        up = sparse.hstack([ps, -eye, -eye], format="csc")
        lo = sparse.hstack([-ps, eye, -eye], format="csc")
        a = sparse.vstack([up, lo], format="csc")
        b = np.concatenate([r, -r])
        diag = np.concatenate([np.zeros(bdim), w / n, np.zeros(n)])
        q = np.concatenate([np.zeros(bdim + n), kappa * w / n])
        return sparse.diags(diag, format="csc"), q, a, b, 2 * n, 0
    if loss == "chebyshev":
        # x = (theta, b): minimise b, -b <= e_t <= b.
        ones = sparse.csc_matrix(np.ones((n, 1)))
        a = sparse.vstack([sparse.hstack([ps, -ones]), sparse.hstack([-ps, -ones])], format="csc")
        b = np.concatenate([r, -r])
        q = np.concatenate([np.zeros(bdim), [1.0]])
        return sparse.csc_matrix((bdim + 1, bdim + 1)), q, a, b, 1, 0
    # cvar: x = (theta, b, c, alpha); minimise alpha + sum c / (T (1 - beta)),
    # -b <= e <= b, c >= b - alpha, c >= 0.
    beta = p["beta"]
    ones = sparse.csc_matrix(np.ones((n, 1)))
    zero_nb = sparse.csc_matrix((n, bdim))
    zero_n1 = sparse.csc_matrix((n, 1))
    a = sparse.vstack(
        [
            sparse.hstack([ps, -eye, zero_nn, zero_n1]),
            sparse.hstack([-ps, -eye, zero_nn, zero_n1]),
            sparse.hstack([zero_nb, eye, -eye, -ones]),
            sparse.hstack([zero_nb, zero_nn, -eye, zero_n1]),
        ],
        format="csc",
    )
    b = np.concatenate([r, -r, np.zeros(2 * n)])
    q = np.concatenate([np.zeros(bdim + n), w / (n * (1.0 - beta)), [1.0]])
    size = bdim + 2 * n + 1
    return sparse.csc_matrix((size, size)), q, a, b, 2 * n + 1, 0


def _add_regularizer(
    pmat: sparse.csc_matrix,
    q: np.ndarray,
    a: sparse.csc_matrix,
    b: np.ndarray,
    bdim: int,
    regularizer: str,
    lam: float,
):
    """Ridge: ``lam ||theta||^2`` in ``P``; LASSO: ``lam sum u`` with ``-u <= theta <= u``."""
    if regularizer == "none" or lam == 0.0:
        return pmat, q, a, b
    size = pmat.shape[0]
    if regularizer == "ridge":
        diag = np.zeros(size)
        diag[:bdim] = 2.0 * lam
        return (pmat + sparse.diags(diag, format="csc")).tocsc(), q, a, b
    eye_b = sparse.identity(bdim, format="csc")
    rows = a.shape[0]
    a_ext = sparse.hstack([a, sparse.csc_matrix((rows, bdim))], format="csc")
    rest = sparse.csc_matrix((bdim, size - bdim))
    box = sparse.vstack(
        [sparse.hstack([eye_b, rest, -eye_b]), sparse.hstack([-eye_b, rest, -eye_b])],
        format="csc",
    )
    pmat = sparse.block_diag([pmat, sparse.csc_matrix((bdim, bdim))], format="csc")
    q = np.concatenate([q, np.full(bdim, lam)])
    return (
        pmat,
        q,
        sparse.vstack([a_ext, box], format="csc"),
        np.concatenate([b, np.zeros(2 * bdim)]),
    )


def solve_loss(
    psi: np.ndarray,
    rewards: np.ndarray,
    loss: str,
    params: Mapping[str, float] | None = None,
    *,
    weights: np.ndarray | None = None,
    regularizer: str = "none",
    lam: float = 0.0,
    tol: float = 1e-8,
    max_iter: int = 200,
    form: str = "primal",
    solver: str = "auto",
) -> RobustFit:
    """Minimise a ch. 6 loss of ``Psi theta - r`` (plus a penalty).

    Parameters
    ----------
    psi:
        ``(T, B)`` design (the empirical composite basis ``psi-hat`` of §2.2.2).
    rewards:
        ``(T,)`` observed immediate rewards.
    loss, params:
        One of :data:`ROBUST_LOSSES` and its parameter (``{"kappa": k}``, ``{"tau": t}``,
        ``{"epsilon": e}``, ``{"beta": b}``; none for absolute and Chebyshev).
    weights:
        Optional ``(T,)`` non-negative row weights (importance weights, or the probabilities
        of an exact distribution times ``T``): each row's loss is multiplied by its weight;
        CVaR becomes the CVaR of the weighted empirical distribution and Chebyshev the worst
        residual over the rows of positive weight.
    regularizer, lam:
        ``"none"``, ``"ridge"`` or ``"lasso"`` with strength ``lam >= 0`` (§2.2.3).
    tol, max_iter:
        The solver's relative gap and feasibility tolerances and its iteration cap.
    solver:
        ``"frisch_newton"``: the primal-dual interior point of quantile regression
        (:mod:`statrl_drake.value.frisch_newton`), for the absolute and pinball losses with
        any regularisation; ``"clarabel"``: the book's program (or its dual, ``form``) in
        Clarabel, for every loss; ``"auto"`` (default): Frisch-Newton where it applies,
        unless ``form="dual"`` asks for Clarabel's dual program. Both reach the same optimum
        to ``tol``; Frisch-Newton is the default for these two losses because its iteration
        is one dense ``k x k`` Cholesky of ``Psi^T D Psi`` while Clarabel factorises the
        sparse KKT matrix of all ``B + T`` variables, where the dense ``T x B`` block of the
        design is the whole cost. On the acrobot's design (random policy, one thread, this
        2-core machine at load average 3): 0.58 s in 21 iterations against Clarabel's 20.1 s
        in 22 at 3000 x 405 (objectives 0.04248273 and 0.04248274), 6.7 s in 29 against
        172.9 s in 20 at 30,000 x 405 (``experiments/bench/bench_lapi.py``).
    form:
        Clarabel's program. ``"primal"``: the book's program; ``"dual"`` (absolute and
        pinball loss without regularisation only): its LP dual ``min r^T y`` s.t.
        ``Psi^T y = 0``, ``y_t`` in ``[2 (tau - 1), 2 tau] w_t / T`` (``[-1, 1] w_t / T``
        for the absolute loss), whose equality multipliers are ``-theta``. The same optimum
        with ``T`` variables instead of ``B + T``, and 2.5 times faster per interior-point
        iteration, but its equality rows are as ill-conditioned as ``Psi``: on the
        acrobot's design (condition number 1e15) Clarabel needed 200 iterations against
        the primal's 37, so the primal is the default. ``"auto"`` takes the dual where it
        applies.

    Raises
    ------
    ValueError
        For bad shapes, non-finite data or bad loss parameters.
    LossProgramError
        When the solver reports anything but solved (its status is in the message and in
        ``.status``; Frisch-Newton's are ``"MaxIterations"`` and ``"NumericalError"``), or
        returns a non-finite ``theta``.
    """
    import clarabel

    p = check_loss(loss, params)
    if loss == "squared":
        raise ValueError("loss='squared' is LSPI's closed form; use statrl_drake.value.solve_q")
    if regularizer not in _REGULARIZERS:
        raise ValueError(f"regularizer must be one of {_REGULARIZERS}, got {regularizer!r}")
    if not (np.isfinite(lam) and lam >= 0):
        raise ValueError(f"lam must be a finite number >= 0, got {lam}")
    psi = np.asarray(psi, dtype=float)
    r = np.asarray(rewards, dtype=float)
    if psi.ndim != 2 or r.shape != (psi.shape[0],):
        raise ValueError(f"psi has shape {psi.shape} and rewards {r.shape}; expected (T, B), (T,)")
    if psi.shape[0] < 1:
        raise ValueError("the design has no rows")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(r))):
        raise ValueError("psi or rewards contain NaN or inf")
    n, bdim = psi.shape
    if weights is None:
        w = np.ones(n)
    else:
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.any():
            raise ValueError(
                f"weights must be ({n},) finite, >= 0 and not all 0, got shape {w.shape}"
            )
        if loss == "chebyshev":
            psi, r, w = psi[w > 0], r[w > 0], w[w > 0]
            n = psi.shape[0]
    if form not in ("auto", "primal", "dual"):
        raise ValueError(f"form must be 'auto', 'primal' or 'dual', got {form!r}")
    dual_ok = loss in ("absolute", "pinball") and (regularizer == "none" or lam == 0.0)
    if form == "dual" and not dual_ok:
        raise ValueError(
            "form='dual' is for the absolute and pinball losses without regularisation"
        )
    if solver not in ("auto", "frisch_newton", "clarabel"):
        raise ValueError(f"solver must be 'auto', 'frisch_newton' or 'clarabel', got {solver!r}")
    fn_ok = loss in ("absolute", "pinball")
    if solver == "frisch_newton" and not fn_ok:
        raise ValueError(
            f"solver='frisch_newton' is for the absolute and pinball losses, not {loss!r}"
        )
    if solver == "frisch_newton" and form == "dual":
        raise ValueError("form='dual' is a Clarabel program; use solver='clarabel'")
    if solver == "frisch_newton" or (solver == "auto" and fn_ok and form != "dual"):
        return _solve_frisch_newton(psi, r, w, loss, p, regularizer, float(lam), tol, max_iter)
    if form != "primal" and dual_ok:
        return _solve_dual(psi, r, w, loss, p, tol, max_iter)
    t0 = time.perf_counter()
    unregularised = regularizer == "none" or lam == 0.0
    basis = _orthonormal_basis(psi) if unregularised and n > bdim else None
    design = psi if basis is None else basis[0]
    pmat, q, a, b, _, _ = _program(design, r, w, loss, p)
    pmat, q, a, b = _add_regularizer(pmat, q, a, b, design.shape[1], regularizer, float(lam))
    pmat = sparse.triu(pmat, format="csc")
    cones = [clarabel.NonnegativeConeT(a.shape[0])]
    solver = clarabel.DefaultSolver(pmat, q, a, b, cones, _clarabel_settings(tol, max_iter))
    setup = time.perf_counter() - t0
    solution = solver.solve()
    status = _check_status(solution, loss, n, bdim, regularizer)
    x = np.asarray(solution.x)
    k = design.shape[1]
    theta = x[:k].copy() if basis is None else basis[1] @ x[:k]
    theta = _finite_theta(theta, loss, status)
    aux = float("nan")
    if loss == "chebyshev":
        aux = float(x[k])
    elif loss == "cvar":
        aux = float(x[k + 2 * n])
    return _fit_result(
        theta, psi, r, w, loss, p, regularizer, lam, status,
        solution.iterations, solution.solve_time, setup, aux,
    )  # fmt: skip


def _solve_frisch_newton(psi, r, w, loss, p, regularizer, lam, tol, max_iter) -> RobustFit:
    """Absolute or pinball loss with :func:`~statrl_drake.value.frisch_newton.frisch_newton`.

    The objective is multiplied by ``T`` (costs ``O(w)``, dual variables ``O(1)``); rows of
    weight 0 are dropped. Without LASSO the program is solved in the orthonormal basis of
    :func:`_orthonormal_basis` (ridge becomes the diagonal ``T lam S^-2``); LASSO adds the rows
    ``theta_j = 0`` at cost ``T lam`` each in the original coordinates.
    """
    from statrl_drake.value.frisch_newton import frisch_newton

    n_all, bdim = psi.shape
    tau = p.get("tau", 0.5)
    keep = w > 0
    psi_k, r_k, w_k = psi[keep], r[keep], w[keep]
    lam_t = lam * n_all
    t0 = time.perf_counter()
    a, b = 2.0 * tau * w_k, 2.0 * (1.0 - tau) * w_k
    status = "Solved"
    if regularizer == "lasso" and lam > 0:
        x = np.vstack([psi_k, np.eye(bdim)])
        target = np.concatenate([r_k, np.zeros(bdim)])
        a = np.concatenate([a, np.full(bdim, lam_t)])
        b = np.concatenate([b, np.full(bdim, lam_t)])
        basis, p_diag = None, None
    else:
        basis = _orthonormal_basis(psi_k, keep_values=True)
        if basis is None:  # an all-zero design: every theta fits equally, take 0
            zero = np.zeros(bdim)
            return _fit_result(zero, psi, r, w, loss, p, regularizer, lam, status, 0, 0, 0)
        x, target = basis[0], r_k
        ridge = regularizer == "ridge" and lam > 0
        p_diag = lam_t / basis[2] ** 2 if ridge else None
    setup = time.perf_counter() - t0
    res = frisch_newton(x, target, a, b, p_diag, tol=tol, max_iter=max_iter)
    if not res.converged:
        status = "MaxIterations" if res.iterations >= max_iter else "NumericalError"
        raise LossProgramError(
            f"the Frisch-Newton interior point did not solve the {loss} program (T={n_all}, "
            f"B={bdim}, regularizer={regularizer!r}): status {status} after {res.iterations} "
            f"iterations (relative gap {res.gap:.2e})",
            status,
        )
    theta = res.z if basis is None else basis[1] @ res.z
    theta = _finite_theta(theta, loss, status)
    return _fit_result(
        theta, psi, r, w, loss, p, regularizer, lam, status, res.iterations, res.solve_time, setup
    )


def _penalised_objective(theta, psi, r, w, loss, p, regularizer, lam) -> float:
    """The program's objective at ``theta``: the loss plus the penalty."""
    objective = loss_value(psi @ theta - r, loss, p, w)
    if regularizer == "ridge":
        objective += lam * float(theta @ theta)
    elif regularizer == "lasso":
        objective += lam * float(np.abs(theta).sum())
    return objective


def _fit_result(
    theta, psi, r, w, loss, p, regularizer, lam, status, iterations, solve, setup, aux=float("nan")
):
    """The :class:`RobustFit` of a solved program, its objective evaluated at ``theta``."""
    objective = _penalised_objective(theta, psi, r, w, loss, p, regularizer, lam)
    return RobustFit(
        theta=theta,
        loss=loss,
        params=p,
        status=status,
        iterations=int(iterations),
        solve_time=float(solve),
        setup_time=float(setup),
        objective=objective,
        aux=aux,
    )


def _orthonormal_basis(psi: np.ndarray, keep_values: bool = False) -> tuple | None:
    """``(U_k, V_k S_k^-1)`` of the thin SVD ``Psi = U S V^T``, dropping directions with
    ``s < 1e-12 s_max``, so that ``Psi theta = U_k z`` with ``theta = V_k S_k^-1 z``.

    Every loss depends on ``theta`` only through ``Psi theta``, so without a penalty the
    program in ``z`` has the same optimum; its constraint block is orthonormal instead of as
    ill-conditioned as ``Psi`` (condition numbers near 1e7 on the acrobot design). On one
    acrobot design (3000 x 405, random policy) this cut Clarabel's iterations from 34 to 22,
    and the program in ``theta`` stopped at a mean absolute residual 2 % above the optimum
    (0.0434 against 0.0425) while reporting success. The dropped directions (exactly singular
    ones) get ``theta = 0``: the minimum-norm solution among the optimal ones. ``None``
    for an all-zero design (nothing to reparametrise). ``keep_values`` appends the kept
    singular values ``S_k`` (a ridge penalty is ``||theta||^2 = ||S_k^-1 z||^2``).
    """
    u, s, vt = np.linalg.svd(psi, full_matrices=False)
    if not (s.size and s[0] > 0):
        return None
    keep = s > 1e-12 * s[0]
    out = (u[:, keep], vt[keep].T / s[keep])
    return (*out, s[keep]) if keep_values else out


def _check_status(solution, loss: str, n: int, bdim: int, regularizer: str) -> str:
    status = str(solution.status).split(".")[-1]
    if status not in ("Solved", "AlmostSolved"):
        raise LossProgramError(
            f"Clarabel did not solve the {loss} program (T={n}, B={bdim}, "
            f"regularizer={regularizer!r}): status {status} after {solution.iterations} "
            "iterations",
            status,
        )
    return status


def _finite_theta(theta: np.ndarray, loss: str, status: str) -> np.ndarray:
    if not np.all(np.isfinite(theta)):
        raise LossProgramError(f"the {loss} program returned a non-finite theta", status)
    return theta


def _solve_dual(psi, r, w, loss, p, tol, max_iter) -> RobustFit:
    """The LP dual of the absolute/pinball program (see ``form`` in :func:`solve_loss`)."""
    import clarabel

    n, bdim = psi.shape
    tau = p.get("tau", 0.5)
    upper, lower = 2.0 * tau * w / n, 2.0 * (1.0 - tau) * w / n  # y in [-lower, upper]
    t0 = time.perf_counter()
    eye = sparse.identity(n, format="csc")
    box = sparse.vstack([eye, -eye], format="csc")
    h = np.concatenate([upper, lower])
    pmat = sparse.csc_matrix((n, n))
    a = sparse.vstack([sparse.csc_matrix(psi.T), box], format="csc")
    b = np.concatenate([np.zeros(bdim), h])
    cones = [clarabel.ZeroConeT(bdim), clarabel.NonnegativeConeT(2 * n)]
    settings = _clarabel_settings(tol, max_iter)
    settings.equilibrate_enable = False  # measured: 25 % faster here, same iterations
    solver = clarabel.DefaultSolver(pmat, r.copy(), a, b, cones, settings)
    setup = time.perf_counter() - t0
    solution = solver.solve()
    status = _check_status(solution, loss, n, bdim, "none")
    theta = _finite_theta(-np.asarray(solution.z)[:bdim], loss, status)
    return _fit_result(
        theta, psi, r, w, loss, p, "none", 0.0, status,
        solution.iterations, solution.solve_time, setup,
    )  # fmt: skip
