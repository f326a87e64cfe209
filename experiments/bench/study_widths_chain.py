"""Per-input against shared LSCDE widths on the continuous chain walk's transitions (§10.3.1).

Run ``python -m statrl_drake.experiments.bench.study_widths_chain [--runs 10]``. Per run and
transition variant (Gaussian, bimodal): the budget of fig10_2 - fig10_5, 20 random episodes
of 10 steps (200 transitions ``(s, a) -> s'``, actions uniform on the action box), LSCDE
fitted with one shared width (the book's, as the chain experiments run it: 100 centres)
and with ``widths="per_input"`` (same centres, seed and grids), and both scored by the mean
log-density of 1,000 fresh random transitions whose next state was not projected onto the
chain's ends (the projection puts an atom there, as in ``_chain10.density_trial``). Prints
per variant the mean (s.e.) of both, the per-input widths, the splits won, the paired
t-test and CPU seconds per fit (BLAS on one thread).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import stats
from threadpoolctl import threadpool_limits


def one_run(variant: str, seed: int, budget: int = 20, horizon: int = 10, n_test: int = 1000):
    from statrl_drake import density
    from statrl_drake.envs.continuous_chain import ContinuousChainWalk
    from statrl_drake.model_based import UniformBoxPolicy, collect_transitions

    rng = np.random.default_rng(seed)
    env = ContinuousChainWalk(variant=variant)
    policy = UniformBoxPolicy(env.action_low, env.action_high)
    x, y = collect_transitions(env.rollout(policy, budget, horizon, rng))
    xt, yt = collect_transitions(env.rollout(policy, n_test // horizon, horizon, rng))
    inside = (yt[:, 0] > env.state_low + 1e-9) & (yt[:, 0] < env.state_high - 1e-9)
    xt, yt = xt[inside], yt[inside]
    model_seed = int(rng.integers(2**31))
    out = {}
    for widths in ("shared", "per_input"):
        t0 = time.process_time()
        model = density.LSCDE(random_state=model_seed, widths=widths).fit(x, y)
        out[widths] = {
            "loglik": float(np.mean(model.log_density(xt, yt))),
            "cpu": time.process_time() - t0,
            "widths": np.r_[model.input_widths_, model.output_widths_],
        }
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10)
    args = parser.parse_args(argv)
    with threadpool_limits(1):
        for variant in ("gaussian", "bimodal"):
            runs = [one_run(variant, seed) for seed in range(args.runs)]
            a = np.array([r["per_input"]["loglik"] for r in runs])
            b = np.array([r["shared"]["loglik"] for r in runs])
            se = lambda v: v.std(ddof=1) / np.sqrt(len(v))  # noqa: E731
            p = stats.ttest_rel(a, b).pvalue if len(a) > 1 else float("nan")
            w = np.array([r["per_input"]["widths"] for r in runs])
            print(
                f"{variant:8s} runs {len(runs)}: shared {b.mean():.3f} ({se(b):.3f}), per-input "
                f"{a.mean():.3f} ({se(a):.3f}); per-input ahead in {int(np.sum(a > b))}, "
                f"paired t p = {p:.3g}; CPU per fit shared "
                f"{np.mean([r['shared']['cpu'] for r in runs]):.2f} s, per-input "
                f"{np.mean([r['per_input']['cpu'] for r in runs]):.2f} s; median widths "
                f"(s, a, s') {np.round(np.median(w, axis=0), 3).tolist()} against shared "
                f"{np.median([r['shared']['widths'][0] for r in runs]):.3f}"
            )


if __name__ == "__main__":
    main()
