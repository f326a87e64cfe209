"""Finished runs, read back: :func:`load_run`, :func:`record_trial` and :func:`format_summary`.

A run directory (written by :func:`statrl_drake.runner.run_experiment`) holds
``config.json``, ``trials.jsonl`` and, once the run has finished, ``summary.json``.
:func:`load_run` returns them as the experiment's own ``Config`` dataclass, the trial
results and the summary, without running anything; ``statrl record`` and ``statrl show``
are built on it.

A run directory is data: someone may hand it to you. So :func:`load_run` imports only a
registered experiment (:data:`statrl_drake.experiments.EXPERIMENTS` and the names added
with :func:`statrl_drake.experiments.register`) or the experiment its caller names
(``experiment=``, ``statrl show RUN_DIR --experiment MODULE``), never a module that
``config.json`` names; and it checks every file it reads (bounded JSON, the stored config
against its ``Config``'s field types and ranges, see :mod:`statrl_drake.configs`), so a
damaged or hostile directory is one :class:`RunDirError`.

The recording hook
------------------
An experiment that records its learned policy defines

``record(config, trial, summary, path) -> list[pathlib.Path]``
    Write a Meshcat HTML recording of ``trial``'s learned policy (``trial`` is one result
    of ``run_trial``; ``summary`` is ``summary.json``, or ``None`` for a run that has not
    finished) to ``path``, and return the paths written. An experiment with several
    policies per trial (one per task) may write several files named after ``path``.

:func:`record_trial` calls it, staged like the runner's outputs: every file appears whole
or not at all.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from statrl_drake import configs, protocol, rundir
from statrl_drake._files import loads_json
from statrl_drake.claims import final_numbers, is_number
from statrl_drake.records import TRIALS_FILE, TrialsFileError, read_trials

__all__ = [
    "NoRecordHookError",
    "RunDirError",
    "StoredRun",
    "format_summary",
    "load_run",
    "record_trial",
]


class RunDirError(ValueError):
    """A directory given to :func:`load_run` is not a readable run directory."""


class NoRecordHookError(LookupError):
    """The run's experiment has no ``record`` hook (it makes no recordings)."""


@dataclass(frozen=True)
class StoredRun:
    """A run read back from its directory.

    Attributes
    ----------
    out_dir : pathlib.Path
    module : module
        The experiment module (``config.json``'s ``module``).
    config
        The experiment's ``Config``; fields the Config has gained since the run count
        as their defaults.
    trials : list of dict
        Results of the finished trials among ``0 .. n_trials - 1``, in index order.
    indices : list of int
        The index of each of ``trials`` (``0 .. n_trials - 1`` once the run is complete).
    summary : dict or None
        ``summary.json``, or ``None`` before the run has finished.
    root_seed : int
    quick : bool
    warnings : tuple of str
        What looks wrong but does not stop reading the run, e.g. a ``summary.json`` written
        by another experiment or config than ``config.json`` (``statrl show`` prints them).
    """

    out_dir: pathlib.Path
    module: ModuleType
    config: Any
    trials: list[dict]
    indices: list[int]
    summary: dict | None
    root_seed: int
    quick: bool
    warnings: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return protocol.experiment_name(self.module)

    def trial(self, index: int) -> dict:
        """The result of trial ``index``; :class:`RunDirError` if it has not finished."""
        if index not in self.indices:
            done = ", ".join(map(str, self.indices)) or "none"
            raise RunDirError(f"{self.out_dir} has no finished trial {index} (finished: {done})")
        return self.trials[self.indices.index(index)]


def load_run(out_dir: str | os.PathLike, experiment: str | ModuleType | None = None) -> StoredRun:
    """Read a run directory: its config (as the experiment's ``Config``), trials, summary.

    Parameters
    ----------
    out_dir : path-like
        The run's directory.
    experiment : str or module, optional
        The experiment the run belongs to (a registered name, a dotted module path or the
        module). Without it, the experiment ``config.json`` names is used only if it is
        registered: a run directory never decides which code is imported.

    Raises
    ------
    RunDirError
        One line naming the problem: no ``config.json``, one that is not the runner's, an
        experiment that is not registered (and not given) or cannot be imported, a run of
        another experiment than ``experiment``, a stored field its ``Config`` no longer has
        or a value it cannot hold, or a damaged ``trials.jsonl`` or ``summary.json``.

    Examples
    --------
    >>> import sys, tempfile
    >>> from statrl_drake import runner
    >>> out = tempfile.mkdtemp()
    >>> _ = runner.run_experiment("fig1_8", quick=True, out_dir=out, progress=False)
    >>> run = load_run(out)
    >>> type(run.config).__name__, run.indices, run.summary["meta"]["experiment"]
    ('Config', [0], 'fig1_8')
    """
    out_dir = pathlib.Path(out_dir)
    config_path = out_dir / rundir.CONFIG_FILE
    stored = _read_json(config_path, "the run's config")
    if not isinstance(stored, dict) or not isinstance(stored.get("config"), dict):
        raise RunDirError(f"{config_path} is not a run's config.json (no 'config' object)")
    module = _module(config_path, stored, experiment)
    config = _config(config_path, module, stored["config"])
    root_seed, quick = _run_settings(config_path, stored)
    try:
        records = read_trials(out_dir / TRIALS_FILE)
    except TrialsFileError as err:
        raise RunDirError(str(err)) from err
    name = protocol.experiment_name(module)
    digest = protocol.config_hash(name, config)
    hashes = {digest, protocol.fields_hash(name, stored["config"])}
    indices = sorted(
        i for i, r in records.items() if i < config.n_trials and r["config_hash"] in hashes
    )
    summary_path = out_dir / rundir.SUMMARY_FILE
    summary, warnings = None, ()
    if summary_path.exists():
        summary = _read_json(summary_path, "the summary")
        if not isinstance(summary, dict):
            raise RunDirError(
                f"{summary_path} is not a run's summary: it holds a {type(summary).__name__}, "
                "not an object"
            )
        warnings = _summary_warnings(summary_path, summary, name, hashes, digest)
    return StoredRun(
        out_dir=out_dir,
        module=module,
        config=config,
        trials=[records[i]["result"] for i in indices],
        indices=indices,
        summary=summary,
        root_seed=root_seed,
        quick=quick,
        warnings=warnings,
    )


def _read_json(path: pathlib.Path, what: str) -> Any:
    if not path.exists():
        raise RunDirError(f"{path.parent} is not a run directory: it has no {path.name}")
    try:
        return loads_json(path.read_bytes())
    except (OSError, ValueError) as err:
        raise RunDirError(f"{path} is not readable as {what}: {err}") from err


def _module(
    config_path: pathlib.Path, stored: dict, experiment: str | ModuleType | None
) -> ModuleType:
    """The run's experiment: the one the caller names, else the registered experiment
    ``config.json`` names, by its name or by its module path (runs stored before the
    experiments moved into ``statrl_drake.experiments`` read ``experiments.<name>`` there,
    and are found by their name)."""
    from statrl_drake import experiments

    name, path = stored.get("experiment"), stored.get("module")
    if experiment is None:
        registered = {experiments.module_path(n): n for n in experiments.names()}
        if isinstance(name, str) and name in experiments.names():
            experiment = name
        elif isinstance(path, str) and path in registered:
            experiment = registered[path]
        else:
            raise RunDirError(
                f"{config_path} names the experiment {name!r} (module {path!r}), which is not "
                "registered, so it cannot be loaded: a run directory does not choose the code "
                "statrl imports; name the experiment yourself if you trust it (statrl "
                "show/record RUN_DIR --experiment MODULE, load_run(dir, experiment=MODULE))"
            )
    try:
        module = protocol.load_experiment(experiment)
    except (ImportError, LookupError, protocol.ExperimentProtocolError) as err:
        raise RunDirError(
            f"{config_path}: experiment {experiment!r} cannot be loaded: {err}"
        ) from err
    if isinstance(name, str) and name != protocol.experiment_name(module):
        raise RunDirError(
            f"{config_path} is a run of {name!r}, not of {protocol.experiment_name(module)!r}"
        )
    return module


def _run_settings(config_path: pathlib.Path, stored: dict) -> tuple[int, bool]:
    """``root_seed`` and ``quick`` as stored: a non-negative int and a bool."""
    root_seed, quick = stored.get("root_seed", 0), stored.get("quick", False)
    if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
        raise RunDirError(f"{config_path}: root_seed is {root_seed!r}, expected an int >= 0")
    if not isinstance(quick, bool):
        raise RunDirError(f"{config_path}: quick is {quick!r}, expected true or false")
    return root_seed, quick


def _config(config_path: pathlib.Path, module: ModuleType, fields: dict):
    cls = module.Config
    known = {f.name for f in dataclasses.fields(cls)}
    gone = sorted(set(fields) - known)
    if gone:
        raise RunDirError(
            f"{config_path} has fields {module.__name__}.Config no longer has: {', '.join(gone)}"
        )
    try:
        values = configs.coerce_fields(cls, protocol.complete_config_fields(fields, cls))
        config = cls(**values)
        configs.check_config(config)  # the check the CLI and the runner make
    except (TypeError, ValueError) as err:
        raise RunDirError(f"{config_path}: not a {module.__name__}.Config: {err}") from err
    return config


def _summary_warnings(
    path: pathlib.Path, summary: dict, name: str, hashes: set[str], digest: str
) -> tuple[str, ...]:
    """A warning if ``summary.json`` was not written for the run ``config.json`` holds."""
    meta = summary.get("meta")
    if not isinstance(meta, dict):
        return (f"{path} has no run metadata ('meta'): it may not be this run's summary",)
    experiment, stamp = meta.get("experiment"), meta.get("config_hash")
    if experiment != name or not isinstance(stamp, str) or stamp not in hashes:
        return (
            f"{path} was written by a run of {_short(experiment)} (config {_short(stamp)}), "
            f"but config.json holds a run of {name!r} (config {digest!r}): the summary is "
            "not this run's",
        )
    return ()


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a value read from a file)."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ------------------------------------------------------------------ recording
def record_trial(
    run: StoredRun, index: int = 0, path: str | os.PathLike | None = None
) -> list[pathlib.Path]:
    """Write the Meshcat HTML recording of trial ``index``'s learned policy.

    ``path`` defaults to ``<run dir>/<name>-trial<index>.html``. The experiment's ``record``
    hook (see the module docstring) writes into a staging directory beside ``path``; its
    files are then moved into place whole.

    Raises
    ------
    NoRecordHookError
        If the experiment has no ``record`` hook.
    RunDirError
        If trial ``index`` has not finished.
    """
    hook = getattr(run.module, "record", None)
    if not callable(hook):
        raise NoRecordHookError(
            f"experiment {run.name} ({run.module.__name__}) has no record hook: it makes no "
            "recordings"
        )
    trial = run.trial(index)
    path = pathlib.Path(path) if path is not None else run.out_dir / f"{run.name}-trial{index}.html"
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(staging: pathlib.Path) -> list:
        try:
            return hook(run.config, trial, run.summary, staging / path.name)
        except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
            # The stored result is data too: one that lacks what the hook replays is not a
            # readable trial of this experiment.
            what = f"{err.args[0]!r} is missing" if isinstance(err, KeyError) else str(err)
            raise RunDirError(
                f"{run.out_dir}: trial {index}'s stored result cannot be replayed by "
                f"{run.name}'s record hook ({type(err).__name__}: {what})"
            ) from err

    return rundir.write_outputs(write, "record", (), path.parent)


# -------------------------------------------------------------------- showing
def format_summary(summary: Mapping) -> str:
    """``summary.json`` as a readable table: the run, the final means ± standard errors
    per method, and the book's claims with their verdicts.

    Examples
    --------
    >>> print(format_summary({"final_mean": {"a": 1.0, "b": 0.5}, "final_se": {"a": 0.1, "b": 0.2},
    ...                       "claims": [{"claim": "a beats b", "verdict": "supported",
    ...                                   "mean_difference": 0.5, "se_difference": 0.1,
    ...                                   "p_value": 0.01, "n_runs": 10}]}))
    final (mean ± s.e. over trials)
      a  1 ± 0.1
      b  0.5 ± 0.2
    claims (one-sided t-tests, paired by run unless two run counts are given)
      supported        a beats b  (difference 0.5 ± 0.1, p = 0.01, 10 runs)
    """
    lines = _header(summary.get("meta"))
    finals = final_numbers(summary)
    if finals:
        lines.append("final (mean ± s.e. over trials)")
        width = max(len(name) for name, _, _ in finals)
        for name, mean, se in finals:
            lines.append(
                f"  {name:<{width}}  {_number(mean)}{'' if se is None else ' ± ' + _number(se)}"
            )
    tests = _tests(summary.get("claims"))
    if tests:
        lines.append("claims (one-sided t-tests, paired by run unless two run counts are given)")
        lines += tests
    improvement = summary.get("improvement")
    if isinstance(improvement, Mapping):
        tests = _tests(list(improvement.values()))
        if tests:
            lines.append("improvement (final against start, paired by run)")
            lines += tests
    checks = _checks(summary.get("claims"), "")
    if checks:
        lines.append("claims")
        lines += checks
    if not finals and not tests and not checks:
        keys = ", ".join(sorted(k for k in summary if k != "meta"))
        lines.append(f"no final means or claims in this summary; its keys: {keys}")
    return "\n".join(lines)


def _header(meta: Any) -> list[str]:
    if not isinstance(meta, Mapping):
        return []
    n = meta.get("n_trials")
    text = f"{meta.get('experiment', '?')}: {n} trial{'' if n == 1 else 's'}"
    text += f", root seed {meta.get('root_seed')}, config {meta.get('config_hash')}"
    if meta.get("quick"):
        text += ", --quick"
    if isinstance(meta.get("elapsed_seconds"), (int, float)):
        text += f", {meta['elapsed_seconds']:.1f} s"
    return [text]


def _tests(claims: Any, indent: str = "  ") -> list[str]:
    """One line per claim tested by :mod:`statrl_drake.experiments.stats` (``paired``,
    ``unpaired`` or ``best``), given as a list or as a mapping of names to claims."""
    if isinstance(claims, Mapping):
        claims = list(claims.values())
    if not isinstance(claims, list):
        return []
    lines = []
    for claim in claims:
        if not (isinstance(claim, Mapping) and "claim" in claim and "verdict" in claim):
            continue
        line = f"{indent}{claim['verdict']!s:<16} {claim['claim']}"
        if is_number(claim.get("mean_difference")):
            line += f"  (difference {_number(claim['mean_difference'])}"
            if is_number(claim.get("se_difference")):
                line += f" ± {_number(claim['se_difference'])}"
            if is_number(claim.get("p_value")):
                line += f", p = {_number(claim['p_value'])}"
            runs = claim.get("n_runs")
            if isinstance(runs, list):  # unpaired: the two groups' sizes
                runs = " + ".join(str(n) for n in runs)
            line += f", {runs} runs)" if runs is not None else ")"
        lines.append(line)
        lines += _tests(claim.get("comparisons"), indent + "    ")
    return lines


def _checks(claims: Any, where: str) -> list[str]:
    """The yes/no readings of a ``claims`` dict (``{"holds": {"...": True}}`` and the like)."""
    if not isinstance(claims, Mapping):
        return []
    lines = []
    for key, value in claims.items():
        if isinstance(value, bool):
            lines.append(f"  {'holds' if value else 'does not hold':<16} {where}{key}")
        elif isinstance(value, Mapping):
            lines += _checks(value, f"{where}{key}.")
    return lines


def _number(value: float) -> str:
    return f"{value:.4g}"
