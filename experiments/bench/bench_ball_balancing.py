"""Benchmarks of the ball-balancing task (§8.3):
``python -m statrl_drake.experiments.bench.bench_ball_balancing [--quick]``.

Prints

1. simulated seconds per wall second and per CPU second of the diagram (discrete plant with
   contact at 2 ms, PD, the Python interpolator at every step, the policy every 0.2 s), for
   the book's initial policy (the ball usually falls off within a second and the arm jerks)
   and for a near-still policy (mean 0, ``sigma`` 1e-3: the ball stays on the tray);
2. the share of an episode spent in Python (cProfile);
3. one RRR update (IWCV over the 5 candidates of ``nu`` with 5 folds, then the AIW fit, for
   both axes) on 10 iterations of data (100 episodes of 20 steps from 10 different
   behaviour policies), against simulating those 100 episodes;
4. the projected single-core time of one full Fig. 8.5 trial (5 methods).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from statrl_drake.data import Episodes
from statrl_drake.drake.ball_balancing import BallBalancing, book_policy
from statrl_drake.search.rwr import choose_nu, rwr_update


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def simulation_speed(env: BallBalancing, n: int) -> dict:
    out = {}
    policies = {"book initial": book_policy(), "near-still": book_policy(1e-3, np.zeros(9))}
    for name, policy in policies.items():
        _, wall, cpu = _timed(lambda p=policy: env.rollout(p, n, None, np.random.default_rng(0)))
        simulated = n * env.horizon * env.control_period
        out[name] = (simulated / wall, simulated / cpu, cpu / n)
        print(f"  {name:13s}: {simulated / wall:6.1f} sim s / wall s, {simulated / cpu:6.1f} "
              f"sim s / CPU s ({cpu / n:.3f} CPU s per 4 s episode)")  # fmt: skip
    return out


def python_share(env: BallBalancing) -> None:
    profile = cProfile.Profile()
    profile.enable()
    env.rollout(book_policy(), 2, None, np.random.default_rng(1))
    profile.disable()
    stats = pstats.Stats(profile)
    total = stats.total_tt
    own = {}
    for (file, _, func), (_, _, tt, _, _) in stats.stats.items():
        if "statrl_drake" in file:
            own[func] = own.get(func, 0.0) + tt
    top = sorted(own.items(), key=lambda kv: -kv[1])[:5]
    print(f"  Python in statrl_drake: {sum(own.values()) / total:.0%} of {total:.2f} s; top: "
          + ", ".join(f"{k} {v / total:.0%}" for k, v in top))  # fmt: skip


def rrr_update_cost(env: BallBalancing, n_sim: int, per_episode_cpu: float) -> None:
    """IWCV + AIW fit on 100 episodes from 10 behaviour policies (states from simulation)."""
    rng = np.random.default_rng(2)
    simulated = env.rollout(book_policy(), n_sim, None, rng)
    reps = -(-100 // n_sim)
    states = np.tile(simulated.states, (reps, 1, 1))[:100]
    rewards = np.tile(simulated.rewards, (reps, 1))[:100]
    target = book_policy()
    batches, subs = [], [[], []]
    for b in range(10):
        behaviour = book_policy(mu=np.asarray(target.policies[0].mu).ravel() + 0.05 * b)
        s = states[10 * b : 10 * b + 10]
        a = behaviour.sample(s[:, :-1].reshape(-1, 4), rng).reshape(10, -1, 2)
        batches.append(Episodes(s, a, rewards[10 * b : 10 * b + 10]))
        for j, part in enumerate(behaviour.policies):
            idx = behaviour.state_index[j]
            sub = Episodes(s[..., idx], a[..., [j]], rewards[10 * b : 10 * b + 10] / 2)
            logp = part.log_prob(sub.states[:, :-1].reshape(-1, 2), sub.actions.reshape(-1, 1))
            subs[j].append(sub.replace(logp_behavior=logp.reshape(10, -1)))

    def update():
        for j, part in enumerate(target.policies):
            data = Episodes.concatenate(subs[j])
            nu, _ = choose_nu(data, [10] * 10, part, 0.99, rng=np.random.default_rng(0))
            from statrl_drake import importance

            log_w = importance.log_per_decision_weights(
                importance.target_log_probs(part, data), data.logp_behavior
            )
            rwr_update(data, part, 0.99, log_w, nu)

    _, wall, cpu = _timed(update)
    print(f"  one RRR update (IWCV, 25 fits per axis, both axes) on 100 episodes: {wall:.3f} s "
          f"wall, {cpu:.3f} s CPU; simulating the 100 episodes: ~{100 * per_episode_cpu:.1f} "
          f"CPU s ({cpu / (100 * per_episode_cpu):.2%})")  # fmt: skip


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes")
    args = parser.parse_args(argv)
    n = 2 if args.quick else 10
    env = BallBalancing()
    print("1. simulation speed (T = 20, 4 s episodes)")
    speed = simulation_speed(env, n)
    print("2. where the time goes")
    python_share(env)
    per_episode = speed["book initial"][2]
    print("3. RRR update vs simulation")
    rrr_update_cost(env, n, per_episode)
    episodes = 4 * (10 * 10 + 20 * 11) + (100 + 20 * 11)
    print(f"4. one full Fig. 8.5 trial: {episodes} episodes ~ {episodes * per_episode / 60:.1f} "
          f"CPU min on one core")  # fmt: skip


if __name__ == "__main__":
    main()
