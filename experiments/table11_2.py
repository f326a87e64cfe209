"""Tables 11.1 / 11.2, humanoid rows: transition-density error and dimension, 2/4/9 joints.

§11.3.2: transitions ``(s, a, s')`` of the simulated CB-i upper body
(:mod:`statrl_drake.drake.humanoid`) with 2 joints (right shoulder pitch, right elbow pitch;
``systems/humanoid_2dof.yaml``), 4 joints (plus right shoulder roll and waist yaw;
``systems/humanoid_4dof.yaml``) and all 9 (``systems/humanoid_9dof.yaml``). The input
``x = (s, a)`` has ``3 x joints`` entries (angles [rad], angular velocities [rad/s],
target angles [rad]) and the output ``y = s'`` ``2 x joints``: (6, 4), (12, 8), (27, 18).

Data (:func:`statrl_drake.experiments._ch11_data.collect_humanoid`): every command is the
joint's current angle plus ``U[-0.087, 0.087]`` rad, sent to the PD controller with the
book's bimodal noise added (``N(0, 0.034^2)`` w.p. 0.6, ``N(-0.087, 0.034^2)`` w.p. 0.4, per
joint and step); the recorded action is the command without the noise. 500, 1,000 and 1,500
transitions, of which ``n`` = 100, 200 and 500 drawn at random for fitting and the rest held
out. Choices the book does not state: episodes of 10 control steps (0.5 s), each from a
start pose drawn uniformly within +-0.3 rad of the scenarios' standing pose (clipped into
the action box), at rest; a fresh data set per run. The noise is added by the
data-collection policy rather than by the scenario's actuators, which is the same thing
since it only enters through the commanded target.

One trial is one run of the book's 10; methods (the outside references ``sir_lscde`` and
``none_smkde`` included), dimension choice, units, log-likelihoods, failed cells, t-test
marks and the ``summary.json`` keys are those of :mod:`statrl_drake.experiments.table11_1`
(:mod:`statrl_drake.experiments._ch11_methods`). For these rows ``error_unit_range`` divides
every output by its range over that run's whole data set. statsmodels' ``cv_ml`` grows
quickly with the dimension: one fit took 40 s at the 4-joint size (n = 200, 20 bandwidths)
and 277 s at the 9-joint size (n = 500, 45 bandwidths) on synthetic data of those shapes,
one core.

LSCDE with a width per input and output coordinate (``--set
methods=none_lscde,none_lscdepi``, every training pair a centre; 5 runs of this protocol,
unit-range held-out log-likelihood, shared -> per-input): 2 joints 1.78 (0.11) -> 3.08
(0.09), 4 joints 3.22 (0.10) -> 5.03 (0.09), 9 joints 5.30 (0.18) -> 10.35 (0.22), ahead in
every run (paired p <= 5e-5); CPU per fit 0.6 -> 1.3 s, 0.9 -> 3.5 s, 4.1 -> 40.5 s. Its
squared-loss error is far lower too (9 joints -1,020 -> -787,800: the narrower output
widths enter it as ``prod_k 1 / sigma_yk``).

Cost: about 4.5 minutes per run on one busy core, most of it the 9-joint reducers (every
candidate dimension, 3 restarts each) and eps-KDE's selection over them at n = 500. The
stored full run used ``--set dims=[1,2,3,4,5,6,7,8,9,10,12,14,16,18,21,24,27]`` (17 of the
27 candidate dimensions for 9 joints; all of them for 2 joints, 11 of 12 for 4) and took
45 minutes for the 10 runs; the default (``dims=None``) tries every dimension. That was
with LSCDE's 100 centres; with every training pair a centre (the Config's default
``lscde_options``) one LSCDE fit at 9 joints takes about 2.6 s instead of 0.2 s, which adds
an estimated 2-3 minutes per run (27 candidate dimensions after each reducer).
"""

from __future__ import annotations

import dataclasses
import pathlib
from dataclasses import dataclass

import numpy as np
from statrl_drake.experiments import _ch11_data, _ch11_methods, _ch11_report

NAME = "table11_2"
REPRODUCES = (
    "Tables 11.1 and 11.2 (humanoid rows: 2, 4 and 9 joints of CB-i): transition-density "
    "error and chosen dimension of SCE / SMI / no reduction with LSCDE and eps-KDE"
)


@dataclass
class Config(_ch11_methods.TableMethods):
    """Settings of the humanoid rows of Tables 11.1 and 11.2 (defaults: the book's; the
    methods' fields are :class:`~statrl_drake.experiments._ch11_methods.TableMethods`')."""

    n_trials: int = 10
    """Runs (fresh data and a random split each); the book: 10."""
    joints: tuple[int, ...] = (2, 4, 9)
    """Rows: the number of commanded joints."""
    n_samples: tuple[int, ...] = (500, 1000, 1500)
    """Transitions collected per row."""
    n_train: tuple[int, ...] = (100, 200, 500)
    """Of which used for fitting (the rest is held out)."""
    episode_length: int = 10
    """Control steps per episode of the data collection (our choice)."""
    start_spread: float = 0.3
    """Half-width [rad] of the uniform start angles around the standing pose (our choice)."""

    def quick(self) -> Config:
        return dataclasses.replace(
            self,
            n_trials=2,
            joints=(2, 4),
            n_samples=(60, 60),
            n_train=(30, 30),
            dims=[1, 2],
            reducer_options={"n_restarts": 1, "max_iter": 2, "n_folds": 3, "n_centers": 20},
            lscde_options={"n_centers": 20, "n_folds": 3, "lams": [0.01, 0.1, 1.0]},
            kde_options={"n_folds": 3},
        )


def _check(config: Config) -> None:
    sizes = {len(config.joints), len(config.n_samples), len(config.n_train)}
    if len(sizes) != 1:
        raise ValueError(
            f"joints, n_samples and n_train must have one entry per row, got "
            f"{config.joints}, {config.n_samples}, {config.n_train}"
        )


def row_key(joints: int) -> str:
    return f"joints{joints}"


def run_trial(config: Config, seed: int, progress=None) -> dict:
    """One run: fresh transitions of every joint count, a random split, all methods;
    ``progress(done, total)`` after each joint count."""
    _check(config)
    streams = np.random.SeedSequence(seed).spawn(len(config.joints))
    out = {}
    for joints, n_samples, n_train, stream in zip(
        config.joints, config.n_samples, config.n_train, streams, strict=True
    ):
        collect_rng, split_rng = (np.random.default_rng(s) for s in stream.spawn(2))
        X, Y = _ch11_data.collect_humanoid(
            joints, n_samples, config.episode_length, collect_rng, config.start_spread
        )
        out[row_key(joints)] = _ch11_methods.evaluate_split(
            X, Y, n_train, None, split_rng, config.settings(), config.methods
        )
        if progress is not None:
            progress(len(out), len(config.joints))
    return out


def summarize(config: Config, trials: list[dict]) -> dict:
    _check(config)
    rows = [row_key(j) for j in config.joints]
    summary = _ch11_report.summarize_runs(rows, trials)
    summary["rows"] = {
        row_key(j): [[3 * j, 2 * j], n] for j, n in zip(config.joints, config.n_train, strict=True)
    }
    summary["units"] = (
        "error: y standardised with the training split's mean and deviation; "
        "error_unit_range: y divided per output by its range over the run's data set (our "
        "reading of the book's units); book: Table 11.1's printed value times its Scale"
    )
    return summary


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    path = pathlib.Path(out_dir) / "table11_2.png"
    return _ch11_report.plot_tables(summary, _rows(summary), "CB-i transitions", path)


def artifacts(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    path = pathlib.Path(out_dir) / "table11_2.md"
    text = _ch11_report.markdown_tables(summary, _rows(summary))
    path.write_text("## Tables 11.1 and 11.2, humanoid rows\n\n" + text)
    return [path]


def _rows(summary: dict) -> dict:
    return {ds: (tuple(v[0]), v[1]) for ds, v in summary["rows"].items()}
