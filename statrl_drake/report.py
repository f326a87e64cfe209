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
entry's ``set``, and compares its hash (:func:`statrl_drake.runner.config_hash`) with that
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
A table at the top counts the claims by how they came out (:func:`claim_outcome`). A
partial run (trials stored, not all of them) is summarised on the trials it has; its
claims are shown and counted apart as *interim*.
"""

from __future__ import annotations

import dataclasses
import html
import inspect
import json
import math
import os
import pathlib
import re
import shutil
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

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

OUTCOMES = ("reproduced", "partly", "not reproduced", "not yet run")
"""How a claim came out, in the report's order (see :func:`claim_outcome`)."""

_FIGURE_SUFFIXES = (".png", ".svg", ".jpg", ".jpeg", ".gif")

CHAPTERS = {
    1: "Introduction",
    2: "Policy iteration with value function approximation",
    3: "Basis design for value function approximation",
    4: "Sample reuse in policy iteration",
    5: "Active learning in policy iteration",
    6: "Robust policy iteration",
    7: "Direct policy search by gradient ascent",
    8: "Direct policy search by expectation-maximisation",
    9: "Policy-prior search",
    10: "Transition model estimation",
    11: "Dimensionality reduction for transition model estimation",
    12: "Beyond the book",
}
"""The book's chapters (the report's headings); 12 holds what the book does not have."""

_CHAPTER_OF = {"ch2_lspi": 2, "classic_lspi": 4, "losses": 6}


def chapter_of(experiment: str) -> int:
    """The chapter an experiment belongs to: ``fig10_9`` -> 10, ``table9_1`` -> 9,
    ``ch2_lspi`` -> 2, experiments beyond the book -> 12."""
    if experiment in _CHAPTER_OF:
        return _CHAPTER_OF[experiment]
    match = re.match(r"(?:fig|table)(\d+)_", experiment)
    return int(match.group(1)) if match else 12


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
    from statrl_drake import configs, runner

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
        name = runner.experiment_name(module)
        # the fields as stored (load_run's Config may hold 97 as 97.0: another hash),
        # completed with the defaults of the fields added since, as the runner resumes them
        raw = json.loads((entry.path / runner.CONFIG_FILE).read_text())["config"]
        stored = runner.complete_config_fields(raw, module.Config)
        wanted = runner.config_to_dict(expected)
        diffs = [
            f"{key}: stored {stored.get(key)!r}, protocol {wanted.get(key)!r}"
            for key in sorted(set(stored) | set(wanted))
            if key != "n_trials" and stored.get(key) != wanted.get(key)
        ]
        if entry.run.quick:
            diffs.insert(0, "a --quick run")
        if runner._fields_hash(name, stored) != runner.config_hash(name, expected):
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


# ---------------------------------------------------------------------------------- claims
@dataclass
class Claim:
    """One claim of a summary, a t-test or a yes/no check, as :func:`flatten_claims` reads
    it: ``outcome`` is one of :data:`OUTCOMES` (:func:`claim_outcome`); a yes/no check
    has no difference, p-value or runs; a "best of" claim lists its paired tests in
    ``comparisons``."""

    path: str
    text: str
    verdict: str
    outcome: str
    difference: float | None = None
    se: float | None = None
    p_value: float | None = None
    n_runs: Any = None
    comparisons: list = field(default_factory=list)
    statistic: str | None = None
    """A test's statistic where it has no mean difference, e.g. ``"spearman_rho 0.96"``."""


def claim_outcome(claim: Mapping | bool) -> str:
    """How one claim came out: one of :data:`OUTCOMES`.

    A one-sided test (a claim with a ``verdict``): ``"supported"`` is reproduced,
    ``"contradicted"`` not reproduced, ``"not significant"`` partly when the data lean the
    claimed way (a positive mean difference, else t statistic, else correlation; for a
    "best of" claim: the candidate has the best mean) and not reproduced otherwise,
    ``"too few runs"`` not yet run. A yes/no check is reproduced when it holds, not
    reproduced otherwise.
    """
    if isinstance(claim, bool):
        return "reproduced" if claim else "not reproduced"
    verdict = claim.get("verdict")
    if verdict == "supported":
        return "reproduced"
    if verdict == "contradicted":
        return "not reproduced"
    if verdict == "too few runs":
        return "not yet run"
    if "comparisons" in claim and "candidate" in claim:
        return "partly" if claim.get("best_mean") == claim.get("candidate") else "not reproduced"
    direction = _direction(claim)
    if direction is not None and direction > 0:
        return "partly"
    return "not reproduced"


def _direction(claim: Mapping) -> float | None:
    """The number whose sign says which way a test's data lean: the mean difference, else
    the t statistic, else a correlation (``spearman_rho``, ``rho``, ``tau``)."""
    for key in ("mean_difference", "t", "spearman_rho", "rho", "tau", "statistic"):
        if _is_number(claim.get(key)):
            return float(claim[key])
    return None


def flatten_claims(claims: Any, path: str = "") -> list[Claim]:
    """Every claim in a summary's ``claims`` value, however nested: t-test dicts (with
    ``claim`` and ``verdict``) and booleans, each with the path of keys leading to it."""
    out: list[Claim] = []
    if isinstance(claims, Mapping) and "claim" in claims and "verdict" in claims:
        comparisons = flatten_claims(claims.get("comparisons") or [], path)
        out.append(
            Claim(
                path=path,
                text=str(claims["claim"]),
                verdict=str(claims["verdict"]),
                outcome=claim_outcome(claims),
                difference=_number_or_none(claims.get("mean_difference")),
                se=_number_or_none(claims.get("se_difference")),
                p_value=_number_or_none(claims.get("p_value")),
                n_runs=claims.get("n_runs"),
                comparisons=comparisons,
                statistic=next(
                    (
                        f"{k} {_fmt(claims[k])}"
                        for k in ("spearman_rho", "rho", "tau", "t")
                        if _is_number(claims.get(k))
                    ),
                    None,
                ),  # fmt: skip
            )
        )
    elif isinstance(claims, bool):
        out.append(Claim(path, path, "holds" if claims else "does not hold", claim_outcome(claims)))
    elif isinstance(claims, Mapping):
        for key, value in claims.items():
            out += flatten_claims(value, f"{path}.{key}" if path else str(key))
    elif isinstance(claims, list):
        for i, value in enumerate(claims):
            out += flatten_claims(value, path)
            del i
    return out


def entry_claims(entry: ResultEntry) -> list[Claim]:
    """The claims of an entry's summary (none before it has one)."""
    if entry.summary is None:
        return []
    return flatten_claims(entry.summary.get("claims"))


# ----------------------------------------------------------------------------- key numbers
def key_numbers(summary: Mapping) -> list[tuple[str, float, float | None]]:
    """``(name, mean, se)`` of the summary's final numbers (what ``statrl show`` prints),
    else its scalar top-level numbers."""
    from statrl_drake import runs

    rows = runs._finals(summary)
    if rows:
        return rows
    scalars = []
    for key, value in summary.items():
        if key in ("meta", "claims", "book", "n_trials", "n_runs"):
            continue
        if _is_number(value):
            se = summary.get(f"{key}_se")
            scalars.append((key, value, se if _is_number(se) else None))
        elif isinstance(value, Mapping) and value and all(_is_number(v) for v in value.values()):
            ses = summary.get(f"{key}_se")
            for sub, v in value.items():
                se = ses.get(sub) if isinstance(ses, Mapping) else None
                scalars.append((f"{key}/{sub}", v, se if _is_number(se) else None))
    return scalars[:24]


def book_numbers(summary: Mapping) -> str | None:
    """The summary's ``book`` entry (the book's own numbers or reading), compactly."""
    book = summary.get("book")
    if book in (None, {}, []):
        return None
    if isinstance(book, str):
        return book
    text = json.dumps(book, sort_keys=True, separators=(", ", ": "))
    return text if len(text) <= 900 else text[:900] + " ..."


# ------------------------------------------------------------------------------ docstrings
def _doc_paragraphs(module: ModuleType) -> list[str | list[str] | dict]:
    """The experiment's docstring after its title (its first paragraph): paragraphs of
    plain text, a bullet list as a list of its items' texts, a table or literal block as
    ``{"pre": text}``."""
    doc = inspect.cleandoc(module.__doc__ or "")
    blocks = [b for b in re.split(r"\n\s*\n", doc) if b.strip()][1:]
    out: list[str | list[str] | dict] = []
    for block in blocks:
        lines = block.splitlines()
        if any(re.fullmatch(r"\s*=+( +=+)+\s*", line) for line in lines) or all(
            line.startswith("    ") for line in lines
        ):  # a reST table or a literal block: as it is written
            out.append({"pre": "\n".join(lines)})
        elif any(re.match(r"\s*[-*] ", line) for line in lines):
            items: list[str] = []
            lead: list[str] = []
            for line in lines:
                if re.match(r"\s*[-*] ", line):
                    items.append(re.sub(r"^\s*[-*] ", "", line).strip())
                elif items:
                    items[-1] += " " + line.strip()
                else:
                    lead.append(line.strip())
            if lead:
                out.append(" ".join(lead))
            out.append(items)
        else:
            out.append(" ".join(line.strip() for line in lines))
    return out


def _rst_inline_html(text: str) -> str:
    """Escape ``text`` and render its reST literals and roles as ``<code>``, ``*x*`` as
    emphasis."""
    pieces = []
    last = 0
    for match in re.finditer(r"``(.+?)``|:[a-z]+:`~?([^`]+)`|(?<![\w*])\*(\w[^*]*?)\*(?!\w)", text):
        pieces.append(html.escape(text[last : match.start()]))
        if match.group(3) is not None:
            pieces.append(f"<em>{html.escape(match.group(3))}</em>")
        else:
            pieces.append(f"<code>{html.escape(match.group(1) or match.group(2))}</code>")
        last = match.end()
    pieces.append(html.escape(text[last:]))
    return "".join(pieces)


def _doc_html(block: str | list[str] | dict) -> str:
    if isinstance(block, dict):
        return f"<pre>{html.escape(block['pre'])}</pre>"
    if isinstance(block, list):
        return "<ul>" + "".join(f"<li>{_rst_inline_html(i)}</li>" for i in block) + "</ul>"
    return f"<p>{_rst_inline_html(block)}</p>"


def _doc_md(block: str | list[str] | dict) -> str:
    if isinstance(block, dict):
        return "```\n" + block["pre"] + "\n```"
    if isinstance(block, list):
        return "\n".join(f"- {_rst_inline_md(i)}" for i in block)
    return _rst_inline_md(block)


_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
_LITERAL = re.compile(r"``(.+?)``")


def _rst_inline_md(text: str) -> str:
    text = _ROLE.sub(lambda m: f"`{m.group(1)}`", text)
    return _LITERAL.sub(lambda m: f"`{m.group(1)}`", text)


# -------------------------------------------------------------------------------- building
def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number_or_none(value: Any) -> float | None:
    return float(value) if _is_number(value) else None


def _fmt(value: float | None) -> str:
    if value is None:
        return ""
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
        return f"{value:.3g}"
    return f"{value:.4g}"


def _fmt_p(value: float | None) -> str:
    if value is None:
        return ""
    return "< 1e-4" if value < 1e-4 else f"{value:.3g}"


def _fmt_cpu(seconds: float | None) -> str:
    if seconds is None:
        return ""
    if seconds < 120:
        return f"{seconds:.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


def _cpu_per_run(entry: ResultEntry) -> float | None:
    cpu, n = entry.meta.get("cpu_seconds"), entry.meta.get("cpu_trials")
    if _is_number(cpu) and _is_number(n) and n > 0:
        return float(cpu) / float(n)
    return None


def _wall_per_run(entry: ResultEntry) -> float | None:
    if entry.run is None:
        return None
    from statrl_drake import runner

    try:
        records = runner.read_trials(entry.path / runner.TRIALS_FILE)
    except (OSError, runner.TrialsFileError):
        return None
    seconds = [float(r.get("seconds", 0)) for i, r in records.items() if i in entry.run.indices]
    return sum(seconds) / len(seconds) if seconds else None


def _status(entry: ResultEntry) -> str:
    if entry.run is None:
        return "unreadable"
    if entry.complete:
        if entry.planned < entry.book_trials:
            return f"complete, reduced ({entry.planned} of the book's {entry.book_trials} runs)"
        return "complete"
    return f"partial ({entry.done} of {entry.planned} runs)"


def _chapter_title(chapter: int) -> str:
    title = CHAPTERS.get(chapter, "Other experiments")
    return title if chapter > 11 else f"Chapter {chapter}: {title}"


def _anchor(name: str) -> str:
    return re.sub(r"[^a-z0-9_-]", "-", name.lower())


@dataclass
class _Section:
    """What the report says about one experiment: its stored entries, or why none."""

    experiment: str
    title: str
    module: ModuleType | None
    entries: list[ResultEntry]
    pending: str | None


def _sections(entries: list[ResultEntry], manifest: dict) -> list[_Section]:
    from statrl_drake import experiments

    by_experiment: dict[str, list[ResultEntry]] = {}
    for entry in entries:
        by_experiment.setdefault(entry.experiment, []).append(entry)
    names = list(experiments.names())
    names += [n for n in by_experiment if n not in names]
    sections = []
    for name in names:
        try:
            module = experiments.load(name)
            title = getattr(module, "REPRODUCES", name)
        except (ImportError, LookupError) as err:
            module, title = None, f"{name} (cannot be imported: {err})"
        sections.append(
            _Section(
                name, title, module, by_experiment.get(name, []), manifest["pending"].get(name)
            )  # fmt: skip
        )
    return sections


def _tally(sections: list[_Section]) -> dict:
    """Counts for the top table."""
    counts = dict.fromkeys(OUTCOMES, 0)
    interim = dict.fromkeys(OUTCOMES, 0)
    figures = {"complete": 0, "partial": 0, "not yet run": 0, "no tested claim": 0}
    for section in sections:
        complete = [e for e in section.entries if e.complete]
        if complete:
            figures["complete"] += 1
        elif section.entries:
            figures["partial"] += 1
        else:
            figures["not yet run"] += 1
        for entry in section.entries:
            target = interim if entry.interim else counts
            for claim in entry_claims(entry):
                target[claim.outcome] += 1
        if section.entries and not any(entry_claims(e) for e in section.entries):
            figures["no tested claim"] += 1
    return {"claims": counts, "interim": interim, "figures": figures}


_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: #1d2430;
       margin: 0 auto; max-width: 1100px; padding: 1.5em 2em 4em; background: #fff; }
h1 { font-size: 1.7em; margin-bottom: .2em; }
h1.chapter { font-size: 1.45em; margin-top: 2.4em; color: #22406e; }
tr.chapter th { background: #e4ebf5; color: #22406e; }
h2 { font-size: 1.25em; margin: 2.2em 0 .3em; padding-top: .8em; border-top: 2px solid #d8dde6; }
h3 { font-size: 1.02em; margin: 1.2em 0 .3em; color: #384455; }
p.lead { color: #4a5567; margin-top: 0; }
table { border-collapse: collapse; margin: .5em 0 1em; font-size: .92em; }
th, td { border: 1px solid #d3d9e2; padding: .28em .6em; text-align: left; vertical-align: top; }
th { background: #f1f4f8; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.top td, table.top th { font-size: 1.05em; padding: .4em .9em; text-align: center; }
.reproduced { background: #e3f4e5; } .partly { background: #fdf3d7; }
.not-reproduced { background: #fbe3e1; } .not-yet-run { background: #eceff3; color: #555; }
.badge { display: inline-block; padding: .05em .55em; border-radius: .8em; font-size: .82em;
         font-weight: 600; margin-left: .4em; vertical-align: middle; }
.b-complete { background: #d6efda; color: #1d5e2a; }
.b-partial { background: #fbecc0; color: #6b4e00; }
.b-pending { background: #e4e8ee; color: #475466; }
.b-stale { background: #f7d3cf; color: #8a1f14; }
.doc p, .doc ul { margin: .35em 0; } .doc { font-size: .94em; color: #2c3544; }
img.fig { max-width: 100%; border: 1px solid #e2e6ec; margin: .4em 0; }
pre { font: .82em/1.35 ui-monospace, SFMono-Regular, Menlo, monospace; background: #f6f8fa;
      padding: .5em .8em; overflow-x: auto; border-radius: 4px; }
code { font: .88em ui-monospace, SFMono-Regular, Menlo, monospace; background: #f3f5f8;
       padding: 0 .2em; border-radius: 3px; }
.meta { font-size: .88em; color: #4a5567; }
.sub td:first-child { padding-left: 1.8em; color: #4a5567; }
nav.index td a { text-decoration: none; }
details summary { cursor: pointer; color: #2a5db0; }
"""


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
    sections = _sections(entries, manifest)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = _copy_figures(entries, out_dir)
    tally = _tally(sections)
    page = _Page(manifest, sections, tally, checks, figures)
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


class _Page:
    """Renders the sections twice: HTML and Markdown, from the same rows."""

    def __init__(self, manifest, sections, tally, checks, figures) -> None:
        self.manifest, self.sections, self.tally = manifest, sections, tally
        self.checks, self.figures = checks, figures

    # ----------------------------------------------------------- shared rows
    def _top_rows(self) -> list[tuple[str, list[int]]]:
        c, i = self.tally["claims"], self.tally["interim"]
        pending_figures = f"{self.tally['figures']['not yet run']} experiments"
        rows = [("claims of complete runs", [c[o] for o in OUTCOMES])]
        if any(i.values()):
            rows.append(("claims of partial runs (interim)", [i[o] for o in OUTCOMES]))
        rows.append(("experiments not yet run (their claims)", ["", "", "", pending_figures]))
        return rows

    def _index_rows(self) -> Iterator[tuple[str, str, str, str, str, str]]:
        chapter = None
        for s in self.sections:
            if chapter_of(s.experiment) != chapter:
                chapter = chapter_of(s.experiment)
                yield "", _chapter_title(chapter), "chapter", "", "", ""
            if not s.entries:
                yield s.experiment, s.title, "not yet run", "", "", s.pending or ""
                continue
            for e in s.entries:
                claims = entry_claims(e)
                marks = _claim_marks(claims)
                runs = f"{e.done} / {e.book_trials}" if e.run else "?"
                yield e.name, s.title, _status(e), runs, marks, _fmt_cpu(_cpu_per_run(e))

    def _entry_facts(self, e: ResultEntry) -> list[tuple[str, str]]:
        facts = [("status", _status(e))]
        if e.run is not None:
            facts.append(("runs", f"{e.done} done of {e.planned} asked; the book: {e.book_trials}"))
        cpu = _cpu_per_run(e)
        wall = _wall_per_run(e)
        if cpu is not None:
            facts.append(("CPU per run", _fmt_cpu(cpu) + " (user + system, measured by the "
                          "campaign, including start-up and plotting)"))  # fmt: skip
        if wall is not None:
            facts.append(("wall per run", _fmt_cpu(wall) + " (on a shared 2-core machine)"))
        meta = (e.summary or {}).get("meta") or {}
        made = []
        if e.meta.get("commit"):
            made.append(f"commit {e.meta['commit']}")
        if meta.get("version"):
            made.append(f"statrl_drake {meta['version']}")
        if made:
            facts.append(("made by", ", ".join(made)))
        if e.meta.get("variant"):
            facts.append(("variant", e.meta["variant"]))
        if e.meta.get("see_also"):
            facts.append(("see also", e.meta["see_also"]))
        if e.meta.get("cause"):
            facts.append(("measured cause", e.meta["cause"]))
        facts.append(("command", e.command()))
        check = self.checks.get(e.name)
        if check is not None and check.status != "ok":
            facts.append((check.status, check.details))
        if e.error:
            facts.append(("cannot be read", e.error))
        if e.interim:
            facts.append(
                ("numbers", f"interim: the summary and figures of the {e.done} finished runs")
            )
        elif e.summary is None and e.run is not None:
            why = f" ({e.summary_error})" if e.summary_error else ""
            facts.append(("numbers", f"none yet: too few finished runs to summarise{why}"))
        return facts

    # ------------------------------------------------------------------ HTML
    def html(self) -> str:
        out = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            "<title>statrl_drake: which of the book's results reproduce</title>",
            f"<style>{_CSS}</style></head><body>",
            "<h1>Which of the book's results reproduce</h1>",
            '<p class="lead">Sugiyama, <em>Statistical Reinforcement Learning</em> (2015), '
            "reproduced by <code>statrl_drake</code> on Drake: every figure and table in book "
            "order, from the runs stored in <code>results/</code>. A claim is "
            "<em>reproduced</em> when its one-sided test is significant at 5% in the book's "
            "direction (or its yes/no check holds), <em>partly</em> when the difference lies in "
            "the book's direction without significance, <em>not reproduced</em> when it is "
            "significant the other way, lies the other way or the check fails.</p>",
        ]
        out.append('<table class="top"><tr><th></th>')
        out += [f'<th class="{_anchor(o)}">{o}</th>' for o in OUTCOMES]
        out.append("</tr>")
        for label, values in self._top_rows():
            out.append(f"<tr><th>{html.escape(label)}</th>")
            cells = zip(OUTCOMES, values, strict=True)
            out += [f'<td class="{_anchor(o)}">{v}</td>' for o, v in cells]
            out.append("</tr>")
        out.append("</table>")
        f = self.tally["figures"]
        out.append(
            f'<p class="meta">{len(self.sections)} experiments: {f["complete"]} with a complete '
            f"run stored, {f['partial']} partial, {f['not yet run']} not yet run; "
            f"{f['no tested claim']} of those run state no tested claim (figures of "
            "values, trajectories or images, read by eye).</p>"
        )
        out.append(self._machine_html())
        out.append('<nav class="index"><table><tr><th>result</th><th>reproduces</th>'
                   "<th>status</th><th>runs / book's</th><th>claims</th>"
                   "<th>CPU per run</th></tr>")  # fmt: skip
        for name, title, status, runs, marks, cpu in self._index_rows():
            if status == "chapter":
                out.append(f'<tr class="chapter"><th colspan="6">{html.escape(title)}</th></tr>')
                continue
            pending = status == "not yet run"
            badge = "b-pending" if pending else ("b-complete" if status.startswith("complete")
                                                 else "b-partial")  # fmt: skip
            extra = f'<br><span class="meta">{html.escape(cpu)}</span>' if pending and cpu else ""
            out.append(
                f'<tr><td><a href="#{_anchor(name)}">{html.escape(name)}</a></td>'
                f"<td>{html.escape(title)}</td>"
                f'<td><span class="badge {badge}">{html.escape(status)}</span>{extra}</td>'
                f'<td class="num">{runs}</td><td>{marks}</td>'
                f'<td class="num">{"" if pending else html.escape(cpu)}</td></tr>'
            )
        out.append("</table></nav>")
        chapter = None
        for section in self.sections:
            if chapter_of(section.experiment) != chapter:
                chapter = chapter_of(section.experiment)
                out.append(f'<h1 class="chapter">{html.escape(_chapter_title(chapter))}</h1>')
            out += self._section_html(section)
        out.append("</body></html>")
        return "\n".join(out) + "\n"

    def _machine_html(self) -> str:
        machine = self.manifest.get("machine")
        if not isinstance(machine, Mapping) or not machine:
            return ""
        items = "; ".join(f"{html.escape(str(k))}: {html.escape(str(v))}"
                          for k, v in machine.items())  # fmt: skip
        return f'<p class="meta">Made on {items}.</p>'

    def _section_html(self, s: _Section) -> list[str]:
        anchor = _anchor(s.experiment)
        out = [f'<h2 id="{anchor}">{html.escape(s.title)}</h2>']
        if s.module is not None:
            paragraphs = _doc_paragraphs(s.module)
            if paragraphs:
                out.append('<div class="doc">')
                out += [_doc_html(p) for p in paragraphs[:2]]
                if len(paragraphs) > 2:
                    failing = any(
                        c.outcome in ("not reproduced", "partly")
                        for e in s.entries
                        for c in entry_claims(e)
                    )
                    opened = " open" if failing else ""
                    out.append(f"<details{opened}><summary>protocol and findings, in full"
                               "</summary>")  # fmt: skip
                    out += [_doc_html(p) for p in paragraphs[2:]]
                    out.append("</details>")
                out.append("</div>")
        if not s.entries:
            out.append('<p><span class="badge b-pending">not yet run</span> '
                       + html.escape(s.pending or "no stored run") + "</p>")  # fmt: skip
            return out
        for e in s.entries:
            out += self._entry_html(e, len(s.entries) > 1)
        return out

    def _entry_html(self, e: ResultEntry, several: bool) -> list[str]:
        out = []
        if several or e.name != e.experiment:
            out.append(f'<h3 id="{_anchor(e.name)}">results/{html.escape(e.name)}</h3>')
        out.append("<table>")
        for key, value in self._entry_facts(e):
            cls = ' class="b-stale"' if key in ("stale", "cannot be read") else ""
            text = f"<code>{html.escape(value)}</code>" if key == "command" else html.escape(value)
            out.append(f"<tr><th{cls}>{html.escape(key)}</th><td>{text}</td></tr>")
        out.append("</table>")
        for fig in self.figures.get(e.name, []):
            out.append(f'<img class="fig" src="{html.escape(fig)}" alt="{html.escape(fig)}">')
        if e.summary is None:
            return out
        claims = entry_claims(e)
        if claims:
            out.append("<h3>claims" + (" (interim)" if e.interim else "") + "</h3>")
            out.append("<table><tr><th>claim</th><th>verdict</th><th>outcome</th>"
                       "<th>difference ± s.e.</th><th>p</th><th>runs</th></tr>")  # fmt: skip
            for claim in claims:
                out.append(_claim_row_html(claim, ""))
                out += [_claim_row_html(c, "sub") for c in claim.comparisons]
            out.append("</table>")
        numbers = key_numbers(e.summary)
        if numbers:
            out.append("<h3>key numbers (mean ± s.e. over runs)</h3><table>")
            for name, mean, se in numbers:
                value = _fmt(mean) + ("" if se is None else f" ± {_fmt(se)}")
                out.append(f'<tr><td>{html.escape(name)}</td><td class="num">{value}</td></tr>')
            out.append("</table>")
        book = book_numbers(e.summary)
        if book:
            out.append(f'<p class="meta"><b>the book\'s numbers:</b> {html.escape(book)}</p>')
        return out

    # -------------------------------------------------------------- Markdown
    def markdown(self) -> str:
        out = ["# Which of the book's results reproduce", ""]
        out.append(
            "Sugiyama, *Statistical Reinforcement Learning* (2015), reproduced by "
            "`statrl_drake` on Drake, from the runs stored in `results/`. A claim is "
            "*reproduced* when its one-sided test is significant at 5% in the book's "
            "direction (or its yes/no check holds), *partly* when the difference lies in the "
            "book's direction without significance, *not reproduced* otherwise."
        )
        out += ["", "| | " + " | ".join(OUTCOMES) + " |", "|---" * (len(OUTCOMES) + 1) + "|"]
        for label, values in self._top_rows():
            out.append(f"| {label} | " + " | ".join(str(v) for v in values) + " |")
        f = self.tally["figures"]
        out += ["", f"{len(self.sections)} experiments: {f['complete']} with a complete run "
                f"stored, {f['partial']} partial, {f['not yet run']} not yet run.", ""]  # fmt: skip
        out += ["| result | status | runs / book's | claims | CPU per run |",
                "|---|---|---|---|---|"]  # fmt: skip
        for name, title, status, runs, marks, cpu in self._index_rows():
            if status == "chapter":
                out.append(f"| **{title}** | | | | |")
                continue
            marks = re.sub(r"<[^>]+>", "", marks)
            if status == "not yet run":
                why = f": {_md_cell(cpu)}" if cpu else ""
                out.append(f"| [{name}](#{_anchor(name)}) | not yet run{why} | | | |")
            else:
                out.append(f"| [{name}](#{_anchor(name)}) | {status} | {runs} | {marks} | {cpu} |")
        chapter = None
        for s in self.sections:
            if chapter_of(s.experiment) != chapter:
                chapter = chapter_of(s.experiment)
                out += ["", f"# {_chapter_title(chapter)}"]
            out += ["", f'<a id="{_anchor(s.experiment)}"></a>', "", f"## {s.title}", ""]
            if s.module is not None:
                for p in _doc_paragraphs(s.module):
                    out += [_doc_md(p), ""]
            if not s.entries:
                out += [f"**Not yet run.** {s.pending or 'No stored run.'}", ""]
                continue
            for e in s.entries:
                if len(s.entries) > 1 or e.name != e.experiment:
                    out += [f"### results/{e.name}", ""]
                for key, value in self._entry_facts(e):
                    value = f"`{value}`" if key == "command" else value
                    out.append(f"- **{key}**: {value}")
                out.append("")
                for fig in self.figures.get(e.name, []):
                    out += [f"![{fig}]({fig})", ""]
                if e.summary is None:
                    continue
                claims = entry_claims(e)
                if claims:
                    out += ["| claim | verdict | outcome | difference ± s.e. | p | runs |",
                            "|---|---|---|---|---|---|"]  # fmt: skip
                    for claim in claims:
                        out.append(_claim_row_md(claim, ""))
                        out += [_claim_row_md(c, "↳ ") for c in claim.comparisons]
                    out.append("")
                numbers = key_numbers(e.summary)
                if numbers:
                    out += ["| key number | mean ± s.e. |", "|---|---|"]
                    for name, mean, se in numbers:
                        value = _fmt(mean) + ("" if se is None else f" ± {_fmt(se)}")
                        out.append(f"| {_md_cell(name)} | {value} |")
                    out.append("")
                book = book_numbers(e.summary)
                if book:
                    out += [f"The book's numbers: {_md_cell(book)}", ""]
        return "\n".join(out) + "\n"


def _claim_marks(claims: list[Claim]) -> str:
    if not claims:
        return ""
    counts = {o: sum(c.outcome == o for c in claims) for o in OUTCOMES}
    symbols = {"reproduced": "✓", "partly": "~", "not reproduced": "✗", "not yet run": "?"}
    return " ".join(f'<span class="{_anchor(o)}">{counts[o]}{symbols[o]}</span>'
                    for o in OUTCOMES if counts[o])  # fmt: skip


def _runs_text(n_runs: Any) -> str:
    if isinstance(n_runs, list):
        return " + ".join(str(n) for n in n_runs)
    return "" if n_runs is None else str(n_runs)


def _difference(claim: Claim) -> str:
    if claim.difference is None:
        return "" if claim.statistic is None else claim.statistic
    return _fmt(claim.difference) + ("" if claim.se is None else f" ± {_fmt(claim.se)}")


def _claim_text(claim: Claim) -> str:
    if claim.path and claim.path != claim.text:
        return f"{claim.text} [{claim.path}]"
    return claim.text


def _claim_row_html(claim: Claim, cls: str) -> str:
    return (
        f'<tr class="{cls}"><td>{html.escape(_claim_text(claim))}</td>'
        f"<td>{html.escape(claim.verdict)}</td>"
        f'<td class="{_anchor(claim.outcome)}">{claim.outcome if not cls else ""}</td>'
        f'<td class="num">{_difference(claim)}</td><td class="num">{_fmt_p(claim.p_value)}</td>'
        f'<td class="num">{_runs_text(claim.n_runs)}</td></tr>'
    )


def _claim_row_md(claim: Claim, prefix: str) -> str:
    outcome = "" if prefix else claim.outcome
    return (
        f"| {prefix}{_md_cell(_claim_text(claim))} | {claim.verdict} | {outcome} | "
        f"{_difference(claim)} | {_fmt_p(claim.p_value)} | {_runs_text(claim.n_runs)} |"
    )


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")
