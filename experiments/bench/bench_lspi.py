"""Wall time of LSPI policy evaluation (``fit_q``) and of one ``policy_iteration`` round.

Run ``python -m statrl_drake.experiments.bench.bench_lspi``. Two problem sizes, on rollouts of the
§4.5
tasks under a uniform random policy:

- ``10k x 30``: 100 episodes x 100 steps of :class:`BookMountainCar`, 10 Gaussian state
  centres (a 5 x 2 grid over the box) copied over its 3 actions;
- ``100k x 200``: 1,000 episodes x 100 steps of :class:`BookPendulum` with 4 forces
  (+-50, +-25 N), 50 Gaussian centres (10 angles x 5 velocities, velocity
  rescaled) copied over the 4 actions.

The evaluated policy is greedy in a random ``theta`` over the same features (the policy LSPI
evaluates after its first improvement). For BLAS threads = 1 and the default (threadpoolctl),
it prints median and min over repeats of:

- ``fit_q``: ``bellman_design`` + ``solve_q`` with the Bellman-residual estimator of
  eq. (2.2), the default, and with ``estimator="fixed_point"`` (LSTD-Q, what MushroomRL
  solves);
- ``policy_iteration(max_iterations=1)``: one offline round, i.e. an evaluation, the greedy
  improvement and the offline stop check ``_same_on_data`` (timed on its own too);
- the stages of the Bellman-residual ``fit_q``, re-done step by step (see
  :func:`breakdown`): state features, the ``phi(s, a)`` copy, the next-state expectation
  ``E_pi[phi(s', a')]``, the ``psi-hat`` pooling of §2.2.2, ``psi`` itself, the Gram
  matrix ``Psi^T Psi``, and the guarded solve.

The target: MushroomRL 1.10's LSPI needs about 1 s for its first policy evaluation of 10,000
transitions with 30 features on this machine (``bench_lspi_mushroom.py`` measures it, in a
separate environment); ours should be 20x faster, ``fit_q`` <= 50 ms.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.data import Episodes
from statrl_drake.envs.classic import BookMountainCar, BookPendulum, PendulumParams
from statrl_drake.features.base import GaussianKernel, StateActionCopy, gaussian_grid_centers
from statrl_drake.policies import GreedyPolicy, UniformPolicy
from statrl_drake.value import lspi, solvers

PEER_SECONDS = 0.93
"""MushroomRL 1.10.2 LSPI, first policy evaluation of 10,000 transitions x 30 features
(features + one LSTD-Q solve), median measured by bench_lspi_mushroom.py on this machine."""
TARGET_SECONDS = 0.050
"""20x faster than the peer's ~1 s."""
GAMMA = 0.95


@dataclass(frozen=True)
class Case:
    name: str
    episodes: Episodes
    features: StateActionCopy
    repeats: int

    @property
    def n(self) -> int:
        return self.episodes.n_episodes * self.episodes.horizon


def small_case(repeats: int, seed: int = 0) -> Case:
    """10,000 mountain-car transitions, 10 centres x 3 actions = 30 features."""
    env = BookMountainCar()
    episodes = env.rollout(UniformPolicy(3), 100, 100, np.random.default_rng(seed))
    centers = gaussian_grid_centers(np.linspace(-1.2, 0.5, 5), [-0.75, 0.75])
    features = StateActionCopy(GaussianKernel(centers, sigma=0.5), 3)
    return Case("10k x 30", episodes, features, repeats)


def large_case(repeats: int, seed: int = 0) -> Case:
    """100,000 pendulum transitions, 50 centres x 4 actions = 200 features."""
    env = BookPendulum(PendulumParams(forces=(50.0, 25.0, -25.0, -50.0)))
    episodes = env.rollout(UniformPolicy(4), 1000, 100, np.random.default_rng(seed))
    # Velocities span about +-10 rad/s: scale them so the grid is square (spacing 0.7).
    scale = np.array([1.0, 0.175])
    grid = gaussian_grid_centers(np.linspace(0.0, 2.0 * np.pi, 10), np.linspace(-8.0, 8.0, 5))
    kernel = GaussianKernel(grid * scale, sigma=0.5, transform=lambda s: s * scale)
    features = StateActionCopy(kernel, 4)
    return Case("100k x 200", episodes, features, repeats)


def timings(fn: Callable[[], object], repeats: int) -> np.ndarray:
    """Wall times [s] of ``repeats`` calls of ``fn`` after one warm-up call."""
    fn()
    out = np.empty(repeats)
    for k in range(repeats):
        start = time.perf_counter()
        fn()
        out[k] = time.perf_counter() - start
    return out


STAGES = (
    "transitions+phi(s)",
    "phi(s,a) copy",
    "E_pi[phi(s',a')]",
    "psi-hat pooling",
    "psi = phi - g E",
    "Gram",
    "solve",
)


def breakdown(case: Case, policy: GreedyPolicy) -> dict[str, np.ndarray]:
    """Per-stage wall times of ``fit_q``, re-doing ``bellman_design`` and ``solve_q`` by hand.

    Stages: flatten the transitions and evaluate the state features on all ``N (T+1)``
    states; copy them into ``phi(s, a)`` (eq. 3.1); the next-state term; group equal
    ``(s, a)`` (``_group_mean``, a no-op on continuous states but it still has to look); the
    composite basis ``psi``; ``Psi^T Psi`` and ``Psi^T r``; the guarded solve.
    """
    ep, features = case.episodes, case.features
    out = {name: np.empty(case.repeats) for name in STAGES}
    n, t = ep.n_episodes, ep.horizon
    for k in range(case.repeats + 1):  # the first pass is a warm-up
        clock = [time.perf_counter()]
        tr = ep.transitions()
        phi_all = features.state_features(
            ep.states.transpose(1, 0, 2).reshape(n * (t + 1), ep.state_dim)
        )
        phi_s, phi_next = phi_all[: n * t], phi_all[n:]
        clock.append(time.perf_counter())
        phi = features.from_state_features(phi_s, tr.actions)
        clock.append(time.perf_counter())
        next_term = lspi._expected_next_features(features, policy, tr.next_states, phi_next)
        clock.append(time.perf_counter())
        keys = np.column_stack([tr.states, tr.actions.astype(float)])
        next_term = lspi._group_mean(keys, next_term)
        clock.append(time.perf_counter())
        psi = phi - GAMMA * next_term
        clock.append(time.perf_counter())
        gram, xty = psi.T @ psi, psi.T @ tr.rewards
        clock.append(time.perf_counter())
        solvers.ridge(gram, xty, psi.shape[0], 0.0)
        clock.append(time.perf_counter())
        if k:
            for j, name in enumerate(STAGES):
                out[name][k - 1] = clock[j + 1] - clock[j]
    return out


def _fmt(ts: np.ndarray) -> str:
    return f"median {1e3 * np.median(ts):8.2f} ms   min {1e3 * np.min(ts):8.2f} ms"


def run_case(case: Case) -> dict[str, float]:
    rng = np.random.default_rng(1)
    policy = GreedyPolicy(case.features, rng.standard_normal(case.features.n_features))
    ep, features = case.episodes, case.features
    fit = timings(lambda: lspi.fit_q(ep, features, policy, GAMMA), case.repeats)
    fit_fp = timings(
        lambda: lspi.fit_q(ep, features, policy, GAMMA, estimator="fixed_point"), case.repeats
    )
    pi_round = timings(
        lambda: lspi.policy_iteration(
            features, GAMMA, episodes=ep, initial_policy=policy, max_iterations=1
        ),
        case.repeats,
    )
    improved = lspi.improve(features, lspi.fit_q(ep, features, policy, GAMMA).theta)
    stop_check = timings(lambda: lspi._same_on_data(policy, improved, ep), case.repeats)
    parts = breakdown(case, policy)
    print(
        f"  {case.name:10s} ({case.n} transitions, {features.n_features} features, "
        f"{case.repeats} repeats)"
    )
    print(f"    fit_q (bellman_residual)      {_fmt(fit)}")
    print(f"    fit_q (fixed_point, LSTD-Q)   {_fmt(fit_fp)}")
    print(f"    policy_iteration, 1 round     {_fmt(pi_round)}")
    print(f"      of which the stop check     {_fmt(stop_check)}  (_same_on_data)")
    print("    fit_q (bellman_residual) stage by stage, median:")
    total = sum(float(np.median(v)) for v in parts.values())
    for name, ts in parts.items():
        med = float(np.median(ts))
        print(f"      {name:20s}  {1e3 * med:8.2f} ms  ({100 * med / total:4.1f} %)")
    print(f"      {'sum of stages':20s}  {1e3 * total:8.2f} ms")
    return {
        "fit_q_median": float(np.median(fit)),
        "fit_q_min": float(np.min(fit)),
        "fit_q_fixed_point_median": float(np.median(fit_fp)),
        "round_median": float(np.median(pi_round)),
        "round_min": float(np.min(pi_round)),
        "stop_check_median": float(np.median(stop_check)),
        **{f"stage {k}": float(np.median(v)) for k, v in parts.items()},
    }


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats-small", type=int, default=30)
    parser.add_argument("--repeats-large", type=int, default=7)
    parser.add_argument("--small-only", action="store_true", help="skip the 100k x 200 case")
    args = parser.parse_args(argv)
    cases = [small_case(args.repeats_small)]
    if not args.small_only:
        cases.append(large_case(args.repeats_large))
    default_threads = max(
        (info.get("num_threads", 1) for info in threadpool_info() if info["user_api"] == "blas"),
        default=1,
    )
    print(
        f"LSPI policy evaluation; target: 10k x 30 fit_q <= {1e3 * TARGET_SECONDS:.0f} ms "
        f"(20x faster than MushroomRL 1.10 LSPI's {PEER_SECONDS:g} s here)"
    )
    results: dict[str, dict[str, float]] = {}
    for threads in (1, None):
        label = "1" if threads == 1 else f"default ({default_threads})"
        print(f"BLAS threads = {label}")
        limit = threadpool_limits(limits=1) if threads == 1 else contextlib.nullcontext()
        with limit:
            for case in cases:
                results[f"{case.name}, threads {label}"] = run_case(case)
    for key, res in results.items():
        if key.startswith(cases[0].name):
            med = res["fit_q_median"]
            verdict = "met" if med <= TARGET_SECONDS else "NOT met"
            print(
                f"target {verdict} ({key}): fit_q median {1e3 * med:.2f} ms, "
                f"{PEER_SECONDS / med:.0f}x faster than the peer's {PEER_SECONDS:g} s"
            )
    return results


if __name__ == "__main__":
    main()
