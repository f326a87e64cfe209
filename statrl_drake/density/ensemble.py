"""A bootstrap ensemble of any transition model, with trajectory sampling (beyond the book).

The estimators of chapter 10 give one density ``p-hat(s'|s, a)``: what they do not know
(the regions without data) looks like noise, or not at all. An ensemble of ``M`` copies,
each fitted to a bootstrap resample of the transitions (Efron & Tibshirani 1993), spreads
its members apart exactly where the data are thin, which is the epistemic uncertainty that
PETS (Chua et al. 2018) plans through with its ensemble of probabilistic networks.

Trajectory sampling. An artificial trajectory that follows one member for its whole
length (PETS' TS-infinity) keeps the members' disagreement as a spread of whole
trajectories; drawing a member afresh at every step (TS-1, ``propagation="mixture"``)
averages it away step by step. Every batched rollout of this package puts one trajectory
in one row of the batch for all its steps (:class:`~statrl_drake.envs.model.ModelEnv`,
the planners' :class:`~statrl_drake.planning.ModelEnvReturns`, the Drake
:class:`~statrl_drake.drake.model_plant.ModelPlant`), so :meth:`BootstrapEnsemble.sample`
with ``propagation="trajectory"`` gives **row i to member i mod M**: a fixed rule that
needs no state and no change to any rollout, and that gives every block of ``M``
consecutive rows one row per member. The planners lay out their batch as (start state,
candidate, sample), so with ``n_samples`` a multiple of ``M`` every candidate is scored on
every member equally often (MBRL-Lib's ``fixed_model`` propagation gives each member a
random share of the particles instead). With ``n_samples = 1`` each candidate is scored by
one member, its members rotating over the population.
"""

from __future__ import annotations

import numpy as np
from scipy.special import logsumexp

from statrl_drake.density.base import DensityMixin, clone
from statrl_drake.density.registry import register
from statrl_drake.density.validation import check_fitted, check_x, check_xy
from statrl_drake.io import Fitted, Saveable

__all__ = ["PROPAGATION", "BootstrapEnsemble"]

PROPAGATION = ("trajectory", "mixture")
"""How :meth:`BootstrapEnsemble.sample` picks a member per row: by the row's index (a
trajectory keeps its member: TS-infinity) or afresh at random (TS-1, a draw from the
ensemble's mixture density)."""


@register("ensemble")
class BootstrapEnsemble(DensityMixin, Saveable):
    """``M`` copies of a conditional density estimator fitted to bootstrap resamples.

    The ensemble's density is the equal mixture of its members,
    ``p-hat(y|x) = (1/M) sum_m p-hat_m(y|x)``; :meth:`sample` draws from member
    ``i mod M`` for row ``i`` (``propagation="trajectory"``), or from a member drawn
    uniformly per row (``"mixture"``: then the draw is one of that mixture density).

    Parameters
    ----------
    estimator : object
        The unfitted base model (``fit``, ``sample``, ``log_density``): LSCDE, the GP,
        eps-KDE, a reduced model, or a model of one's own (copied, never mutated). A model
        with a ``random_state`` parameter gets its own seed per member (:attr:`member_seeds_`).
    n_members : int
        ``M`` (PETS uses 5).
    bootstrap : bool
        Fit each member to ``n`` pairs drawn with replacement from the ``n`` training
        pairs (the default); ``False``: every member sees all pairs, and the members differ
        only through their seeds (their centre subsamples, fold splits, ...).
    propagation : {"trajectory", "mixture"}
        See :data:`PROPAGATION` and the module docstring.
    random_state : int or numpy.random.Generator, optional
        Seeds the members' seeds and the bootstrap resamples.

    Attributes
    ----------
    members_ : list
        The fitted members.
    member_seeds_ : ndarray of int (M,)
        The ``random_state`` given to each member (drawn whether or not the base model
        takes one, so the resamples do not depend on it).
    n_features_in_, n_outputs_ : int
        ``dim x`` and ``dim y`` of the training pairs.

    Examples
    --------
    >>> from statrl_drake.density import LSCDE
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, size=(200, 1))
    >>> Y = X + 0.1 * rng.normal(size=(200, 1))
    >>> ens = BootstrapEnsemble(LSCDE(n_centers=40), n_members=3, random_state=0).fit(X, Y)
    >>> ens.member_of_rows(5)
    array([0, 1, 2, 0, 1])
    >>> ens.sample(np.zeros((4, 1)), rng=1).shape
    (4, 1)
    """

    def __init__(
        self,
        estimator,
        n_members: int = 5,
        bootstrap: bool = True,
        propagation: str = "trajectory",
        random_state=None,
    ) -> None:
        self.estimator = estimator
        self.n_members = n_members
        self.bootstrap = bootstrap
        self.propagation = propagation
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def _check_params(self) -> int:
        m = self.n_members
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
            raise ValueError(f"n_members must be an integer >= 1, got {m!r}")
        if not isinstance(self.bootstrap, (bool, np.bool_)):
            raise ValueError(f"bootstrap must be True or False, got {self.bootstrap!r}")
        if self.propagation not in PROPAGATION:
            raise ValueError(f"propagation must be one of {PROPAGATION}, got {self.propagation!r}")
        for name in ("fit", "sample", "log_density"):
            if not callable(getattr(self.estimator, name, None)):
                raise TypeError(
                    f"estimator must have a {name} method, got {type(self.estimator).__name__}"
                )
        return int(m)

    def fit(self, X, Y) -> BootstrapEnsemble:
        """Fit every member to its own resample of ``(X, Y)``.

        Random numbers, in order, from ``random_state``: per member, its seed
        (``integers(2**31)``), then with ``bootstrap`` its ``n`` row indices
        (``integers(n, size=n)``).

        Parameters
        ----------
        X : array_like (n, dx)
        Y : array_like (n, dy)

        Returns
        -------
        self : BootstrapEnsemble
        """
        m = self._check_params()
        X, Y = check_xy(X, Y)
        n = X.shape[0]
        rng = np.random.default_rng(self.random_state)
        members, seeds = [], np.empty(m, dtype=np.int64)
        seeded = "random_state" in getattr(self.estimator, "get_params", dict)()
        for j in range(m):
            seeds[j] = rng.integers(2**31)
            rows = rng.integers(n, size=n) if self.bootstrap else slice(None)
            member = clone(self.estimator, safe=False)
            if seeded:
                member.set_params(random_state=int(seeds[j]))
            fitted = member.fit(X[rows], Y[rows])
            if fitted is not member:
                raise TypeError(f"{type(member).__name__}.fit must return self")
            members.append(member)
        self.members_ = members
        self.member_seeds_ = seeds
        self.n_features_in_, self.n_outputs_ = X.shape[1], Y.shape[1]
        return self

    FITTED = {
        "members_": Fitted("object"),
        "member_seeds_": Fitted("array", ("M",), integer=True),
        "n_features_in_": Fitted("number", positive=True, integer=True),
        "n_outputs_": Fitted("number", positive=True, integer=True),
    }
    """The fitted state saved and loaded (:class:`~statrl_drake.io.Saveable`): the fitted
    members (the base model is a hyper-parameter)."""

    def _restore(self) -> None:
        m = self._check_params()
        members = self.members_
        if not isinstance(members, list) or len(members) != m:
            raise ValueError(f"members_ must be a list of {m} fitted models")
        for member in members:
            if type(member) is not type(self.estimator):
                raise ValueError(
                    f"members_ holds a {type(member).__name__}, expected "
                    f"{type(self.estimator).__name__}"
                )
        if self.member_seeds_.shape != (m,):
            raise ValueError(f"member_seeds_ has shape {self.member_seeds_.shape}, expected ({m},)")

    # ---------------------------------------------------------------- inference
    def member_of_rows(self, n: int, rng=None) -> np.ndarray:
        """``(n,)`` the member each row of a batch of ``n`` draws from.

        ``"trajectory"``: ``arange(n) % M``, no random numbers. ``"mixture"``:
        ``rng.integers(M, size=n)``.
        """
        check_fitted(self, "members_")
        m = len(self.members_)
        if self.propagation == "trajectory":
            return np.arange(int(n)) % m
        return np.random.default_rng(rng).integers(m, size=int(n))

    def sample(self, X, rng=None) -> np.ndarray:
        """Draw ``y`` for every row of ``X``, row ``i`` from member :meth:`member_of_rows`.

        The members draw in turn, member 0 first, each on its rows in their order, all from
        ``rng`` (after the ``"mixture"`` pick); a one-member ensemble draws what its member
        draws from the same ``rng``.

        Parameters
        ----------
        X : array_like (n, dx)
        rng : numpy.random.Generator or seed

        Returns
        -------
        ndarray (n, dy)
        """
        check_fitted(self, "members_")
        X = check_x(X, self.n_features_in_)
        rng = np.random.default_rng(rng)
        who = self.member_of_rows(X.shape[0], rng)
        out = np.empty((X.shape[0], self.n_outputs_))
        for j, member in enumerate(self.members_):
            rows = np.flatnonzero(who == j)
            if rows.size:
                drawn = np.asarray(member.sample(X[rows], rng), dtype=float)
                out[rows] = drawn.reshape(rows.size, self.n_outputs_)
        return out

    def member_log_density(self, X, Y) -> np.ndarray:
        """``(M, n)``: ``log p-hat_m(y_i | x_i)`` of every member."""
        check_fitted(self, "members_")
        X = check_x(X, self.n_features_in_)
        Y = check_x(Y, self.n_outputs_, name="Y")
        if Y.shape[0] != X.shape[0]:
            raise ValueError(f"Y has {Y.shape[0]} rows, expected {X.shape[0]} to match X")
        return np.stack([np.asarray(m.log_density(X, Y), dtype=float) for m in self.members_])

    def log_density(self, X, Y) -> np.ndarray:
        """``log (1/M) sum_m p-hat_m(y_i | x_i)``, shape ``(n,)``, in log space."""
        logs = self.member_log_density(X, Y)
        return logsumexp(logs, axis=0) - np.log(logs.shape[0])

    def score_samples(self, X, Y) -> np.ndarray:
        """Alias of :meth:`log_density`."""
        return self.log_density(X, Y)
