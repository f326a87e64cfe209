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
  improvement and the offline stop check (``_same_on_data`` from scratch, as with CV, is
  timed on its own too); and a
  later offline round, ``(T(11 rounds) - T(1 round)) / 10``: offline, the policy-independent
  part of the design (transitions, state features, ``phi(s, a)``, the psi-hat groups) is
  built once per run, so a later round costs the next-state expectation, ``psi``, the Gram
  matrix, the solve and the improvement;
- the floor both are compared to, in the same run: the kernel evaluations of all
  ``N (T + 1)`` states and the Gram product ``Psi^T Psi``, ``Psi^T r`` alone;
- the stages of the Bellman-residual ``fit_q`` (see :func:`breakdown`): the batch's
  policy-independent part, the policy's part of the design, the Gram matrix ``Psi^T Psi``,
  and the guarded solve.

Every time is printed as wall time and as CPU time of this process (``time.process_time``,
which a loaded machine inflates much less). Targets, at 10k x 30 with one BLAS thread: ``fit_q``
and a later offline round within 3x of the floor (CPU medians, same run); the peer
(``bench_lspi_mushroom.py``, MushroomRL 1.10.1 in a separate environment) needs 0.88 s CPU
for its first evaluation on its default path and 40 ms CPU on its fastest (precomputed
features), 18 ms CPU per later iteration on both (load average ~10).

Beside today's ``fit_q`` it times the ``fit_q`` of ``--baseline`` (default ``f35d4a3``, before
``phi`` and ``psi`` were built in buffers kept between calls), loaded from git, interleaved
call by call with today's and the floor (after checking the same ``theta``, bit for bit), and
counts the page faults of a call.

Measured (one BLAS thread, loaded machine, CPU medians, interleaved): floor 4.35 ms;
``fit_q`` 11.0 ms, 2.5x the floor (met; 380 page faults a call), against f35d4a3's 14.1 ms,
3.3x the floor (1,553 page faults); in a quieter window 7.2 ms = 2.4x against 9.1 ms = 3.0x.
A later offline round 4.8 ms, 1.1x the floor (met).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import subprocess
import sys
import time
import types
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from statrl_drake.data import Episodes
from statrl_drake.envs.classic import BookMountainCar, BookPendulum, PendulumParams
from statrl_drake.features.base import GaussianKernel, StateActionCopy, gaussian_grid_centers
from statrl_drake.policies import GreedyPolicy, UniformPolicy
from statrl_drake.value import iteration, lspi, solvers

PEER_SECONDS = 0.93
"""MushroomRL 1.10.1 LSPI (default path, per-sample features), first policy evaluation of
10,000 transitions x 30 features (features + one LSTD-Q solve), median measured by
bench_lspi_mushroom.py on this machine at low load."""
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


BASELINE = "f35d4a3"
"""The commit whose ``fit_q`` is timed beside today's (before phi and psi were built in kept
buffers)."""


def load_lspi(commit: str) -> types.ModuleType:
    """``statrl_drake.value.lspi`` at ``commit``, read from git and imported as a module of its
    own (everything it imports is today's package)."""
    name = f"_lspi_{commit}"
    if name in sys.modules:
        return sys.modules[name]
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    where = f"{commit}:statrl_drake/value/lspi.py"
    shown = subprocess.run(["git", "-C", root, "show", where], capture_output=True, text=True)
    if shown.returncode:
        raise SystemExit(f"cannot read {where} from git in {root}: {shown.stderr.strip()}")
    module = types.ModuleType(name)
    module.__file__ = f"<{where}>"
    sys.modules[name] = module
    exec(compile(shown.stdout, module.__file__, "exec"), module.__dict__)
    return module


def page_faults(fn: Callable[[], object], repeats: int) -> float:
    """Median minor page faults of one call of ``fn`` (after a warm-up call)."""
    fn()
    out = []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        fn()
        out.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
    return float(np.median(out))


FLOOR_FACTOR = 3.0
"""fit_q and a later offline round within this factor of the floor (CPU medians)."""


def timings(fn: Callable[[], object], repeats: int, cpu: bool = False) -> np.ndarray:
    """Wall (or with ``cpu`` process CPU) times [s] of ``repeats`` calls of ``fn`` after one
    warm-up call."""
    clock = time.process_time if cpu else time.perf_counter
    fn()
    out = np.empty(repeats)
    for k in range(repeats):
        start = clock()
        fn()
        out[k] = clock() - start
    return out


def both(fn: Callable[[], object], repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """``(wall, cpu)`` timings of ``fn``."""
    return timings(fn, repeats), timings(fn, repeats, cpu=True)


def interleaved(
    fns: dict[str, Callable[[], object]], repeats: int
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``(wall, cpu)`` timings of each of ``fns``, called in turn ``repeats`` times after one
    warm-up call each (a load change then moves all of them alike)."""
    out = {k: (np.empty(repeats), np.empty(repeats)) for k in fns}
    for fn in fns.values():
        fn()
    for r in range(repeats):
        for k, fn in fns.items():
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            out[k][1][r] = time.process_time() - cpu
            out[k][0][r] = time.perf_counter() - wall
    return out


def floor_fn(case: Case, design) -> Callable[[], object]:
    """The kernel evaluations of all ``N (T+1)`` states and the Gram product, alone."""
    ep, features = case.episodes, case.features
    states = ep.states.transpose(1, 0, 2).reshape(-1, ep.state_dim)

    def floor():
        features.state_features(states)
        return design.psi.T @ design.psi, design.psi.T @ design.rewards

    return floor


STAGES = (
    "batch: transitions, phi(s), phi(s,a), groups",
    "design: pi(a'|s'), psi",
    "Gram",
    "solve",
)


def breakdown(case: Case, policy: GreedyPolicy) -> dict[str, np.ndarray]:
    """Per-stage CPU times of ``fit_q``, stage by stage as ``bellman_design`` and ``solve_q``
    run them.

    Stages: the policy-independent part of the batch (flatten the transitions, the state
    features of all ``N (T+1)`` states, their copy into ``phi(s, a)`` of eq. 3.1, the groups
    of equal ``(s, a)`` of the psi-hat pooling: built once per run by offline policy
    iteration); the policy's part (its probabilities at the next states, the pooled
    next-state expectation and ``psi``, in one buffer); ``Psi^T Psi`` and ``Psi^T r``; the
    guarded solve.
    """
    ep, features = case.episodes, case.features
    out = {name: np.empty(case.repeats) for name in STAGES}
    for k in range(case.repeats + 1):  # the first pass is a warm-up
        clock = [time.process_time()]
        batch = lspi.FixedBatch(ep, features)
        clock.append(time.process_time())
        design = batch.design(policy, GAMMA)
        clock.append(time.process_time())
        gram, xty = design.psi.T @ design.psi, design.psi.T @ design.rewards
        clock.append(time.process_time())
        solvers.ridge(gram, xty, design.n, 0.0)
        clock.append(time.process_time())
        if k:
            for j, name in enumerate(STAGES):
                out[name][k - 1] = clock[j + 1] - clock[j]
    return out


def _fmt(ts) -> str:
    if isinstance(ts, tuple):
        wall, cpu = ts
        return f"wall median {1e3 * np.median(wall):7.2f} ms | CPU median {1e3 * np.median(cpu):7.2f} ms  min {1e3 * np.min(cpu):7.2f} ms"  # noqa: E501
    return f"median {1e3 * np.median(ts):8.2f} ms   min {1e3 * np.min(ts):8.2f} ms"


def run_case(case: Case, baseline: types.ModuleType | None = None) -> dict[str, float]:
    rng = np.random.default_rng(1)
    policy = GreedyPolicy(case.features, rng.standard_normal(case.features.n_features))
    ep, features = case.episodes, case.features
    fns = {
        "floor": floor_fn(case, lspi.bellman_design(ep, features, policy, GAMMA)),
        "fit": lambda: lspi.fit_q(ep, features, policy, GAMMA),
    }
    if baseline is not None:
        old_theta = baseline.fit_q(ep, features, policy, GAMMA).theta
        if not np.array_equal(old_theta, lspi.fit_q(ep, features, policy, GAMMA).theta):
            raise SystemExit(f"fit_q's theta differs from {baseline.__name__}'s: not comparable")
        fns["old"] = lambda: baseline.fit_q(ep, features, policy, GAMMA)
    timed = interleaved(fns, case.repeats)
    floor, fit, old = timed["floor"], timed["fit"], timed.get("old")
    faults = page_faults(fns["fit"], case.repeats)
    if old is not None:
        old_faults = page_faults(fns["old"], case.repeats)
    fit_fp = timings(
        lambda: lspi.fit_q(ep, features, policy, GAMMA, estimator="fixed_point"), case.repeats
    )

    def rounds(k):
        return lambda: iteration.policy_iteration(
            features, GAMMA, episodes=ep, initial_policy=policy, max_iterations=k, tol=0.0
        )

    pi_round = both(rounds(1), case.repeats)
    n_rounds = rounds(11)().n_iterations
    reps = max(3, case.repeats // 5)
    eleven = both(rounds(11), reps)
    later = tuple((np.median(e) - np.median(o)) / 10.0 * np.ones(1) for e, o in
                  zip(eleven, pi_round, strict=True))  # fmt: skip
    improved = lspi.improve(features, lspi.fit_q(ep, features, policy, GAMMA).theta)
    stop_check = timings(lambda: iteration._same_on_data(policy, improved, ep), case.repeats)
    parts = breakdown(case, policy)
    print(
        f"  {case.name:10s} ({case.n} transitions, {features.n_features} features, "
        f"{case.repeats} repeats)"
    )
    print(f"    floor: kernels + Gram         {_fmt(floor)}")
    print(f"    fit_q (bellman_residual)      {_fmt(fit)}  ({faults:.0f} page faults)")
    if old is not None:
        print(f"    fit_q at {baseline.__name__[6:]:20s} {_fmt(old)}  ({old_faults:.0f} page "
              f"faults; the same theta, bit for bit)")  # fmt: skip
    print(f"    fit_q (fixed_point, LSTD-Q)   {_fmt(fit_fp)}")
    print(f"    policy_iteration, 1 round     {_fmt(pi_round)}")
    note = "" if n_rounds == 11 else f"  (the run stopped after {n_rounds} rounds: not comparable)"
    print(f"    a later offline round         wall {1e3 * later[0][0]:7.2f} ms | CPU "
          f"{1e3 * later[1][0]:7.2f} ms  (medians of 11 rounds - 1 round, / 10){note}")  # fmt: skip
    print(f"    stop check from scratch       {_fmt(stop_check)}  (_same_on_data, offline with CV)")
    print("    fit_q (bellman_residual) stage by stage, CPU median:")
    total = sum(float(np.median(v)) for v in parts.values())
    for name, ts in parts.items():
        med = float(np.median(ts))
        print(f"      {name:46s}  {1e3 * med:8.2f} ms  ({100 * med / total:4.1f} %)")
    print(f"      {'sum of stages':46s}  {1e3 * total:8.2f} ms")
    return {
        "floor_cpu_median": float(np.median(floor[1])),
        "baseline_cpu_median": np.nan if old is None else float(np.median(old[1])),
        "fit_q_median": float(np.median(fit[0])),
        "fit_q_min": float(np.min(fit[0])),
        "fit_q_cpu_median": float(np.median(fit[1])),
        "fit_q_fixed_point_median": float(np.median(fit_fp)),
        "round_median": float(np.median(pi_round[0])),
        "round_min": float(np.min(pi_round[0])),
        "later_round_cpu": float(later[1][0]),
        "stop_check_median": float(np.median(stop_check)),
        **{f"stage {k}": float(np.median(v)) for k, v in parts.items()},
    }


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats-small", type=int, default=30)
    parser.add_argument("--repeats-large", type=int, default=7)
    parser.add_argument("--small-only", action="store_true", help="skip the 100k x 200 case")
    parser.add_argument("--baseline", default=BASELINE, help="commit of the fit_q timed beside "
                        "today's ('none' to skip)")  # fmt: skip
    args = parser.parse_args(argv)
    baseline = None if args.baseline == "none" else load_lspi(args.baseline)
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
                results[f"{case.name}, threads {label}"] = run_case(case, baseline)
    for key, res in results.items():
        if key.startswith(cases[0].name):
            med = res["fit_q_median"]
            verdict = "met" if med <= TARGET_SECONDS else "NOT met"
            print(
                f"target {verdict} ({key}): fit_q median {1e3 * med:.2f} ms, "
                f"{PEER_SECONDS / med:.0f}x faster than the peer's {PEER_SECONDS:g} s"
            )
            floor = res["floor_cpu_median"]
            for name, value in (("fit_q", res["fit_q_cpu_median"]),
                                ("later offline round", res["later_round_cpu"])):  # fmt: skip
                ratio = value / floor
                verdict = "met" if ratio <= FLOOR_FACTOR else "NOT met"
                print(f"floor target {verdict} ({key}): {name} CPU {1e3 * value:.2f} ms = "
                      f"{ratio:.1f}x the floor's {1e3 * floor:.2f} ms (target "
                      f"{FLOOR_FACTOR:g}x)")  # fmt: skip
            old = res["baseline_cpu_median"]
            if np.isfinite(old):
                print(
                    f"  fit_q at {args.baseline}: CPU {1e3 * old:.2f} ms = {old / floor:.1f}x "
                    f"the floor; today's is {old / res['fit_q_cpu_median']:.2f}x faster"
                )
    return results


if __name__ == "__main__":
    main()
