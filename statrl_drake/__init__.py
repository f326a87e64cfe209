"""statrl_drake: Sugiyama's *Statistical Reinforcement Learning* (2015) on Drake.

What a user needs is importable from here: the sample container (:class:`Episodes`), the
environments' entry point (:func:`make_env`), features and policies, the learners
(:func:`policy_iteration`, :func:`reinforce`, :func:`pgpe`, :func:`m_pgpe`), transition
models (:class:`LSCDE`, :class:`ModelEnv`, ...), saving and loading (:func:`save`,
:func:`load`) and finished runs (:func:`load_run`). Everything but :class:`Episodes` is
imported on first use, so ``import statrl_drake`` stays fast (it loads numpy only; Drake,
scipy and the learners load when a name that needs them is used).

>>> import numpy as np
>>> import statrl_drake as srl
>>> policy = srl.GaussianLinearPolicy(srl.LinearStateFeatures(1), mu=[[-0.5]], sigma=0.1)
>>> policy.mean([[2.0]])
array([[-1.]])
"""

from __future__ import annotations

import importlib
import os as _os

from statrl_drake.data import Episodes

__version__ = "0.3.0"


def _use_checkout_experiments() -> None:
    """Run from a source checkout put on sys.path (``PYTHONPATH=CHECKOUT``, e.g. a frozen
    copy of a commit) rather than installed, ``statrl_drake.experiments`` is the checkout's
    top-level ``experiments/`` folder, as an install (editable or not) maps it; otherwise
    such a checkout would import the experiments of whichever copy is installed. A finder
    for that one name, first on ``sys.meta_path``: the package's ``__path__`` stays its own
    folder, so walking the package does not wander into the checkout."""
    root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
    where = _os.path.join(root, "experiments")
    init = _os.path.join(where, "__init__.py")
    if not (_os.path.isfile(_os.path.join(root, "pyproject.toml")) and _os.path.isfile(init)):
        return
    import importlib.util
    import sys

    class _CheckoutExperiments:
        @staticmethod
        def find_spec(fullname, path=None, target=None):
            if fullname != "statrl_drake.experiments":
                return None
            return importlib.util.spec_from_file_location(
                fullname, init, submodule_search_locations=[where]
            )

    sys.meta_path.insert(0, _CheckoutExperiments)


_use_checkout_experiments()

_LAZY: dict[str, str] = {
    # features and policies
    "ConstantFeature": "statrl_drake.features",
    "FeatureConcat": "statrl_drake.features",
    "GaussianKernel": "statrl_drake.features",
    "LinearStateFeatures": "statrl_drake.features",
    "StateActionCopy": "statrl_drake.features",
    "DeterministicLinearPolicy": "statrl_drake.policies",
    "EpsilonGreedyPolicy": "statrl_drake.policies",
    "GaussianLinearPolicy": "statrl_drake.policies",
    "GaussianPrior": "statrl_drake.policies",
    "GibbsPolicy": "statrl_drake.policies",
    "GreedyPolicy": "statrl_drake.policies",
    "TabularPolicy": "statrl_drake.policies",
    "UniformPolicy": "statrl_drake.policies",
    # learners
    "policy_iteration": "statrl_drake.value",
    "reinforce": "statrl_drake.search",
    "pgpe": "statrl_drake.search",
    "m_pgpe": "statrl_drake.model_based",
    "ModelEnv": "statrl_drake.model_based",
    # transition models
    "LSCDE": "statrl_drake.density",
    "EpsNeighbourKDE": "statrl_drake.density",
    "GaussianProcessModel": "statrl_drake.density",
    # environments (Drake)
    "make_env": "statrl_drake.drake",
    "record": "statrl_drake.drake",
    # files
    "save": "statrl_drake.io",
    "load": "statrl_drake.io",
    "ModelFileError": "statrl_drake.io",
    "load_run": "statrl_drake.runs",
}

__all__ = ["Episodes", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'statrl_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


# Examples of the exported objects whose own docstrings carry none; run by doctest (see
# tests/test_api.py) like the examples in the other docstrings.
__test__ = {
    "make_env": """
    >>> import numpy as np
    >>> from statrl_drake import GibbsPolicy, make_env
    >>> from statrl_drake.envs.classic import BookPendulum
    >>> env = make_env("cartpole")
    >>> episodes = env.rollout(GibbsPolicy(BookPendulum().book_features()), 2, 5,
    ...                        np.random.default_rng(0))
    >>> episodes
    Episodes(N=2, T=5, ds=2, actions=discrete(3), logp_behavior)
    """,
    "record": """
    >>> import pathlib, tempfile
    >>> from statrl_drake import GibbsPolicy, make_env, record
    >>> from statrl_drake.envs.classic import BookPendulum
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "cartpole.html"
    >>> env = make_env("cartpole")
    >>> _ = record(env, GibbsPolicy(BookPendulum().book_features()), path, seed=0, horizon=5)
    >>> path.read_text().startswith("<")
    True
    """,
    "policy_iteration": """
    >>> import numpy as np
    >>> from statrl_drake import GaussianKernel, StateActionCopy, UniformPolicy
    >>> from statrl_drake import policy_iteration
    >>> from statrl_drake.envs import chain_walk_ch5
    >>> mdp = chain_walk_ch5()
    >>> data = mdp.rollout(UniformPolicy(2), 50, 10, np.random.default_rng(0))
    >>> features = StateActionCopy(GaussianKernel([1, 3, 5, 7, 9], sigma=1.5), 2)
    >>> result = policy_iteration(features, mdp.gamma, episodes=data)
    >>> result.policy.greedy_actions(mdp.state_labels[:, None]).shape
    (10,)
    """,
    "reinforce": """
    >>> import numpy as np
    >>> from statrl_drake import GaussianLinearPolicy, LinearStateFeatures, reinforce
    >>> from statrl_drake.envs.toy import LinearToyTask
    >>> policy = GaussianLinearPolicy(LinearStateFeatures(1), mu=[[0.5]], sigma=1.0)
    >>> result = reinforce(LinearToyTask(), policy, n_iterations=5, n_episodes=10,
    ...                    horizon=10, gamma=0.9, learning_rate=0.1,
    ...                    rng=np.random.default_rng(0))
    >>> result.params.shape, result.returns.shape
    ((6, 2), (5,))
    """,
    "pgpe": """
    >>> import numpy as np
    >>> from statrl_drake import DeterministicLinearPolicy, GaussianPrior
    >>> from statrl_drake import LinearStateFeatures, pgpe
    >>> from statrl_drake.envs.toy import LinearToyTask
    >>> policy = DeterministicLinearPolicy(LinearStateFeatures(1))
    >>> result = pgpe(LinearToyTask(), policy, GaussianPrior([0.5], tau=1.0), n_iterations=5,
    ...               n_episodes=10, horizon=10, gamma=0.9, learning_rate=0.1,
    ...               rng=np.random.default_rng(0))
    >>> result.params.shape  # (eta, tau) before and after each of the 5 updates
    (6, 2)
    """,
    "ModelEnv": """
    >>> import numpy as np
    >>> from statrl_drake import DeterministicLinearPolicy, GaussianPrior, LSCDE
    >>> from statrl_drake import LinearStateFeatures, ModelEnv
    >>> from statrl_drake.envs.toy import LinearToyTask
    >>> from statrl_drake.model_based import UniformBoxPolicy, collect_transitions
    >>> task = LinearToyTask()
    >>> real = task.rollout(UniformBoxPolicy(-1, 1), 20, 10, np.random.default_rng(0))
    >>> model = LSCDE(n_centers=50, random_state=0).fit(*collect_transitions(real))
    >>> sim = ModelEnv(model, lambda s, a, s2: task.reward(s, a, s2)[:, 0],
    ...                lambda n, rng: rng.normal(size=(n, 1)))
    >>> sim.rollout(DeterministicLinearPolicy(LinearStateFeatures(1)), 100, 10,
    ...             np.random.default_rng(1), param_sampler=GaussianPrior([0.0]))
    Episodes(N=100, T=10, ds=1, actions=box(1), policy_params)
    """,
    "m_pgpe": """
    >>> import numpy as np
    >>> from statrl_drake import DeterministicLinearPolicy, GaussianPrior, LSCDE
    >>> from statrl_drake import LinearStateFeatures, m_pgpe
    >>> from statrl_drake.envs.continuous_chain import ContinuousChainWalk
    >>> env = ContinuousChainWalk()
    >>> policy = DeterministicLinearPolicy(LinearStateFeatures(1))
    >>> result = m_pgpe(env, LSCDE(n_centers=50, random_state=0), policy,
    ...                 GaussianPrior([0.0], tau=1.0), budget_episodes=10, n_iterations=3,
    ...                 n_artificial=50, n_baseline=50, horizon=10, gamma=0.9,
    ...                 learning_rate=0.1, rng=np.random.default_rng(0), test_episodes=5)
    >>> result.search.params.shape, result.real_episodes.n_episodes
    ((4, 2), 10)
    """,
}
