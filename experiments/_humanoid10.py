"""Shared parts of the CB-i experiments of §10.3.2 (fig10_8, fig10_9, fig10_11, fig10_12).

Task: ``humanoid_2dof_noisy`` / ``humanoid_9dof_noisy`` (:mod:`statrl_drake.drake.humanoid`):
the reaching tasks of ch. 9 with the bimodal actuator noise of §10.3.2.1 (per joint and
decision ``N(0, 3 deg)`` w.p. 0.6, ``N(-5 deg, 3 deg)`` w.p. 0.4) and the reward
``exp(-10 d) - 0.000005 min(c, 10^6)``; ``T = 100``, ``gamma = 0.9``; the deterministic
linear policy ``a = theta^T s``.

Methods, each with a fixed budget of real trajectories:

- **M-PGPE** (:func:`statrl_drake.model_based.m_pgpe`): the whole budget first, by the random
  scheme of §10.3.2.2 (start states with the commanded angles uniform on their range and at
  rest; each target drawn uniformly within 5 degrees of the current angle:
  :class:`~statrl_drake.drake.humanoid.RandomTargetPolicy`); fit the transition model
  (LSCDE or GP) to the ``budget x T`` transitions; then PGPE-OB updates, each on 1,000
  artificial trajectories for the gradient and 1,000 for the baseline, drawn through the
  task's :meth:`~statrl_drake.drake.humanoid.HumanoidReach.model_env`.
- **IW-PGPE** under a sampling schedule ``k x (budget / k)``: gather ``k`` real trajectories
  from the current prior, make 100 importance-weighted PGPE-OB updates on every trajectory
  so far, repeat (:func:`statrl_drake.search.pgpe` with ``updates_per_batch``).

Choices the book leaves open: the initial prior ``eta ~ N(0, I)``, ``tau = 1`` of §9.3.3.1
(the same draw for every method of a trial); the normalised step of length
``learning_rate`` (0.1) for every method; performance = the mean discounted return of
``test_episodes`` fresh real trajectories drawn from the current prior. LSCDE's number of
centres (500 for 2 joints; the book gives 5,000 for 9 joints only) and the GP's
subset-of-data size (its predictive variance costs ``O(m^2)`` per query, 200,000 queries
per update) are ours.
"""

from __future__ import annotations

import functools
import pathlib

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments._reaching import task_env  # one env per task and process

from statrl_drake.policies import GaussianPrior

METHOD_LABELS = {
    "m_pgpe_lscde": "M-PGPE (LSCDE)",
    "m_pgpe_gp": "M-PGPE (GP)",
    "iw_pgpe": "IW-PGPE",
}


def initial_prior(env, rng: np.random.Generator, scale: float = 1.0) -> GaussianPrior:
    """``eta ~ N(0, scale^2 I)``, ``tau = scale`` (§9.3.3.1: ``scale = 1``); one draw of
    ``rng`` for any ``scale``, so runs differing only in ``scale`` share their direction."""
    n = env.linear_policy().n_params
    return GaussianPrior(scale * rng.standard_normal(n), np.full(n, float(scale)))


def test_return(env, prior: GaussianPrior, config, rng) -> float:
    episodes = env.rollout(
        env.linear_policy(), config.test_episodes, config.horizon, rng, param_sampler=prior.copy()
    )
    return float(np.mean(episodes.returns(config.gamma)))


# ------------------------------------------------------------------ IW-PGPE
def iw_pgpe_schedule(env, prior: GaussianPrior, k: int, config, rng, progress=None) -> dict:
    """IW-PGPE-OB gathering ``k`` trajectories ``budget // k`` times, ``updates_per_batch``
    updates after each; the test return of the start prior and after each batch's updates.
    ``progress(update)`` after every update, if given."""
    from statrl_drake.search import iw_pgpe_schedule as schedule

    batches = config.budget // k
    extra = {}
    if progress is not None:

        def report(step) -> None:  # a true return would stop pgpe
            progress(step.iteration + 1)  # the callback counts its updates from 0

        extra["callback"] = report
    test_rng = np.random.default_rng(rng.integers(2**63))
    result = schedule(
        env,
        env.linear_policy(),
        prior,
        budget=config.budget,
        batch_size=k,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        rng=rng,
        updates_per_batch=config.updates_per_batch,
        **extra,
    )
    u = config.updates_per_batch
    rows = [u * b for b in range(batches + 1)]  # after batch b's updates: row u * (b + 1)
    curve = [
        test_return(env, GaussianPrior.from_params(result.params[r]), config, test_rng)
        for r in rows
    ]
    return {
        "trajectories": [k * b for b in range(batches + 1)],
        "updates": rows,
        "test_return": curve,
        "final": result.params[-1].tolist(),
    }


# ------------------------------------------------------------------- M-PGPE
def collect_random(env, n_episodes: int, horizon: int, rng, *, target_window: float,
                   start_speed: float):  # fmt: skip
    """The random budget of §10.3.2.2 (see the module docstring): ``n_episodes`` of
    ``horizon`` steps, each target uniform within ``target_window`` degrees of the current
    angle, start angles uniform on their range with velocities uniform on
    ``[-start_speed, start_speed]`` rad/s."""
    from statrl_drake.drake.humanoid import RandomTargetPolicy
    from statrl_drake.rollout import FunctionSampler

    return env.rollout(
        RandomTargetPolicy(env, np.radians(target_window)),
        n_episodes,
        horizon,
        rng,
        initial_state_sampler=FunctionSampler(
            functools.partial(env.sample_uniform_state, speed=start_speed)
        ),
    )


def collect_budget(env, prior: GaussianPrior, n_episodes: int, horizon: int, rng, *,
                   collection: str, target_window: float, start_speed: float):  # fmt: skip
    """M-PGPE's real budget: the random scheme (``collection="random"``,
    :func:`collect_random`) or the initial prior's policies from the task's start state
    (``"policy"``)."""
    if collection == "random":
        return collect_random(env, n_episodes, horizon, rng, target_window=target_window,
                              start_speed=start_speed)  # fmt: skip
    if collection == "policy":
        return env.rollout(
            env.linear_policy(), n_episodes, horizon, rng, param_sampler=prior.copy()
        )
    raise ValueError(f"collection must be 'random' or 'policy', got {collection!r}")


def make_model(method: str, seed: int, *, lscde_centers: int, gp_train: int,
               model_units: str = "standardized", lscde_widths: str = "shared",
               fit_samples: int | None = None):  # fmt: skip
    """The transition model of an M-PGPE method: LSCDE with ``lscde_centers`` centres and
    ``lscde_widths`` kernel widths, in ``model_units`` (``"standardized"``, or
    ``"degrees"``: :class:`~statrl_drake.density.InUnits` with ``180 / pi``), fitted to
    ``fit_samples`` of its transitions (:class:`~statrl_drake.density.FitOnSubsample`
    seeded ``seed + 1``; all for ``None``); or the GP on a subset of ``gp_train`` pairs."""
    from statrl_drake.density import make_estimator

    if method == "m_pgpe_lscde":
        degrees = model_units == "degrees"
        model = make_estimator(
            "lscde",
            n_centers=lscde_centers,
            random_state=seed,
            widths=lscde_widths,
            standardize=not degrees,
        )
        if degrees:
            model = make_estimator("in_units", estimator=model, factor=180.0 / np.pi)
        if fit_samples is None:
            return model
        return make_estimator(
            "fit_on_subsample", estimator=model, n_samples=fit_samples, random_state=seed + 1
        )
    if method == "m_pgpe_gp":
        return make_estimator("gp", max_train_samples=gp_train, random_state=seed)
    raise ValueError(f"unknown model-based method {method!r}")


def run_m_pgpe(method: str, env, prior, real, config, rng, progress=None) -> dict:
    import time

    from statrl_drake.model_based import m_pgpe

    model = make_model(
        method,
        int(rng.integers(2**31)),
        lscde_centers=config.lscde_centers,
        gp_train=config.gp_train,
        model_units=config.model_units,
        lscde_widths=config.lscde_widths,
        fit_samples=config.fit_samples,
    )
    start = time.perf_counter()
    result = m_pgpe(
        env,
        model,
        env.linear_policy(),
        prior,
        budget_episodes=config.budget,
        n_iterations=config.n_iterations,
        n_artificial=config.n_artificial,
        n_baseline=config.n_artificial,
        horizon=config.horizon,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        rng=rng,
        test_episodes=config.test_episodes,
        real_episodes=real,
        model_env=env.model_env,
        test_every=config.test_every,
        rollout=config.rollout,
        callback=None if progress is None else _updates_done(progress),
    )
    seconds = time.perf_counter() - start
    from statrl_drake.density import innermost

    model = innermost(result.model)  # the fitted clone (inside its subsample/unit wrappers)
    model_returns = np.concatenate([[np.nan], result.search.returns])  # row 0: no update yet
    out = {
        "iterations": result.test_iterations.tolist(),
        "test_return": result.test_returns.tolist(),
        # The model's own return: the mean artificial return of the gradient batch of update
        # i (drawn from the prior before it), for each tested i > 0. Where it runs ahead of
        # test_return, the model is optimistic about the states the policies reach.
        "model_return": [float(model_returns[i]) for i in result.test_iterations[1:]],
        "final": result.search.final_params.tolist(),
        "seconds": seconds,
    }
    if method == "m_pgpe_lscde":
        out["sigma"], out["lam"] = float(model.sigma_), float(model.lam_)
        out["sigma_y"] = float(model.sigma_y_)
        out["active_centres"] = int(np.count_nonzero(model.alpha_))
    return out


def _updates_done(progress):
    """A search callback reporting the updates done so far to ``progress`` (never stops)."""

    def report(step) -> None:
        progress(step.iteration + 1)

    return report


class _Updates:
    """Adds a running offset to per-method update counts for the runner's
    ``progress(done, total)`` (none when the runner gives no ``progress``)."""

    def __init__(self, progress, total: int) -> None:
        self.progress, self.total, self.offset = progress, int(total), 0

    def method(self, n_updates: int):
        if self.progress is None:
            return None
        offset = self.offset
        self.offset += int(n_updates)
        return lambda update: self.progress(offset + int(update), self.total)


def _iw_updates(config, k: int) -> int:
    return (config.budget // k) * config.updates_per_batch


def run_trial(task: str, config, seed: int, progress=None) -> dict:
    """One run of every method in ``config.methods`` (``iw_pgpe`` uses ``config.iw_k``).

    ``progress(done, total)``, if given, after every policy update of every method."""
    n_updates = {m: _iw_updates(config, config.iw_k) if m == "iw_pgpe" else config.n_iterations
                 for m in config.methods}  # fmt: skip
    updates = _Updates(progress, sum(n_updates.values()))
    rng = np.random.default_rng(seed)
    env = task_env(task)
    prior = initial_prior(env, rng, config.prior_scale)
    out = {}
    real = None
    for method in config.methods:
        method_rng = np.random.default_rng(rng.integers(2**63))
        report = updates.method(n_updates[method])
        if method == "iw_pgpe":
            out[method] = iw_pgpe_schedule(env, prior, config.iw_k, config, method_rng, report)
            continue
        if real is None:  # the M-PGPE methods of a trial share one budget
            real = collect_budget(
                env,
                prior,
                config.budget,
                config.horizon,
                np.random.default_rng(rng.integers(2**63)),
                collection=config.collection,
                target_window=config.target_window,
                start_speed=config.start_speed,
            )
        out[method] = run_m_pgpe(method, env, prior, real, config, method_rng, report)
    return out


# ------------------------------------------------------------------ summary
def _mean_se(curves) -> tuple[list, list]:
    mean, se = stats.mean_se(curves)
    return mean.tolist(), se.tolist()


def summarize_methods(config, trials: list[dict], book: dict, claims=()) -> dict:
    """Curves per method; ``claims`` (``(a, b, text)``: "a ends above b") tested on the
    final real returns paired by run, and for every method whether its final real return
    is above its start (:mod:`statrl_drake.experiments.stats`)."""
    out: dict = {"methods": list(config.methods), "n_trials": len(trials), "book": book}
    for m in config.methods:
        mean, se = _mean_se([t[m]["test_return"] for t in trials])
        first = trials[0][m]
        out[m] = {
            "x": first.get("iterations", first.get("updates")),
            "trajectories": first.get("trajectories"),
            "curve_mean": mean,
            "curve_se": se,
            "final_mean": mean[-1],
            "final_se": se[-1],
        }
        if all("model_return" in t[m] for t in trials):
            out[m]["model_return_mean"] = _mean_se([t[m]["model_return"] for t in trials])[0]
        if "seconds" in first:
            out[m]["seconds_mean"] = float(np.mean([t[m]["seconds"] for t in trials]))
        if "active_centres" in first:
            out[m]["active_centres"] = [t[m]["active_centres"] for t in trials]
            out[m]["sigma"] = [t[m]["sigma"] for t in trials]
            out[m]["lam"] = [t[m]["lam"] for t in trials]
    final = {m: [t[m]["test_return"][-1] for t in trials] for m in config.methods}
    start = {m: [t[m]["test_return"][0] for t in trials] for m in config.methods}
    out["claims"] = [
        stats.paired(final[a], final[b], text, a, b)
        for a, b, text in claims
        if a in final and b in final
    ]
    out["improvement"] = {
        m: stats.paired(final[m], start[m], f"{METHOD_LABELS[m]} improves the real return",
                          f"{m} final", f"{m} start")
        for m in config.methods
    }  # fmt: skip
    return out


def plot_methods(config, summary: dict, title: str, path: pathlib.Path) -> list:
    """M-PGPE curves against their updates (bottom axis), IW-PGPE against its updates
    (top axis), as the book's Figures 10.9 and 10.12."""
    fig, ax = stats.pyplot().subplots(figsize=(6.4, 5.6))
    top = None
    schedule = f" ({config.iw_k} x {config.budget // config.iw_k})"
    colours = {"m_pgpe_lscde": "C0", "m_pgpe_gp": "C1", "iw_pgpe": "C2"}
    for m in summary["methods"]:
        s = summary[m]
        x = np.asarray(s["x"])
        axis = ax
        if m == "iw_pgpe":
            top = ax.twiny()
            axis = top
        stats.errorbar(
            axis,
            x,
            s["curve_mean"],
            s["curve_se"],
            color=colours[m],
            label=METHOD_LABELS[m] + (schedule if m == "iw_pgpe" else "") + ", real robot",
        )
        if "model_return_mean" in s:
            # The model's own estimate of a prior's return (no real trajectories): entry i
            # is the gradient batch of update x[i + 1], drawn from the prior after update
            # x[i + 1] - 1, so it is plotted there.
            axis.plot(
                x[1:] - 1,
                s["model_return_mean"],
                ls="--",
                marker="x",
                ms=4,
                color=colours[m],
                label=METHOD_LABELS[m] + ", its model's return",
            )
    ax.set_xlabel(f"M-PGPE update (2 x {config.n_artificial} artificial trajectories each)")
    if top is not None:
        top.set_xlabel(f"IW-PGPE update ({config.updates_per_batch} after each batch)")
    ax.set_ylabel("discounted return (mean and standard error)")
    ax.set_title(title, fontsize=10, pad=30 if top is not None else 6)
    ax.grid(alpha=0.3)
    handles = [h for a in (ax, top) if a is not None for h in a.get_legend_handles_labels()[0]]
    labels = [lb for a in (ax, top) if a is not None for lb in a.get_legend_handles_labels()[1]]
    ax.legend(handles, labels, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    return [stats.save_figure(fig, path)]


# --------------------------------------------------------------- schedules
def schedule_trial(task: str, config, seed: int, progress=None) -> dict:
    """One run of every schedule; ``progress(done, total)`` after every update, if given."""
    rng = np.random.default_rng(seed)
    env = task_env(task)
    prior = initial_prior(env, rng)
    updates = _Updates(progress, sum(_iw_updates(config, k) for k in config.schedules))
    out = {}
    for k in config.schedules:
        child = np.random.default_rng(rng.integers(2**63))
        report = updates.method(_iw_updates(config, k))
        out[str(k)] = iw_pgpe_schedule(env, prior, k, config, child, report)
    return out


def summarize_schedules(config, trials: list[dict], book: dict) -> dict:
    out: dict = {"schedules": [f"{k}x{config.budget // k}" for k in config.schedules]}
    out["n_trials"], out["book"] = len(trials), book
    for k in config.schedules:
        mean, se = _mean_se([t[str(k)]["test_return"] for t in trials])
        out[f"{k}x{config.budget // k}"] = {
            "trajectories": trials[0][str(k)]["trajectories"],
            "curve_mean": mean,
            "curve_se": se,
            "final_mean": mean[-1],
            "final_se": se[-1],
        }
    best = max(out["schedules"], key=lambda s: out[s]["final_mean"])
    out["best_schedule"] = best
    book_best = book.get("best_schedule")
    if book_best in out["schedules"]:
        finals = {
            f"{k}x{config.budget // k}": [t[str(k)]["test_return"][-1] for t in trials]
            for k in config.schedules
        }
        out["claims"] = [stats.best(finals, book_best, book["claim"])]
    return out


def plot_schedules(config, summary: dict, title: str, path: pathlib.Path) -> list:
    fig, ax = stats.pyplot().subplots(figsize=(6.4, 4.2))
    for name in summary["schedules"]:
        s = summary[name]
        stats.errorbar(ax, s["trajectories"], s["curve_mean"], s["curve_se"], label=name)
    ax.set_xlabel(
        f"real trajectories gathered ({config.updates_per_batch} updates after each batch)"
    )
    ax.set_ylabel("return (mean and standard error)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="k x batches")
    return [stats.save_figure(fig, path)]


def record_final(task: str, params: list, path: pathlib.Path) -> list:
    """Meshcat HTML of the prior mean ``eta`` of ``params`` (trial 0's learned policy)."""
    from statrl_drake.drake import record

    env = task_env(task)
    policy = env.linear_policy()
    record(env, policy, path, seed=0, params=np.asarray(params)[: policy.n_params])
    return [path]


def record_schedule(task: str, config, trial: dict, summary: dict | None, path) -> list:
    """Meshcat HTML of ``trial``'s final policy under the schedule with the best final mean
    of ``summary`` (the first of ``config.schedules`` without a summary)."""
    if summary is not None and "best_schedule" in summary:
        k = summary["best_schedule"].split("x")[0]
    else:
        k = str(config.schedules[0])
    return record_final(task, trial[k]["final"], pathlib.Path(path))
