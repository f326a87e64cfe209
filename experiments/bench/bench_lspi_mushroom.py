"""The peer for ``bench_lspi``: MushroomRL 1.10's LSPI on 10,000 transitions x 30 features.

MushroomRL is not a dependency of this project; run this in a separate environment::

    python -m venv /tmp/mushroom-venv
    /tmp/mushroom-venv/bin/pip install torch==2.13.0 "mushroom-rl==1.10.*"
    PYTHONPATH=. /tmp/mushroom-venv/bin/python experiments/bench/bench_lspi_mushroom.py

(this resolves to mushroom-rl 1.10.1: 1.10.2 pins ``torch==2.5.1`` and ``numpy==1.24.4``,
which conflict with the torch asked for, so pip takes the unpinned 1.10.1.) The data are the
same as ``bench_lspi``'s small case, 100 episodes x 100
steps of ``BookMountainCar`` under a uniform random policy, when ``statrl_drake`` is
importable (``PYTHONPATH`` at the repository root: only numpy is needed), otherwise uniform
random transitions in the same box. The features are the same 10 Gaussian kernels (centres
on a 5 x 2 grid, ``sigma = 0.5``) as :class:`mushroom_rl.features.basis.GaussianRBF`
objects in ``Features(basis_list=...)``, copied over the 3 actions by MushroomRL's LSPI,
with a ``LinearApproximator`` Q-regressor and greedy improvement (``EpsGreedy(0)``).

``LSPI.fit(dataset)`` is one call that runs policy iteration (LSTD-Q + greedy improvement)
from ``w = 0`` until ``||w - w_old|| <= 1e-2``, with no iteration limit; on these data the
greedy policies cycle and it never returns, so the script caps it (``--max-iterations``,
default 10). It prints median and min wall time of the first policy evaluation (feature
evaluation of the whole dataset + one LSTD-Q solve, the counterpart of our ``fit_q``), of
each later iteration (MushroomRL keeps the state features across iterations), and of the
capped fit, and how much of the first evaluation is MushroomRL's per-sample feature
evaluation (``parse_dataset`` with the features). Also shown: the same fit with the batched
PyTorch features (``Features(tensor_list=[GaussianRBFTensor])``), and MushroomRL's fastest
documented path, ``features=None`` on a dataset whose states are the precomputed state
features (computed once with numpy, the same Gaussians; MushroomRL then copies them over
the actions with ``get_action_features`` and solves LSTD-Q on them), whose precomputation is
timed apart. Measured with MushroomRL 1.10.1 (see ``experiments/bench/README.md``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

try:
    import mushroom_rl
    from mushroom_rl.algorithms.value import LSPI
    from mushroom_rl.core import MDPInfo
    from mushroom_rl.features import Features
    from mushroom_rl.features.basis import GaussianRBF
    from mushroom_rl.features.tensors import GaussianRBFTensor
    from mushroom_rl.policy import EpsGreedy
    from mushroom_rl.utils.dataset import parse_dataset
    from mushroom_rl.utils.parameters import Parameter
    from mushroom_rl.utils.spaces import Box, Discrete
except ImportError as err:  # pragma: no cover - depends on the environment
    sys.exit(
        f"bench_lspi_mushroom: mushroom_rl is not importable ({err}).\n"
        "It is not a dependency of statrl_drake; install it in a separate venv:\n"
        "  python -m venv /tmp/mushroom-venv\n"
        '  /tmp/mushroom-venv/bin/pip install torch==2.13.0 "mushroom-rl==1.10.*"\n'
        "  PYTHONPATH=. /tmp/mushroom-venv/bin/python experiments/bench/bench_lspi_mushroom.py"
    )

GAMMA = 0.95
LOW, HIGH = np.array([-1.2, -1.5]), np.array([0.5, 1.5])
SIGMA = 0.5
N_ACTIONS = 3


def centers() -> np.ndarray:
    """The 5 x 2 grid of ``bench_lspi.small_case``, ``x``-major."""
    x, v = np.meshgrid(np.linspace(-1.2, 0.5, 5), [-0.75, 0.75], indexing="ij")
    return np.stack([x.ravel(), v.ravel()], axis=1)


def transitions(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """``(s, a, r, s', origin)`` of 10,000 transitions, time-major like ``Episodes``."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    try:
        from statrl_drake.envs.classic import BookMountainCar
        from statrl_drake.policies import UniformPolicy
    except ImportError:
        rng = np.random.default_rng(seed)
        s = rng.uniform(LOW, HIGH, size=(10_000, 2))
        s2 = np.clip(s + rng.normal(scale=0.05, size=s.shape), LOW, HIGH)
        a = rng.integers(0, N_ACTIONS, size=10_000)
        r = np.where(s2[:, 0] >= 0.5, 1.0, -0.01)
        return s, a, r, s2, "uniform random transitions (statrl_drake not importable)"
    ep = BookMountainCar().rollout(UniformPolicy(N_ACTIONS), 100, 100, np.random.default_rng(seed))
    tr = ep.transitions()
    return tr.states, tr.actions, tr.rewards, tr.next_states, "BookMountainCar rollouts"


def mushroom_dataset(s, a, r, s2, horizon: int = 100) -> list[tuple]:
    """MushroomRL 1.10's dataset: a list of ``(s, a, r, s', absorbing, last)`` tuples."""
    n = r.shape[0]
    step = np.arange(n) // (n // horizon)  # time-major rows: step t holds rows t*N..t*N+N-1
    return [
        (
            s[i].copy(),
            np.array([int(a[i])]),
            float(r[i]),
            s2[i].copy(),
            False,
            bool(step[i] == horizon - 1),
        )
        for i in range(n)
    ]


def state_features(s: np.ndarray) -> np.ndarray:
    """The 10 Gaussians of ``GaussianRBF`` on a batch of states, in one numpy expression."""
    d = s[:, None, :] - centers()[None]
    return np.exp(-np.sum(d * d, axis=2) / (2.0 * SIGMA**2))


def precomputed_dataset(dataset: list[tuple]) -> tuple[list[tuple], float]:
    """The dataset with ``s`` and ``s'`` replaced by their state features (and the time the
    features took: one batched evaluation of all states)."""
    start = time.perf_counter()
    s = state_features(np.array([d[0] for d in dataset]))
    s2 = state_features(np.array([d[3] for d in dataset]))
    seconds = time.perf_counter() - start
    out = [(s[i], d[1], d[2], s2[i], d[4], d[5]) for i, d in enumerate(dataset)]
    return out, seconds


def make_agent(kind: str) -> LSPI:
    c = centers()
    scale = np.full(2, 2.0 * SIGMA**2)  # GaussianRBF is exp(-sum((x - mu)^2 / scale))
    if kind == "precomputed":
        features = None
        size = len(c)
    elif kind == "basis_list":
        features = Features(basis_list=[GaussianRBF(mu, scale) for mu in c])
    else:
        features = Features(tensor_list=[GaussianRBFTensor(c, np.tile(scale, (len(c), 1)))])
    if features is not None:
        size = features.size
    mdp_info = MDPInfo(Box(LOW, HIGH), Discrete(N_ACTIONS), GAMMA, 100)
    approximator_params = dict(input_shape=(size,), output_shape=(N_ACTIONS,), n_actions=N_ACTIONS)
    return LSPI(
        mdp_info,
        EpsGreedy(epsilon=Parameter(0.0)),
        approximator_params=approximator_params,
        features=features,
    )


class _Stop(Exception):
    """Raised from inside ``LSPI.fit`` to end it after ``max_iterations`` iterations."""


def time_fit(kind: str, dataset: list[tuple], repeats: int, max_iterations: int) -> dict:
    """Times of ``LSPI.fit``: to the first solved evaluation, per later iteration, in all.

    MushroomRL's ``fit`` has no iteration limit and loops until ``||w - w_old|| <= 1e-2``;
    greedy policy iteration may cycle instead (it does on these data), so ``set_weights``
    is wrapped to time each iteration and to stop the fit after ``max_iterations``.
    """
    first, later, totals, iterations, converged = [], [], [], 0, True
    first_cpu, later_cpu = [], []
    for _ in range(repeats):
        agent = make_agent(kind)  # a fresh agent: every fit starts from w = 0
        stamps: list[float] = []
        cpu: list[float] = []
        set_weights = agent.approximator.set_weights

        def timed(weights, _set=set_weights, _stamps=stamps, _cpu=cpu):
            _stamps.append(time.perf_counter())
            _cpu.append(time.process_time())
            _set(weights)
            if len(_stamps) >= max_iterations:
                raise _Stop

        agent.approximator.set_weights = timed
        start, start_cpu = time.perf_counter(), time.process_time()
        try:
            agent.fit(dataset)
        except _Stop:
            converged = False
        end = time.perf_counter()
        totals.append(end - start)
        first.append(stamps[0] - start)
        later.extend(np.diff(stamps))
        first_cpu.append(cpu[0] - start_cpu)
        later_cpu.extend(np.diff(cpu))
        iterations = len(stamps)
    phi = make_agent(kind).phi
    start = time.perf_counter()
    parse_dataset(dataset, phi)  # phi = None: the precomputed features are only stacked
    parse = time.perf_counter() - start
    return {
        "first_median": float(np.median(first)),
        "first_min": float(np.min(first)),
        "iteration_median": float(np.median(later)) if later else float("nan"),
        "first_cpu_median": float(np.median(first_cpu)),
        "iteration_cpu_median": float(np.median(later_cpu)) if later_cpu else float("nan"),
        "total_median": float(np.median(totals)),
        "iterations": iterations,
        "converged": converged,
        "parse_features": parse,
    }


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--max-iterations", type=int, default=10)
    parser.add_argument("--kinds", default="basis_list,tensor_list,precomputed",
                        help="feature paths to time (comma-separated)")  # fmt: skip
    args = parser.parse_args(argv)
    s, a, r, s2, origin = transitions()
    dataset = mushroom_dataset(s, a, r, s2)
    n_centres = len(centers())
    print(
        f"MushroomRL {mushroom_rl.__version__} LSPI, numpy {np.__version__}: "
        f"{len(dataset)} transitions ({origin}), {n_centres} centres x {N_ACTIONS} "
        f"actions = {n_centres * N_ACTIONS} features, {args.repeats} repeats"
    )
    results = {}
    pre_dataset, pre_seconds = precomputed_dataset(dataset)
    for kind in args.kinds.split(","):
        data = pre_dataset if kind == "precomputed" else dataset
        res = time_fit(kind, data, args.repeats, args.max_iterations)
        results[kind] = res
        status = (
            f"converged after {res['iterations']} iterations"
            if res["converged"]
            else f"stopped at the cap of {res['iterations']} iterations, not converged"
        )
        if kind == "precomputed":
            print(f"  features=None on precomputed state features (numpy, {1e3 * pre_seconds:.1f}"
                  " ms once, not included below)")  # fmt: skip
        else:
            print(f"  Features({kind}=...)")
        print(
            f"    first evaluation (features + LSTD-Q solve)  median {res['first_median']:.3f} s"
            f"  min {res['first_min']:.3f} s  (CPU median {res['first_cpu_median']:.3f} s)"
        )
        print(f"      of which per-sample dataset parsing      {res['parse_features']:.3f} s")
        print(
            f"    each later iteration                        median "
            f"{1e3 * res['iteration_median']:.1f} ms  (CPU median "
            f"{1e3 * res['iteration_cpu_median']:.1f} ms)"
        )
        print(f"    whole fit ({status})  median {res['total_median']:.3f} s")
    return results


if __name__ == "__main__":
    main()
