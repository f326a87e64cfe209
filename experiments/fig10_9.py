"""Figure 10.9: M-PGPE (LSCDE / GP) vs IW-PGPE on the noisy 2-joint CB-i reaching task.

§10.3.2.2. A budget of 50 real trajectories (T = 100, gamma 0.9). The M-PGPE methods gather
all 50 at first with the book's random scheme (5,000 transitions), fit the model, and make
PGPE-OB updates on 1,000 + 1,000 artificial trajectories each; IW-PGPE gathers 5 trajectories
10 times (the schedule of Figure 10.8) with 100 updates after each batch. 10 runs. The book's
reading: M-PGPE (LSCDE) tends to beat both M-PGPE (GP) and IW-PGPE. Protocol and choices:
:mod:`statrl_drake.experiments._humanoid10`. Also writes a Meshcat recording of the learned reach.

**The book's data scheme fails on our robot; a wider target window works.** With the book's
random scheme (each target uniform within 5 degrees of the current angle, start states
uniform over the angles' box at rest) M-PGPE (LSCDE) makes the real return *worse* while
its model's own estimate rises. The options below test why, one at a time; each row is
M-PGPE (LSCDE) alone over the default 10 runs (same seeds, same initial priors), "model"
is the model's own estimate of the last prior's return, and ``p`` the one-sided paired
t-test of final > start (``summary.json``'s ``improvement``):

=====================================  =======  ===============  ======  =============
scheme (``--set``)                     start    final (± s.e.)   model   p (final >
                                                                         start)
=====================================  =======  ===============  ======  =============
the book's (default; an earlier run)   -0.83    -1.13 (0.03)     +0.82   (falls)
start speeds uniform on ±40 rad/s      -0.83    -1.10 (0.06)     +0.90   contradicted
(``start_speed=40``, the box the
initial policies reach, 99th pct.)
the book's degrees, not standardised   -0.83    -1.06 (0.05)     +0.92   contradicted
(``model_units=degrees``)
separate LSCDE widths for x and y      -0.83    -1.14 (0.04)     +0.80   contradicted
(``lscde_widths=separate``; its CV
over 9 x 9 x 9 candidates costs 2.5x
the trial)
initial prior 10x narrower             -0.16    -1.19 (0.04)     +0.78   contradicted
(``prior_scale=0.1``)
targets within ±60°                    -0.83    **+0.04 (0.20)** +0.43   3e-4
(``target_window=60``)
targets within ±180°, start speeds     -0.83    -0.27 (0.16)     -0.12   4e-4
±40 rad/s (``target_window=180``,
``start_speed=40``)
initial prior's policies               -0.83    -0.12 (0.11)     0.00    (see below)
(``collection=policy``)
=====================================  =======  ===============  ======  =============

Why: the initial prior's policies (``eta ~ N(0, I)``, ``tau = 1``, as in ch. 9) command
targets far from the current angle -- ``|a - q| > 1.5`` rad in 79-91% of their steps --
and press the joints to 35-40 rad/s, while the book's window keeps ``|a - q| <= 0.087``
rad. LSCDE fitted to such data assigns the policies' real transitions a mean
log-likelihood of -2,851 to -3,996 (-2.6 to -3.0 on data of its own kind), and its mean
next-state errors on them are 0.7-0.9 rad and 18-23 rad/s (``python -m
statrl_drake.experiments.fig10_9_coverage --trials 0
2``). The model then believes the arm goes where
it is told at little cost, and M-PGPE climbs its errors. Start speeds put fast states in
the data, but only for the first steps of each episode and still with gentle targets; the
narrow prior starts from tame policies but learns to exploit the same errors. The units
and separate kernel widths for inputs and outputs change the fit, not what the data
contain. Widening the
window covers the commands: with ±60° the log-likelihood on the initial policies'
transitions is -80 to -103, with ±180° and fast starts -9 to -10, and M-PGPE improves the
real return in both (with ±60° the model is still optimistic by about 0.4 at the end, but
it ranks the priors well enough). The ±180° data cover the initial policies best yet learn
less than ±60°; we have not measured why (our guess: the ±60° data are denser where the
learned, gentler policies go, and the control cost pulls the policies there). Some runs
do not improve under any random scheme (3 of 10 with ±180°, 1 of 10 with ±60°); in the
one we looked at, 92-98% of the initial policies' targets sit on the edges of the box.
The last row is from an earlier run of the same protocol (gathering the budget with the
initial prior's policies; not the book's scheme).

The default keeps the book's scheme; ``--set target_window=60`` is the configuration of
the README's main job.
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

from statrl_drake.experiments import _humanoid10

NAME = "fig10_9"
REPRODUCES = "Figure 10.9: M-PGPE (LSCDE / GP) vs IW-PGPE, noisy 2-joint CB-i reaching"
TASK = "humanoid_2dof_noisy"
BOOK = {
    "claim": "M-PGPE(LSCDE) tends to outperform both M-PGPE(GP) and IW-PGPE",
    "reach": "the M-PGPE(LSCDE) policy of the 60th update reaches the target in 13 steps",
}

CLAIMS = (
    ("m_pgpe_lscde", "m_pgpe_gp", "M-PGPE(LSCDE) ends above M-PGPE(GP)"),
    ("m_pgpe_lscde", "iw_pgpe", "M-PGPE(LSCDE) ends above IW-PGPE"),
)


@dataclass
class Config:
    """Settings of Figure 10.9 (defaults: the book's protocol, with our choices marked)."""

    n_trials: int = 10
    """Runs (the book: 10)."""
    budget: int = 50
    """Real trajectories (N = 50)."""
    horizon: int = 100
    """Trajectory length T."""
    gamma: float = 0.9
    """Discount factor."""
    n_iterations: int = 100
    """M-PGPE updates (the book's axis is not in the text; its example policy is update 60)."""
    n_artificial: int = 1000
    """Artificial trajectories per update, for the gradient and again for the baseline."""
    learning_rate: float = 0.1
    """Normalised step length of every method (our choice)."""
    iw_k: int = 5
    """IW-PGPE batch size k (the book: 5 x 10)."""
    updates_per_batch: int = 100
    """IW-PGPE updates after each batch (the book: 100)."""
    lscde_centers: int = 500
    """LSCDE kernel centres (our choice; the book gives none for 2 joints)."""
    gp_train: int = 150
    """GP training pairs kept (subset of data; our choice): its predictive variance costs
    ``O(m^2)`` per query, 2.1 s of CPU per update at 150 pairs, 5.3 s at 300."""
    test_episodes: int = 50
    """Fresh real trajectories per evaluation."""
    test_every: int = 10
    """Evaluate M-PGPE every this many updates (IW-PGPE after every batch)."""
    methods: tuple[str, ...] = ("m_pgpe_lscde", "m_pgpe_gp", "iw_pgpe")
    """Which methods to run."""
    collection: str = "random"
    """How M-PGPE gathers its budget: ``"random"``, the book's scheme (uniform start
    angles at rest, targets within 5 degrees of the current angle), or ``"policy"``, the
    initial prior's policies from the task's start state (not the book's; with it the
    model covers the states those policies reach; the module docstring's table measures it)."""

    start_speed: float = 0.0
    """Half-width [rad/s] of the uniform start velocities of the random scheme (0: at rest,
    our default reading of "uniform over S")."""
    prior_scale: float = 1.0
    """Initial prior ``eta ~ N(0, s^2 I)``, ``tau = s`` (the book's ch. 9: ``s = 1``)."""
    target_window: float = 5.0
    """Half-width [deg] of the random scheme's targets around the current angle (the
    book: 5)."""
    lscde_widths: str = "shared"
    """LSCDE's kernel widths: ``"shared"`` (the book), ``"separate"`` for x and y, or
    ``"per_input"``, one per state, action and next-state coordinate, searched by
    cross-validation (:class:`~statrl_drake.density.LSCDE`;
    ``--set lscde_widths=per_input``)."""
    rollout: str = "numpy"
    """Where M-PGPE's artificial trajectories run: ``"numpy"`` (:class:`ModelEnv`) or
    ``"drake"`` (the learned model as a stochastic Drake plant in closed loop with the
    batched policy system); the same seed gives the same result on both."""
    model_units: str = "standardized"
    """The model's inputs and outputs: ``"standardized"`` (radians, standardised per
    coordinate) or ``"degrees"`` (the book's units, not standardised)."""
    fit_samples: int | None = None
    """Transitions LSCDE is fitted to, drawn at random from the budget's (``None``: all of
    them, the book's protocol)."""

    def __post_init__(self) -> None:
        if self.collection not in ("random", "policy"):
            raise ValueError(f"collection must be 'random' or 'policy', got {self.collection!r}")
        if self.lscde_widths not in ("shared", "separate", "per_input"):
            raise ValueError(
                "lscde_widths must be 'shared', 'separate' or 'per_input', got "
                f"{self.lscde_widths!r}"
            )
        if self.rollout not in ("numpy", "drake"):
            raise ValueError(f"rollout must be 'numpy' or 'drake', got {self.rollout!r}")
        if self.model_units not in ("standardized", "degrees"):
            raise ValueError(
                f"model_units must be 'standardized' or 'degrees', got {self.model_units!r}"
            )

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=1,
            budget=4,
            horizon=20,
            n_iterations=2,
            n_artificial=10,
            iw_k=2,
            updates_per_batch=2,
            lscde_centers=30,
            gp_train=40,
            test_episodes=2,
            test_every=1,
        )


def run_trial(config: Config, seed: int, progress=None) -> dict:
    return _humanoid10.run_trial(TASK, config, seed, progress)


def summarize(config: Config, trials: list[dict]) -> dict:
    return _humanoid10.summarize_methods(config, trials, BOOK, CLAIMS)


def scheme_label(config: Config) -> str:
    """How M-PGPE's budget was gathered, for figure titles."""
    prior = f", prior scale {config.prior_scale:g}" if config.prior_scale != 1.0 else ""
    if config.collection == "policy":
        return f"budget from the initial prior's policies{prior}"
    speed = f", start speeds ±{config.start_speed:g} rad/s" if config.start_speed else ""
    return f"random budget: targets ±{config.target_window:g}°{speed}{prior}"


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    title = (
        f"CB-i 2 joints, bimodal noise, budget {config.budget} ({len(trials)} runs)\n"
        f"M-PGPE: {scheme_label(config)}"
    )
    return _humanoid10.plot_methods(config, summary, title, pathlib.Path(out_dir) / f"{NAME}.png")


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return record(config, trials[0], summary, pathlib.Path(out_dir) / f"{NAME}.html")


def record(config: Config, trial: dict, summary: dict | None, path: pathlib.Path) -> list:
    """Meshcat HTML of ``trial``'s final prior mean under the first method (``statrl record``)."""
    return _humanoid10.record_final(TASK, trial[config.methods[0]]["final"], pathlib.Path(path))
