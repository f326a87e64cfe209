"""The stored reference results and the reproduction report built from them.

The repository's ``results/`` folder holds runs of the book's experiments at their full
protocol, one run directory per entry (``results/fig10_9``, ``results/fig8_5_scaled``), each
as :func:`statrl_drake.runner.run_experiment` wrote it: ``config.json``, ``trials.jsonl``,
``summary.json`` and the figures (Meshcat recordings are left out: ``statrl record
results/NAME`` makes them from the stored trial). ``results/index.json`` (the *manifest*)
says what each entry is::

    {
      "machine": {"cpu": "...", "blas": "...", ...},
      "entries": {
        "fig8_5_scaled": {
          "experiment": "fig8_5",
          "set": {"mean_scale": "0.1", "sigma": "0.01"},
          "variant": "the scaled start, where the ball stays on the tray",
          "commit": "4eee672", "cpu_seconds": 3000.0, "cpu_trials": 10,
          "stale": null
        }
      },
      "pending": {"fig5_7": "why it has not run yet, and what it costs"}
    }

``set`` holds the ``--set`` overrides of a documented variant (text, as on the command
line); an entry without one is the experiment's defaults, the book's protocol. ``commit``
is the commit of the code that made the trials, ``cpu_seconds`` the CPU time (user +
system) the campaign measured for ``cpu_trials`` of them. A directory of ``results/``
that the manifest does not name is read as its experiment's defaults.

Staleness
---------
An entry is *stale* when its stored config is no longer what its protocol gives today:
:func:`check_results` builds the experiment's ``Config`` with its defaults, applies the
entry's ``set``, and compares its hash (:func:`statrl_drake.protocol.config_hash`) with that
of the stored config completed with the defaults of the fields added since (the
comparison the runner makes when it resumes). A stored field the ``Config`` no longer has,
a ``--quick`` run or a run that :func:`statrl_drake.runs.load_run` cannot read is a problem
too. An entry marked ``"stale": "reason"`` in the manifest is reported with its reason and
is not a problem. ``statrl report --check`` prints the check; the test suite runs it.

The report
----------
:func:`build_report` writes ``index.html`` (static, no scripts, opens offline) and its
Markdown twin ``index.md`` with, for each experiment in book order (the order of
:data:`statrl_drake.experiments.EXPERIMENTS`, variants after their experiment): what the
book reports and what we found (the experiment's docstring), our figures, the key numbers
with standard errors, every claim tested in ``summary.json`` with its verdict and p-value,
the runs done against the book's, the CPU cost per run and the commit that made the runs.
A table at the top counts the claims by how they came out (:func:`claim_outcome`, read by
:mod:`statrl_drake.claims`). A partial run (trials stored, not all of them) is summarised on
the trials it has; its claims are shown and counted apart as *interim*.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from statrl_drake._report_page import CHAPTERS as CHAPTERS  # noqa: F401 - kept importable
from statrl_drake._report_page import Page, build_sections, chapter_of, count_outcomes
from statrl_drake.claims import OUTCOMES, Claim, claim_outcome, entry_claims, flatten_claims
from statrl_drake.claims import book_numbers as book_numbers  # noqa: F401
from statrl_drake.claims import key_numbers as key_numbers  # noqa: F401

__all__ = [
    "MANIFEST",
    "OUTCOMES",
    "Claim",
    "ResultEntry",
    "StaleCheck",
    "build_report",
    "check_results",
    "claim_outcome",
    "chapter_of",
    "default_results_dir",
    "entry_claims",
    "flatten_claims",
    "format_checks",
    "load_entries",
    "read_manifest",
]

MANIFEST = "index.json"
"""The manifest's file name inside the results folder."""


_FIGURE_SUFFIXES = (".png", ".svg", ".jpg", ".jpeg", ".gif")


def default_results_dir() -> pathlib.Path:
    """``results`` in the current directory if there is one, else the repository's
    ``results/`` beside the package (an editable install or a source checkout)."""
    here = pathlib.Path("results")
    if here.is_dir():
        return here
    return pathlib.Path(__file__).resolve().parent.parent / "results"


# ------------------------------------------------------------------------ manifest and entries
def read_manifest(results_dir: os.PathLike | str) -> dict:
    """``results_dir/index.json`` as a dict with ``entries`` and ``pending`` (empty ones if
    the file is missing). Raises ``ValueError`` for a manifest that is not such an object."""
    path = pathlib.Path(results_dir) / MANIFEST
    if not path.exists():
        return {"entries": {}, "pending": {}}
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"{path} is not readable JSON: {err}") from err
    if not isinstance(manifest, dict):
        raise ValueError(f"{path} holds a {type(manifest).__name__}, not an object")
    for key in ("entries", "pending"):
        manifest.setdefault(key, {})
        if not isinstance(manifest[key], dict):
            raise ValueError(f"{path}: {key!r} must be an object")
    for name, entry in manifest["entries"].items():
        if not isinstance(entry, dict) or not isinstance(entry.get("experiment", name), str):
            raise ValueError(f"{path}: entry {name!r} must be an object naming its experiment")
        if not isinstance(entry.get("set", {}), dict):
            raise ValueError(f"{path}: entry {name!r}: 'set' must be an object")
    return manifest


@dataclass
class ResultEntry:
    """One stored run of ``results/`` as the report sees it.

    Attributes
    ----------
    name : str
        The directory's name, e.g. ``"fig8_5_scaled"``.
    experiment : str
        The registered experiment.
    path : pathlib.Path
    meta : dict
        The manifest's entry (empty for a directory it does not name).
    run : statrl_drake.runs.StoredRun or None
        The run read back; ``None`` if it cannot be read (``error`` says why).
    error : str or None
    summary : dict or None
        ``summary.json`` of a complete run, else the experiment's ``summarize`` of the
        finished trials (``interim`` is then true), or ``None``.
    interim : bool
    book_trials : int
        The runs of the book's protocol (the ``Config`` default ``n_trials``).
    """

    name: str
    experiment: str
    path: pathlib.Path
    meta: dict
    run: Any = None
    error: str | None = None
    summary: dict | None = None
    interim: bool = False
    book_trials: int = 0
    summary_error: str | None = None

    @property
    def done(self) -> int:
        return len(self.run.indices) if self.run is not None else 0

    @property
    def planned(self) -> int:
        return self.run.config.n_trials if self.run is not None else 0

    @property
    def complete(self) -> bool:
        return self.run is not None and self.done == self.planned and not self.interim

    @property
    def overrides(self) -> dict:
        return dict(self.meta.get("set") or {})

    def command(self) -> str:
        """The ``statrl run`` command that makes (or resumes) this entry."""
        parts = ["statrl", "run", self.experiment, "--out", f"results/{self.name}"]
        if self.run is not None and self.planned != self.book_trials:
            parts += ["--trials", str(self.planned)]
        for key, value in self.overrides.items():
            text = f"{key}={value}"
            parts += ["--set", f"'{text}'" if re.search(r"[\s\[\]\"',]", text) else text]
        return " ".join(parts)


def _experiment_dirs(results_dir: pathlib.Path) -> list[pathlib.Path]:
    if not results_dir.is_dir():
        return []
    return sorted(p for p in results_dir.iterdir() if (p / "config.json").is_file())


def load_entries(results_dir: os.PathLike | str, *, summarize_partial: bool = True) -> list:
    """Every run directory of ``results_dir`` as a :class:`ResultEntry`, in book order.

    Parameters
    ----------
    results_dir : path-like
    summarize_partial : bool
        Summarise a partial run's finished trials with the experiment's ``summarize``.
    """
    from statrl_drake import experiments, runs

    results_dir = pathlib.Path(results_dir)
    manifest = read_manifest(results_dir)
    entries = []
    for path in _experiment_dirs(results_dir):
        meta = dict(manifest["entries"].get(path.name, {}))
        experiment = meta.get("experiment") or _stored_experiment(path) or path.name
        entry = ResultEntry(path.name, experiment, path, meta)
        try:
            entry.run = runs.load_run(path, experiment=experiment)
            entry.book_trials = entry.run.module.Config().n_trials
        except (runs.RunDirError, ImportError, LookupError, TypeError, ValueError) as err:
            entry.error = str(err)
            entries.append(entry)
            continue
        run = entry.run
        if run.summary is not None and len(run.indices) == run.config.n_trials:
            entry.summary = run.summary
        elif summarize_partial and len(run.indices) >= 2:
            entry.summary, entry.summary_error = _interim_summary(run)
            entry.interim = entry.summary is not None
        entries.append(entry)
    order = {name: i for i, name in enumerate(experiments.names())}
    entries.sort(key=lambda e: (order.get(e.experiment, len(order)), e.name != e.experiment,
                                e.name))  # fmt: skip
    return entries


def _stored_experiment(path: pathlib.Path) -> str | None:
    try:
        name = json.loads((path / "config.json").read_text()).get("experiment")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) else None


def _interim_summary(run: Any) -> tuple[dict | None, str | None]:
    """The experiment's summary of a partial run's finished trials (as if the run had
    been asked for that many)."""
    config = dataclasses.replace(run.config, n_trials=len(run.indices))
    try:
        summary = run.module.summarize(config, list(run.trials))
    except Exception as err:  # an experiment's summary may need every trial's slot
        return None, f"{type(err).__name__}: {err}"
    return (summary if isinstance(summary, dict) else None), None


# ------------------------------------------------------------------------------- staleness
@dataclass
class StaleCheck:
    """The staleness check of one entry: ``status`` is ``"ok"``, ``"stale"`` (differs
    from today's protocol, not marked), ``"marked stale"`` (differs, with the manifest's
    reason) or ``"unreadable"``; ``details`` says what differs."""

    name: str
    status: str
    details: str = ""

    @property
    def problem(self) -> bool:
        return self.status in ("stale", "unreadable")


def check_results(results_dir: os.PathLike | str) -> list[StaleCheck]:
    """Check every stored run of ``results_dir`` against its experiment's ``Config`` today.

    Returns one :class:`StaleCheck` per run directory and per manifest entry without a
    directory. A run is current when its stored config, completed with the defaults of
    the fields the ``Config`` has gained since, hashes like the ``Config``'s defaults
    with the entry's ``set`` overrides applied, and it is not a ``--quick`` run.
    """
    from statrl_drake import configs, protocol, rundir

    results_dir = pathlib.Path(results_dir)
    manifest = read_manifest(results_dir)
    checks = []
    entries = load_entries(results_dir, summarize_partial=False)
    seen = {entry.name for entry in entries}
    for name in sorted(set(manifest["entries"]) - seen):
        checks.append(StaleCheck(name, "unreadable", "named in the manifest, no run directory"))
    for entry in entries:
        reason = entry.meta.get("stale")
        if entry.run is None:
            checks.append(StaleCheck(entry.name, "unreadable", entry.error or "?"))
            continue
        module = entry.run.module
        try:
            expected = configs.apply_overrides(module.Config(), entry.overrides)
        except (configs.ConfigError, TypeError, ValueError) as err:
            checks.append(StaleCheck(entry.name, "unreadable", f"its 'set' is not valid: {err}"))
            continue
        name = protocol.experiment_name(module)
        # the fields as stored (load_run's Config may hold 97 as 97.0: another hash),
        # completed with the defaults of the fields added since, as the runner resumes them
        raw = json.loads((entry.path / rundir.CONFIG_FILE).read_text())["config"]
        stored = protocol.complete_config_fields(raw, module.Config)
        wanted = protocol.config_to_dict(expected)
        diffs = [
            f"{key}: stored {stored.get(key)!r}, protocol {wanted.get(key)!r}"
            for key in sorted(set(stored) | set(wanted))
            if key != "n_trials" and stored.get(key) != wanted.get(key)
        ]
        if entry.run.quick:
            diffs.insert(0, "a --quick run")
        if protocol.fields_hash(name, stored) != protocol.config_hash(name, expected):
            diffs = diffs or ["the config hashes differ"]
        if not diffs:
            checks.append(StaleCheck(entry.name, "ok"))
        elif reason:
            checks.append(StaleCheck(entry.name, "marked stale", f"{reason} ({'; '.join(diffs)})"))
        else:
            checks.append(StaleCheck(entry.name, "stale", "; ".join(diffs)))
    return checks


def format_checks(checks: Sequence[StaleCheck]) -> str:
    """The checks as lines ``status  name  details`` and a closing count."""
    lines = [f"{c.status:<13} {c.name}" + (f"  {c.details}" if c.details else "") for c in checks]
    problems = sum(c.problem for c in checks)
    lines.append(
        f"{len(checks)} stored results: "
        + (f"{problems} stale or unreadable" if problems else "all match their protocol")
    )
    return "\n".join(lines)


def build_report(
    results_dir: os.PathLike | str, out_dir: os.PathLike | str
) -> tuple[pathlib.Path, pathlib.Path]:
    """Write the reproduction report of ``results_dir`` into ``out_dir``.

    Returns the paths of ``index.html`` and ``index.md``. The figures are copied into
    ``out_dir/figures/`` so the page opens from the folder alone, offline.
    """
    results_dir, out_dir = pathlib.Path(results_dir), pathlib.Path(out_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(f"{results_dir} is not a directory of stored results")
    manifest = read_manifest(results_dir)
    entries = load_entries(results_dir)
    checks = {c.name: c for c in check_results(results_dir)}
    sections = build_sections(entries, manifest)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = _copy_figures(entries, out_dir)
    tally = count_outcomes(sections)
    page = Page(manifest, sections, tally, checks, figures)
    html_path, md_path = out_dir / "index.html", out_dir / "index.md"
    html_path.write_text(page.html())
    md_path.write_text(page.markdown())
    return html_path, md_path


def _copy_figures(entries: list[ResultEntry], out_dir: pathlib.Path) -> dict[str, list[str]]:
    figures: dict[str, list[str]] = {}
    target_root = out_dir / "figures"
    for entry in entries:
        found = sorted(
            p for p in entry.path.rglob("*")
            if p.is_file() and p.suffix.lower() in _FIGURE_SUFFIXES
        )  # fmt: skip
        names = []
        for source in found:
            relative = source.relative_to(entry.path)
            target = target_root / entry.name / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)
            names.append(str(pathlib.PurePosixPath("figures", entry.name, *relative.parts)))
        if not names and entry.interim:
            names = _interim_figures(entry, target_root / entry.name)
        figures[entry.name] = names
    return figures


def _interim_figures(entry: ResultEntry, target: pathlib.Path) -> list[str]:
    """The experiment's figures of a partial run's finished trials, drawn into ``target``
    (none if its ``plot`` cannot draw them)."""
    import matplotlib

    matplotlib.use("Agg")
    run = entry.run
    config = dataclasses.replace(run.config, n_trials=len(run.indices))
    meta = {"experiment": run.name, "n_trials": len(run.indices), "quick": run.quick,
            "root_seed": run.root_seed, "interim": True}  # fmt: skip
    target.mkdir(parents=True, exist_ok=True)
    try:
        paths = run.module.plot(config, list(run.trials), dict(entry.summary, meta=meta), target)
    except Exception:  # an experiment's plot may need every trial; the page says none
        return []
    finally:
        import matplotlib.pyplot as plt

        plt.close("all")
    root = target.parent.parent
    return [
        str(pathlib.PurePosixPath(*pathlib.Path(p).resolve().relative_to(root.resolve()).parts))
        for p in paths or []
        if pathlib.Path(p).suffix.lower() in _FIGURE_SUFFIXES
    ]
