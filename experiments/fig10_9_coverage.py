"""How well each data scheme of Figure 10.9 covers the transitions of the initial policies.

Not a registered experiment: a measurement behind the data-scheme study in
:mod:`statrl_drake.experiments.fig10_9`. For each trial (``--trials 0 1``: the indices of fig10_9's
runs
with the default root seed 0) it draws the trial's initial prior as fig10_9 does, collects
a 50-episode budget by each scheme, fits LSCDE to it with cross-validation, and scores the
model on 50 episodes of the initial prior's policies on the Drake robot (the transitions
M-PGPE's first updates rely on):

- the share of the policies' transitions by ``|a - q|`` (target minus current angle, the
  larger of the two joints) and the largest ``|a - q|`` in the scheme's data;
- the model's mean held-out log-likelihood on those transitions, beside that on fresh data of
  the scheme itself;
- the mean absolute error of the model's mean next state (20 draws) per ``|a - q|`` bin.

Usage::

    python -m statrl_drake.experiments.fig10_9_coverage [--trials 0 1 2] [--centres 500]

About a minute per scheme and trial on one core.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

SCHEMES = {
    "book (targets ±5°, at rest)": dict(target_window=5.0, start_speed=0.0),
    "targets ±60°, at rest": dict(target_window=60.0, start_speed=0.0),
    "targets ±180°, start speeds ±40 rad/s": dict(target_window=180.0, start_speed=40.0),
    "initial prior's policies": dict(collection="policy"),
}
BINS = ((0.0, 0.1), (0.1, 0.5), (0.5, 1.5), (1.5, np.inf))


def _budget(env, prior, config, n, seed):
    from statrl_drake.experiments import _humanoid10

    return _humanoid10.collect_budget(
        env,
        prior,
        n,
        config.horizon,
        np.random.default_rng(seed),
        collection=config.collection,
        target_window=config.target_window,
        start_speed=config.start_speed,
    )


def measure(seed: int, n_centres: int = 500) -> dict:
    """The coverage numbers of every scheme for the initial prior of the trial whose seed
    is ``seed`` (:func:`statrl_drake.runner.trial_seeds`)."""
    import statrl_drake.experiments.fig10_9 as fig
    from statrl_drake.experiments import _humanoid10
    from threadpoolctl import threadpool_limits

    from statrl_drake import density
    from statrl_drake.model_based import collect_transitions

    env = _humanoid10.task_env(fig.TASK)
    prior = _humanoid10.initial_prior(env, np.random.default_rng(seed))
    policy_data = env.rollout(
        env.linear_policy(), 50, 100, np.random.default_rng([seed, 1]), param_sampler=prior.copy()
    )
    Xp, Yp = collect_transitions(policy_data)
    gap = np.abs(Xp[:, 4:6] - Xp[:, 0:2]).max(axis=1)
    out = {"policy_share": [float(np.mean((gap >= lo) & (gap < hi))) for lo, hi in BINS]}
    with threadpool_limits(1):
        for name, fields in SCHEMES.items():
            config = dataclasses.replace(fig.Config(), **fields)
            X, Y = collect_transitions(_budget(env, prior, config, 50, [seed, 2]))
            Xh, Yh = collect_transitions(_budget(env, prior, config, 10, [seed, 3]))
            model = density.LSCDE(n_centers=n_centres, random_state=seed).fit(X, Y)
            g = np.random.default_rng([seed, 4])
            mean_next = np.mean([model.sample(Xp, g) for _ in range(20)], axis=0)
            err = np.abs(mean_next - Yp)
            out[name] = {
                "data_max_gap": float(np.abs(X[:, 4:6] - X[:, 0:2]).max()),
                "loglik_policy": float(model.log_density(Xp, Yp).mean()),
                "loglik_own": float(model.log_density(Xh, Yh).mean()),
                "angle_error": [float(err[(gap >= lo) & (gap < hi), :2].mean()) for lo, hi in BINS],
                "speed_error": [float(err[(gap >= lo) & (gap < hi), 2:].mean()) for lo, hi in BINS],
            }
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    from statrl_drake.runner import trial_seeds

    parser.add_argument("--trials", type=int, nargs="+", default=[0])
    parser.add_argument("--centres", type=int, default=500)
    args = parser.parse_args(argv)
    bins = ", ".join(f"[{lo:g}, {hi:g})" for lo, hi in BINS)
    seeds = trial_seeds(0, max(args.trials) + 1)
    for index in args.trials:
        m = measure(seeds[index], args.centres)
        share = ", ".join(f"{s:.2f}" for s in m["policy_share"])
        print(f"trial {index}: initial policies' transitions by |a - q| [rad] {bins}: {share}")
        for name in SCHEMES:
            r = m[name]
            print(
                f"  {name:40s} data max |a-q| {r['data_max_gap']:.2f} rad; log-lik on the "
                f"policies' transitions {r['loglik_policy']:9.2f} (own data {r['loglik_own']:.2f});"
                f" angle error by bin "
                + " ".join(f"{e:.2f}" for e in r["angle_error"])
                + " rad; speed error "
                + " ".join(f"{e:.1f}" for e in r["speed_error"])
                + " rad/s"
            )


if __name__ == "__main__":
    main()
