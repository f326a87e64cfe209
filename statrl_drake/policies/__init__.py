"""Policies: discrete policies over a linear Q-function, and linear continuous policies.

Every policy has a flat parameter vector ``params`` (settable, validated), a batched
``sample(states, rng)``, and where stochastic a batched ``log_prob(states, actions)`` and
``grad_log_prob(states, actions)`` (rows are d log pi(a_m | s_m) / d params). Discrete
actions are integer indices ``0..m-1`` of shape ``(M,)``; continuous actions are ``(M, da)``.

Policy improvement rules of §2.1.2 over ``Q(s, a) = theta^T phi(s, a)``:

- :class:`GreedyPolicy`       ``pi(a|s) = I(a = argmax_a' Q(s, a'))``
- :class:`EpsilonGreedyPolicy` ``1 - eps + eps/m`` for the greedy action, ``eps/m`` otherwise
- :class:`GibbsPolicy`        ``pi(a|s) ∝ exp(Q(s, a) / tau)``

Continuous policies of §7.1 and §9.1:

- :class:`GaussianLinearPolicy`      ``a ~ N(mu^T phi(s), sigma^2 I)`` (eq. 7.1)
- :class:`DeterministicLinearPolicy` ``a = theta^T phi(s)``
- :class:`GaussianPrior`             ``theta ~ prod_b N(eta_b, tau_b^2)``, the PGPE prior (eq. 9.2)

Ties in ``argmax`` go to the lowest action index, so greedy policies are deterministic
functions of the parameters.

Every policy here and the prior can be saved with its features and parameters
(``policy.save(path)``, ``GibbsPolicy.load(path)``; :mod:`statrl_drake.io`). The classes
live in :mod:`~statrl_drake.policies.base`, :mod:`~statrl_drake.policies.discrete`,
:mod:`~statrl_drake.policies.continuous` and :mod:`~statrl_drake.policies.prior`.
"""

from __future__ import annotations

from statrl_drake.policies.base import ParameterFree, Policy
from statrl_drake.policies.continuous import (
    DeterministicLinearPolicy,
    GaussianLinearPolicy,
    IndependentPolicies,
)
from statrl_drake.policies.discrete import (
    DiscretePolicy,
    EpsilonGreedyPolicy,
    GibbsPolicy,
    GreedyPolicy,
    TabularPolicy,
    UniformPolicy,
)
from statrl_drake.policies.prior import GaussianPrior

__all__ = [
    "Policy",
    "DiscretePolicy",
    "GreedyPolicy",
    "EpsilonGreedyPolicy",
    "GibbsPolicy",
    "TabularPolicy",
    "UniformPolicy",
    "GaussianLinearPolicy",
    "DeterministicLinearPolicy",
    "GaussianPrior",
    "IndependentPolicies",
    "ParameterFree",
]
