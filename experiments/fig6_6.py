"""Fig. 6.6: LSPI against LAPI on the Drake acrobot, with and without outliers in the rewards.

The protocol of §6.3: each policy-iteration round ``l = 1..10`` collects 20 training
episodes of 150 steps with the current soft-max policy (temperature ``eta = 10 - l + 1``),
evaluates it on them alone with the Bellman-residual model over the book's 405 Gaussian
kernels (width pi, ``gamma = 1``) — under the squared loss (LSPI) or the absolute loss
(LAPI, a linear program, by default solved by the Frisch-Newton interior point) — and
improves it. Performance is the sum of the *true* rewards of 50 test episodes of 300 steps
of the policy (never used for learning); the last entry of a curve is the policy after the
tenth update.

Reward models of the training samples (``envs``):

- ``"noise_free"``: the height reward of §6.3 as computed from the joint angles;
- ``"laplacian"``: the book's model, Laplacian noise (mean 0, standard deviation 2) added to
  a reward with probability 0.1 (:func:`statrl_drake.envs.reward_noise.laplacian_outliers`);
- ``"camera"``: the reward of the height read from a rendered camera image
  (:mod:`statrl_drake.drake.camera`; the experiment ``fig6_6_camera``).

The runs of LSPI and LAPI in one environment share their seed, so their first round sees
the same episodes; the t-test marks ("o" in the book) are two-sided paired t-tests at 5 %
against the best mean of each round. The claims: without noise the two are comparable; with
Laplacian noise LAPI ends higher than LSPI and improves over its first round.

The acrobot's masses, damping and start state are not in the book (see
:class:`statrl_drake.drake.tasks.Acrobot`), so the absolute sums differ from the book's
figure; the comparison is what is reproduced.

Cost of one run (both methods in both environments) on this 2-core machine: each method and
environment simulates 11 x (20 x 150 + 50 x 300) = 198,000 acrobot steps (about 110 s on an
idle core), and LAPI solves 10 linear programs of 3000 rows and 405 + 3000 variables, 0.5-0.6
CPU s each with the Frisch-Newton interior point (about 20 iterations; Clarabel's primal took
28-40 s on an idle core, 123 s at load average 9; ``experiments/bench/bench_lapi.py``); LSPI's
solves take under a second. So about 8.5 CPU minutes per run (measured: 21 CPU min for the
first 2.5 runs), 7 CPU hours for the book's 50; one niced worker at load average ~10 from
other jobs finished a run in 10-41 min wall.

Measured (30 runs at the full protocol on this 2-core machine, shared with other jobs: root
seeds 0 and 1, 5 runs each, from one commit, and ``statrl run fig6_6 --seed 2 --trials 20``
from a later one whose fig6_6 trials are bit-identical at ``--quick``; pooled as independent
runs of the same protocol). Mean (standard error) of the test sum of rewards:

=============  ======  ==============  ==============  ==============  ==============
environment    method  round 1         round 5         round 10        final policy
=============  ======  ==============  ==============  ==============  ==============
noise_free     lspi      10.1 (0.4) o    10.9 (0.4) o    10.8 (0.4) o    13.2 (0.5) o
noise_free     lapi      10.1 (0.4) o    10.5 (0.4) o    10.0 (0.3) o    11.3 (0.4)
laplacian      lspi      10.4 (0.3) o    10.5 (0.4) o    11.8 (0.3) o    12.0 (0.5) o
laplacian      lapi      10.4 (0.3) o    10.4 (0.4) o    10.7 (0.4) o    11.4 (0.3) o
=============  ======  ==============  ==============  ==============  ==============

("o": best or comparable by the paired t-test at 5 %.) The claims, paired t-tests on the final
policies: without noise LAPI - LSPI -1.90 (se 0.66), two-sided p = 0.007: LSPI slightly
higher, not comparable; with Laplacian noise LAPI - LSPI -0.65 (se 0.62), one-sided p = 0.85:
not higher; improvement over round 1: noise_free lspi +3.10 (p < 1e-4), noise_free lapi +1.20
(p = 0.017), laplacian lspi +1.58 (p = 0.004), laplacian lapi +0.93 (p = 0.024). The outliers
do not lower LSPI (final 13.2 -> 12.0, Welch p = 0.06; mean over the updated policies 11.27 ->
11.25, p = 0.46) nor LAPI. So every policy ends within a few units of the random one (out of
up to 3,000), and the chapter's second claim (LSPI barely improves, LAPI does) is not
reproduced here.

Why (measured by ``fig6_6_outliers``, which evaluates one batch of the first round under the
noise-free rewards and under many outlier draws): on this acrobot neither method learns a
policy far from the uniformly random one, so the returns cannot show what the outliers do.
The first entry of every curve *is* the random policy (the policy evaluated in round 1), and
the final policies gain 1-3 over it out of a possible ~3,000. The soft-max policies stay
within 0.03 of uniform in every round (mean largest action probability 0.33-0.36 over the
training states of a run, against 1/3) because the fitted action gaps (median 0.008 for
LSPI, 0.0003 for LAPI) are 125-30,000 times smaller than the book's temperatures 10..1.
The gaps are small because the signal is rare and partly out of the features' reach: the
random policy spends 1.9 % of its steps above 1.5 m (0.19 % above 1.75 m) — less than the
10 % of rewards the outliers hit, so LAPI's median fit treats the real rewards like outliers
and its Q is nearly flat — and 39 % of its states lie outside every kernel (the joints turn
at up to 10 and 23 rad/s, 90 % quantiles, against centres at 0 and +-pi rad/s of width pi).
At the estimator level the outliers do hurt LSPI more (it keeps 49 % of its greedy actions
under outliers, LAPI 58 %, p = 5e-8), but with gaps this small the policies barely change
(total variation 0.006 for LSPI at eta = 10). What the book's result needs is an arm on which
random torques reach the rewarded heights in a good share of steps *and* the joint speeds
stay near the kernels' +-pi rad/s; with the book's +-50 N m on 0.3 m links these pulled
apart in every variant tried (not shipped): joint damping 4-8 N m s/rad keeps the speeds
inside but random torques then never lift the end effector above 1.5 m; link masses of
2-5 kg instead of 14.3 reach above 1.5 m in 7-9 % of steps but leave 52-59 % of the states
uncovered; a start anywhere on the circle: 3 % of steps, 40 % uncovered. Lowering the
temperatures 10-1000 times or adding a ridge did not make LSPI learn reliably either (final
test sums 11-22 against 12 at the book's settings, 3 runs each, noise-free).

On a task where LSPI does learn, the Drake swing-up pendulum (``fig6_6_pendulum``, the same
protocol with §4.5.1's sizes and kernels, 50 runs), half of the chapter's claim shows: the
outliers cost LSPI most of its gain (mean return over the updated policies -6.4 -> -12.0,
p = 1e-5; final -11.0 -> -25.8) and leave LAPI unchanged, but LAPI is worse than LSPI
without them (final -25.8 against -11.0), so with them it ends comparable (-22.9 against
-25.8, p = 0.30), not above. The mountain car (``--set task=mountain_car``) shows the same
pattern.
"""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import stats
from statrl_drake.experiments.classic_lspi import (
    features_for,
    make_env,
    task_spec,
    tested_gibbs_iteration,
)

NAME = "fig6_6"
REPRODUCES = (
    "Fig. 6.6 (§6.3): sum of rewards over policy iterations, LSPI vs LAPI on the acrobot, "
    "noise-free and Laplacian-noise rewards, t-test marks at 5 %"
)
METHODS = {"lspi": "squared", "lapi": "absolute"}
ENVS = ("noise_free", "laplacian", "camera")


@dataclass
class Config:
    """Settings of Fig. 6.6 (defaults: the book's protocol)."""

    n_trials: int = 50
    """Runs with different seeds (the book: 50)."""
    envs: tuple[str, ...] = ("noise_free", "laplacian")
    """Reward models of the training samples (see the module docstring)."""
    methods: tuple[str, ...] = ("lspi", "lapi")
    """``"lspi"`` (squared loss) and ``"lapi"`` (absolute loss)."""
    n_iterations: int = 10
    """Policy-iteration rounds (eta = 10 - l + 1 reaches 1 at round 10)."""
    n_episodes: int = 20
    """Training episodes per round."""
    horizon: int = 150
    """Training episode length."""
    test_episodes: int = 50
    """Test episodes per evaluated policy."""
    test_horizon: int = 300
    """Test episode length."""
    noise_prob: float = 0.1
    """Probability that a training reward receives Laplacian noise."""
    noise_std: float = 2.0
    """Standard deviation of the Laplacian noise."""
    camera_pixel_noise: float = 12.0
    """``camera``: standard deviation of the Gaussian sensor noise per pixel (0-255 scale)."""
    camera_glare_prob: float = 0.05
    """``camera``: probability per frame of a red glare blob that can be mistaken for the
    end effector."""
    record: bool = True
    """Meshcat recordings of trial 0's LSPI and LAPI policies (Figs. 6.7 / 6.8)."""
    task: str = "acrobot"
    """The Drake task: ``"acrobot"`` (the book's), or ``"pendulum"`` / ``"mountain_car"``
    with their kernels of §4.5 (``experiments/classic_lspi.py``; see ``fig6_6_pendulum``)."""
    temperature: str = "book"
    """Soft-max schedule: ``"book"`` (``eta = 10 - l + 1``) or ``"inverse"`` (``tau = 1 / l``,
    greedier each round)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            n_iterations=2,
            n_episodes=3,
            horizon=30,
            test_episodes=2,
            test_horizon=30,
            record=False,
        )


TASKS = ("acrobot", "pendulum", "mountain_car")
TEMPERATURES = ("book", "inverse")


def _check(config: Config) -> None:
    if config.task not in TASKS:
        raise ValueError(f"task must be among {TASKS}, got {config.task!r}")
    if config.temperature not in TEMPERATURES:
        raise ValueError(f"temperature must be among {TEMPERATURES}, got {config.temperature!r}")
    if "camera" in config.envs and config.task != "acrobot":
        raise ValueError(f"the camera reward model is the acrobot's; task is {config.task!r}")
    for env in config.envs:
        if env not in ENVS:
            raise ValueError(f"envs must be among {ENVS}, got {env!r}")
    for m in config.methods:
        if m not in METHODS:
            raise ValueError(f"methods must be among {tuple(METHODS)}, got {m!r}")


@functools.lru_cache(maxsize=2)
def acrobot_camera(pixel_noise: float, glare_prob: float):
    """The acrobot camera of the camera reward model, one per setting and process."""
    from statrl_drake.drake.camera import AcrobotCamera

    return AcrobotCamera(pixel_noise=pixel_noise, glare_prob=glare_prob)


def training_rewards(config: Config, env_name: str, episodes, info, rng) -> np.ndarray:
    """The rewards the learner sees for training episodes in reward model ``env_name``."""
    if env_name == "noise_free":
        return episodes.rewards
    if env_name == "laplacian":
        from statrl_drake.envs.reward_noise import laplacian_outliers

        return laplacian_outliers(episodes.rewards, rng, config.noise_prob, config.noise_std)[0]
    camera = acrobot_camera(config.camera_pixel_noise, config.camera_glare_prob)
    return camera.rewards(info.states[:, 1:], rng)


def temperature(iteration: int) -> float:
    """The acrobot's soft-max temperature ``eta = 10 - l + 1`` (§6.3), floored at 1."""
    return float(max(10 - iteration + 1, 1))


def schedule(config: Config):
    """The soft-max temperature of round ``l`` for ``config.temperature``."""
    if config.temperature == "inverse":
        return lambda iteration: 1.0 / iteration
    return temperature


def learn(config: Config, env_name: str, method: str, rng: np.random.Generator,
          progress=None) -> dict:  # fmt: skip
    """One run of LSPI or LAPI in one reward model: the test curve and the final policy."""
    spec = task_spec(config.task)
    env = make_env(config.task)

    def collect_batch(policy, iteration):
        train, info = env.rollout_with_info(policy, config.n_episodes, config.horizon, rng)
        if progress is not None:
            progress(iteration)
        return train.replace(rewards=training_rewards(config, env_name, train, info, rng))

    result, test_returns = tested_gibbs_iteration(
        env, features_for(config.task), spec.gamma, collect_batch, schedule(config),
        config.n_iterations, config.test_episodes, config.test_horizon, rng,
        loss=METHODS[method],
    )  # fmt: skip
    solve = [f.solver.solve_time for f in result.fits if f.solver is not None]
    return {
        "test_return": test_returns,
        "train_return": result.returns,
        "theta": result.theta.tolist(),
        "tau": result.policy.tau,
        "solve_seconds": solve,
    }


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """Both methods in every reward model; per model the methods share one seed."""
    _check(config)
    out: dict = {}
    total = len(config.envs) * len(config.methods) * config.n_iterations
    done = 0
    for e, env_name in enumerate(config.envs):
        out[env_name] = {}
        for method in config.methods:
            rng = np.random.default_rng([seed, e])

            def step(_iteration):
                nonlocal done
                done += 1
                if progress is not None:
                    progress(done, total)

            out[env_name][method] = learn(config, env_name, method, rng, step)
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    """``returns``/``returns_se``/``returns_sd``: env -> method -> per round;
    ``best_or_comparable``: env -> method -> per round; ``claims``: the book's statements."""
    out: dict = {"returns": {}, "returns_se": {}, "returns_sd": {}, "best_or_comparable": {},
                 "n_runs": len(trials), "envs": list(config.envs), "task": config.task,
                 "methods": list(config.methods)}  # fmt: skip
    last: dict = {}
    first: dict = {}
    all_curves: dict = {}
    for env in config.envs:
        curves = {m: np.array([t[env][m]["test_return"] for t in trials]) for m in config.methods}
        all_curves[env] = curves
        out["returns"][env] = {m: c.mean(axis=0).tolist() for m, c in curves.items()}
        n = len(trials)
        out["returns_sd"][env] = {m: c.std(axis=0, ddof=1 if n > 1 else 0).tolist()
                                  for m, c in curves.items()}  # fmt: skip
        out["returns_se"][env] = {m: stats.mean_se(c)[1].tolist() for m, c in curves.items()}
        rounds = next(iter(curves.values())).shape[1]
        marks = [stats.mark_best({m: -c[:, k] for m, c in curves.items()}) for k in range(rounds)]
        out["best_or_comparable"][env] = {m: [mk[m] for mk in marks] for m in config.methods}
        last[env] = {m: c[:, -1] for m, c in curves.items()}
        first[env] = {m: c[:, 0] for m, c in curves.items()}
    updated = {env: {m: c[:, 1:].mean(axis=1) if c.shape[1] > 1 else c[:, 0] for m, c in by.items()}
               for env, by in all_curves.items()}  # fmt: skip
    out["claims"] = _claims_of(config, first, last, updated)
    return out


def _claims_of(config: Config, first: dict, last: dict, updated: dict) -> dict:
    """The book's claims, and the outliers' effect on each method (``updated``: each run's
    mean return over the policies after the first update, less noisy than the last one)."""
    claims: dict = {}
    if not {"lspi", "lapi"} <= set(config.methods):
        return claims
    for env in config.envs:
        a, b = last[env]["lapi"], last[env]["lspi"]
        if env == "noise_free":
            test = stats.paired(a, b, "without noise LAPI and LSPI end comparable", "lapi",
                                  "lspi")  # fmt: skip
            # "Comparable" is two-sided: neither direction significant at 5 % in total.
            p_one = test["p_value"]
            if p_one is None:
                test["verdict_two_sided"] = test["verdict"]
            else:
                test["p_two_sided"] = float(min(1.0, 2 * min(p_one, 1 - p_one)))
                higher = "LAPI higher" if test["mean_difference"] > 0 else "LSPI higher"
                test["verdict_two_sided"] = (
                    "comparable" if test["p_two_sided"] >= stats.ALPHA else higher
                )
        else:
            test = stats.paired(a, b, f"{env}: LAPI ends higher than LSPI", "lapi", "lspi")
        claims[f"{env}_lapi_vs_lspi"] = test
        for m in ("lspi", "lapi"):
            claims[f"{env}_{m}_improves"] = stats.paired(
                last[env][m], first[env][m], f"{env}: {m} improves over round 1", m, "first"
            )
    # The outliers' effect on each method: the same method without and with them. The two
    # reward models run on different seeds, so the test is Welch's, not a paired one.
    for env in config.envs:
        if env == "noise_free" or "noise_free" not in config.envs:
            continue
        for m in ("lspi", "lapi"):
            claims[f"{env}_lowers_{m}"] = stats.unpaired(
                last["noise_free"][m],
                last[env][m],
                f"the {env} rewards lower {m}'s final return",
                "noise_free",
                env,
            )
            claims[f"{env}_lowers_{m}_over_rounds"] = stats.unpaired(
                updated["noise_free"][m], updated[env][m],
                f"the {env} rewards lower {m}'s mean return over the updated policies",
                "noise_free", env)  # fmt: skip
    return claims


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return [plot_curves(summary, pathlib.Path(out_dir) / f"{NAME}.png", "Fig. 6.6")]


def plot_curves(summary: dict, path: pathlib.Path, title: str) -> pathlib.Path:
    envs = summary["envs"]
    labels = {"noise_free": "(a) no noise", "laplacian": "(b) Laplacian noise",
              "camera": "camera-estimated height"}  # fmt: skip
    fig, axes = stats.pyplot().subplots(1, len(envs), figsize=(5.0 * len(envs), 3.8), squeeze=False)
    styles = {"lspi": ("tab:blue", "LSPI"), "lapi": ("tab:red", "LAPI")}
    for ax, env in zip(axes[0], envs, strict=True):
        for m in summary["methods"]:
            mean = np.array(summary["returns"][env][m])
            sd = np.array(summary["returns_sd"][env][m])
            rounds = np.arange(1, mean.size + 1)
            color, label = styles[m]
            ax.errorbar(rounds, mean, yerr=sd, color=color, label=label, capsize=2, alpha=0.9)
            marks = np.array(summary["best_or_comparable"][env][m], dtype=bool)
            ax.plot(rounds[marks], mean[marks], "o", mfc="none", mec=color, ms=9)
        ax.set_title(labels.get(env, env))
        ax.set_xlabel("iteration (last: policy after the final update)")
        ax.set_ylabel("sum of rewards (test)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left")
    # two lines: a one-panel figure (the camera variant) is too narrow for one
    task = summary.get("task", "acrobot").replace("_", " ")
    fig.suptitle(f"{title}: {task}, mean and s.d. over {summary['n_runs']} runs\n"
                 "o = best or comparable (paired t-test, 5 %)", fontsize=9)  # fmt: skip
    return stats.save_figure(fig, path)


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    """Meshcat HTML of trial 0's LSPI and LAPI policies in the noisiest reward model."""
    if not config.record:
        return []
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{config.task}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """``<stem>-lspi.html`` and ``<stem>-lapi.html`` (Figs. 6.7 / 6.8) beside ``path``, for
    the last reward model of ``config.envs`` (the noisy one by default)."""
    from statrl_drake.drake.meshcat import record as record_episode
    from statrl_drake.policies import GibbsPolicy

    path = pathlib.Path(path)
    env_name = config.envs[-1]
    paths = []
    for m in config.methods:
        run = trial[env_name][m]
        policy = GibbsPolicy(features_for(config.task), np.array(run["theta"]), tau=run["tau"])
        target = path.with_name(f"{path.stem}-{env_name}-{m}{path.suffix}")
        env = make_env(config.task)
        record_episode(env, policy, target, seed=0, horizon=config.test_horizon)
        paths.append(target)
    return paths
