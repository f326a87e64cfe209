"""Figure 8.5: ball balancing, expected return over iterations for NIW, PIW and RRR.

§8.3. A 7-DOF arm balances a ball on a tray (:class:`~statrl_drake.drake.ball_balancing.
BallBalancing`); two Gaussian policies (one per tray axis, 9 kernels, the book's ``mu_1``,
``sigma_1 = 0.1``) are updated by RWR with sample reuse, 10 new episodes of 20 steps per
iteration, ``gamma = 0.99``: NIW (``nu = 0``), PIW (``nu = 1``) and RRR (``nu`` by IWCV).
10 trials; after every update the policy is scored on 20 fresh test episodes. The marks are
the book's "best or comparable to the best" (paired t-test at 5 % against the best mean of
the three at that iteration). Outside lines on the same episode budget: RWR without reuse
and CMA-ES (:mod:`statrl_drake.experiments._ch8`).

The book's reading: RRR keeps improving; NIW saturates after the 3rd iteration; PIW improves
first and drops at the 5th. :func:`summarize` tests each of these on the trials.

Measured (``statrl run fig8_5``, the book's protocol and interpolation, 10 trials; a trial
costs about 3.5 CPU min): test return (two axes summed, maximum 36.4) at updates
0 / 3 / 5 / 10, mean of 10 (standard errors 0.09-0.2; RWR 0.1-0.3, CMA-ES 0.5-1.1):

=======  =====  =====  =====  =====
NIW      1.60   1.99   2.18   2.08
PIW      1.60   1.41   1.35   1.05
RRR      1.60   1.94   2.15   2.01
RWR      1.60   2.15   2.43   2.99
CMA-ES   2.47   5.46   5.94   5.51
=======  =====  =====  =====  =====

RRR chose a mean ``nu`` of 0.05-0.13 per update, so it tracks NIW; PIW falls behind from
the 2nd update on (not best or comparable from then on), its deviation growing as the
per-decision weights concentrate on a few episodes (the book's instability of ``nu = 1``,
earlier than its 5th iteration). None of the book's readings is significant (paired
t-tests: RRR after 10 > after 3, p = 0.30; PIW after 4 > initial, p = 0.92): all returns
stay low because the initial policy throws the ball off this tray within 0.4-1 s and ten
updates barely change that; RWR without reuse gains a little more; CMA-ES is scored with
its noise-free mean policy, which from the same start already returns 2.5 instead of 1.6.

The scaled protocol (``statrl run fig8_5 --set mean_scale=0.1 --set sigma=0.01 --set
methods=niw,piw,rrr``: the book's start shrunk tenfold, everything else as printed; about
5 CPU min a trial, the ball staying on costs more contact), 2 trials so far: NIW
12.55 / 13.52 / 15.22 / 16.52, PIW 12.55 / 13.85 / 16.80 / 20.22, RRR 12.55 / 13.91 /
17.26 / 20.79 at updates 0 / 3 / 5 / 10; RRR chose ``nu`` 0.75 from its 2nd update and 1
from its 8th, so it follows PIW, which here does not collapse. Ordering as in the book
(RRR on top, NIW flattest), but with 2 trials no difference is significant.

Why the ball falls (short diagnostic runs, 10 episodes each unless noted, time on the tray
out of 4 s; a ball rolls at 5/7 g sin(tilt), 0.7 m/s^2 at 0.1 rad):

- the book's ``mu_1`` alone (``sigma`` 1e-4) drops the ball within 1.1-1.7 s under both
  interpolations and both orientations of ``x_pitch`` (``pitch_axis_sign``): its kernel
  at ``(-0.2, 0)`` gives a mean of -0.068 rad at the tray's centre and -0.16 rad at
  ``x = -0.05``, while a zero mean keeps the resting ball on (return 32.3);
- the exploration noise alone (zero mean) at ``sigma`` 0.1 drops it in 0.8 s (book
  interpolation, which ends each period at ``2 a_t - a_{t-1}``) or 1.4 s (continuous); at
  0.03 in 2.1 s or 3.1 s; reading the action as an increment of the target instead does
  not help (0.85 s, 0.98 s; 8 episodes);
- the contact model is not the cause: friction 0.1, 0.6 or 1.0 give the same rolling
  ball; without friction it slides at g sin(tilt), 7/5 as fast, and falls sooner (0.6 s);
- the book's basis can hold the ball: means fitted to ``a = 0.2 (x + 0.5 xdot)`` (sign per
  axis) keep it on in 6 of 6 episodes, return 33.1 (book) and 30.6 (continuous), with
  actions of about 0.01 rad, a tenth of ``sigma_1``;
- RWR is not the cause either: its update matches the book's double sums (tests), and
  a relative ridge of 0.01 (``rwr(..., ridge=)``), which keeps the means of barely visited
  kernels below 0.5 rad instead of 3.4, changes NIW's test return after 6 updates (one
  run, continuous interpolation) only from 2.6 to 2.9;
- nor is the basis: the 3 x 3 grid that the printed centres nearly are
  (``kernel_centers=grid``) ends the same NIW run at 3.0 instead of 2.6.

So every training episode ends with the ball off the tray within about a second, its
return is set by the 4-7 steps before the fall, and the weighted regressions have almost
nothing to separate: the book's initial policy and noise are about ten times too large for a real
rolling ball on a 0.24 m tray, unless the book's simulator tilts the tray much less per
radian of joint angle or keeps the ball on it. Scaled down tenfold (``mean_scale=0.1``,
``sigma`` 0.01, the scaled protocol above) the same methods do learn; an earlier probe of
6 updates under the continuous interpolation gave the same picture (NIW 13.8 -> 18.7,
PIW 13.8 -> 19.9, RRR choosing ``nu = 1`` as PIW).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch8, stats
from statrl_drake.experiments.stats import mean_se

NAME = "fig8_5"
REPRODUCES = "Figure 8.5: ball balancing with a 7-DOF arm, NIW / PIW / RRR (RWR with sample reuse)"


@dataclass
class Config(_ch8.LearningFields):
    """Settings of Figure 8.5 (defaults: the book's protocol; the learning settings are
    :class:`~statrl_drake.experiments._ch8.LearningFields`')."""

    n_trials: int = 10
    """Independent runs (the book: 10)."""
    methods: tuple[str, ...] = ("niw", "piw", "rrr", "rwr", "cma_es")
    """Which methods to run (the first three are the book's)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self, n_trials=1, n_iterations=2, n_episodes=5, horizon=5, test_episodes=2
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Every method from the same seed (its first batch is then the same for all)."""
    env = _ch8.make_env(config.interpolation, config.pitch_axis_sign)
    total = len(config.methods) * config.n_iterations
    out = {}
    for i, method in enumerate(config.methods):
        report = None
        if progress is not None:

            def report(k, i=i):
                progress(i * config.n_iterations + k, total)

        out[method] = _ch8.run_method(method, env, config, seed, report)
    return out


def _best_or_comparable(curves: dict, methods) -> dict:
    """Per iteration: is each method the best mean or not significantly worse (paired t-test
    at 5 %, two-sided) than it."""
    from scipy import stats as scipy_stats

    n_points = len(next(iter(curves.values()))[0])
    marks = {m: [] for m in methods}
    for k in range(n_points):
        values = {m: np.array([c[k] for c in curves[m]]) for m in methods}
        best = max(methods, key=lambda m: values[m].mean())
        for m in methods:
            if m == best:
                marks[m].append(True)
                continue
            d = values[best] - values[m]
            if d.size < 2 or np.all(d == d[0]):
                marks[m].append(bool(d.size < 2 or d[0] == 0))
                continue
            marks[m].append(bool(scipy_stats.ttest_rel(values[best], values[m]).pvalue >= 0.05))
    return marks


def _at(curves, method: str, k: int) -> list[float]:
    return [c[min(k, len(c) - 1)] for c in curves[method]]


def summarize(config: Config, trials: list[dict]) -> dict:
    methods = list(config.methods)
    curves = {m: [t[m]["test_returns"] for t in trials] for m in methods}
    out: dict = {"methods": methods, "iterations": list(range(config.n_iterations + 1))}
    out["returns"], out["returns_se"] = {}, {}
    for m in methods:
        mean, se = mean_se(curves[m])
        out["returns"][m] = mean.tolist()
        out["returns_se"][m] = se.tolist()
    if "rrr" in methods:
        nus = np.array([t["rrr"]["nu"] for t in trials], dtype=float)  # (trials, K, axes)
        out["nu_mean"] = nus.mean(axis=(0, 2)).tolist()
        out["nu_mean_per_axis"] = nus.mean(axis=0).T.tolist()
    book = [m for m in _ch8.BOOK_METHODS if m in methods]
    if book:
        out["best_or_comparable"] = _best_or_comparable(curves, book)
    out["claims"] = _claims_of(config, curves, book)
    return out


def _claims_of(config: Config, curves: dict, book: list[str]) -> list[dict]:
    k_end = config.n_iterations
    claims = []
    if "rrr" in book:
        claims.append(
            stats.paired(
                _at(curves, "rrr", k_end),
                _at(curves, "rrr", 3),
                f"RRR keeps improving: return after {k_end} updates > after 3",
                "rrr@end",
                "rrr@3",
            )  # fmt: skip
        )
    if "niw" in book:
        test = stats.paired(_at(curves, "niw", k_end), _at(curves, "niw", 3),
                              f"NIW after {k_end} updates > after 3 (the book: it saturates, "
                              "so not supported)", "niw@end", "niw@3")  # fmt: skip
        test["book_expects"] = "not supported"
        claims.append(test)
    if "piw" in book:
        for later, earlier, claim in (
            (4, 5, "PIW drops at the 5th update: return after 4 > after 5"),
            (4, 0, "PIW improves first: return after 4 updates > initial"),
        ):
            claims.append(stats.paired(_at(curves, "piw", later), _at(curves, "piw", earlier),
                                       claim, f"piw@{later}", f"piw@{earlier}"))  # fmt: skip
    if len(book) > 1 and "rrr" in book:
        final = {m: _at(curves, m, k_end) for m in book}
        claims.append(stats.best(final, "rrr", f"RRR is the best after {k_end} updates"))
    return claims


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    plt = stats.pyplot()

    path = pathlib.Path(out_dir) / "fig8_5.png"
    fig, (ax, ax_nu) = plt.subplots(
        2, 1, figsize=(6.4, 6.0), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    x = np.array(summary["iterations"])
    marks = summary.get("best_or_comparable", {})
    for m in summary["methods"]:
        mean, se = np.array(summary["returns"][m]), np.array(summary["returns_se"][m])
        style = ":" if m in _ch8.OUTSIDE_METHODS else "-"
        line = ax.errorbar(x, mean, yerr=se, fmt=style, capsize=2, label=_ch8.METHOD_LABELS[m])
        if m in marks:
            hit = np.array(marks[m], dtype=bool)
            ax.plot(x[hit], mean[hit], "o", mfc="none", color=line[0].get_color(), ms=7)
    ax.set_ylabel("return (mean, standard error)")
    ax.set_title(f"Ball balancing, {len(trials)} trials (o: best or comparable, t-test 5 %)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.8)
    if "nu_mean" in summary:
        ax_nu.plot(x[1:], summary["nu_mean"], "s-", color="tab:green", label="RRR: mean nu")
        ax_nu.set_ylim(-0.05, 1.05)
        ax_nu.set_ylabel("nu chosen")
        ax_nu.grid(alpha=0.3)
    ax_nu.set_xlabel(f"iteration (policy updates, {config.n_episodes} new episodes each)")
    stats.save_figure(fig, path)
    return [path]


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / "fig8_8.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final RRR policy balancing the ball (Fig. 8.8)."""
    method = "rrr" if "rrr" in trial else next(iter(trial))
    env = _ch8.make_env(config.interpolation, config.pitch_axis_sign)
    env.record(_ch8.policy_of(method, trial[method]["final"], config.kernel_centers), path, seed=0)
    return [pathlib.Path(path)]
