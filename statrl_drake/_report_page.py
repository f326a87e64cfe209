"""The reproduction report's page, rendered twice from the same rows: HTML and Markdown.

:func:`statrl_drake.report.build_report` reads the stored results and hands them here:
:func:`build_sections` groups the entries by experiment in book order, :func:`count_outcomes`
counts the claims for the table at the top, and :class:`Page` writes ``index.html`` (static,
no scripts) and ``index.md`` from them, each experiment's docstring rendered from its reST.
"""

from __future__ import annotations

import html
import inspect
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from statrl_drake.claims import (
    OUTCOMES,
    Claim,
    book_numbers,
    entry_claims,
    is_number,
    key_numbers,
)
from statrl_drake.claims import format_number as _fmt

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


def _cpu_per_run(entry: Any) -> float | None:
    cpu, n = entry.meta.get("cpu_seconds"), entry.meta.get("cpu_trials")
    if is_number(cpu) and is_number(n) and n > 0:
        return float(cpu) / float(n)
    return None


def _wall_per_run(entry: Any) -> float | None:
    if entry.run is None:
        return None
    from statrl_drake.records import TRIALS_FILE, TrialsFileError, read_trials

    try:
        records = read_trials(entry.path / TRIALS_FILE)
    except (OSError, TrialsFileError):
        return None
    seconds = [float(r.get("seconds", 0)) for i, r in records.items() if i in entry.run.indices]
    return sum(seconds) / len(seconds) if seconds else None


def _status(entry: Any) -> str:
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


REPRODUCIBILITY = (
    "A stored trial repeats bit for bit on the same CPU kernels (OpenBLAS picks them by CPU) "
    "and package versions. Elsewhere the numbers that pass through BLAS differ in their last "
    "bits and learning amplifies them (the README's main job ends at +0.75 here, at -0.10 "
    "with OPENBLAS_CORETYPE=Sandybridge and at +0.35 with Prescott, from the same fitted "
    "model): compare a run of your "
    "own in distribution, by the means over runs and their standard errors."
)
"""What the page says about repeating its numbers on another machine."""


@dataclass
class Section:
    """What the report says about one experiment: its stored entries, or why none."""

    experiment: str
    title: str
    module: ModuleType | None
    entries: list[Any]
    pending: str | None


def build_sections(entries: list[Any], manifest: dict) -> list[Section]:
    from statrl_drake import experiments

    by_experiment: dict[str, list[Any]] = {}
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
            Section(
                name, title, module, by_experiment.get(name, []), manifest["pending"].get(name)
            )  # fmt: skip
        )
    return sections


def count_outcomes(sections: list[Section]) -> dict:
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


class Page:
    """Renders the sections twice: HTML and Markdown, from the same rows."""

    def __init__(self, manifest, sections, tally, checks, figures) -> None:
        self.manifest, self.sections, self.tally = manifest, sections, tally
        self.checks, self.figures = checks, figures
        self.stored = {e.name for s in sections for e in s.entries}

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

    def _entry_facts(self, e: Any) -> list[tuple[str, str]]:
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
        facts += self._variant_facts(e.experiment, e.overrides)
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

    def _variant_facts(self, experiment: str, overrides: Mapping) -> list[tuple[str, str]]:
        """Which setting an entry ran, and where the other is: the book's printed setting
        names its documented variants, a variant names the book's setting."""
        from statrl_drake.experiments import variants

        documented = variants.variants_of(experiment)
        if not documented:
            return []
        ran = variants.matching_variant(experiment, overrides)
        if ran is None:
            return [
                ("documented variant", f"{v.what}: {v.command()} --out results/{v.entry}"
                 f" ({self._where(v.entry)})")
                for v in documented
            ]  # fmt: skip
        return [
            ("the book's setting", f"{ran.book}: statrl run {experiment} --out "
             f"results/{experiment} ({self._where(experiment)})")
        ]  # fmt: skip

    def _where(self, name: str) -> str:
        return f"stored: results/{name}" if name in self.stored else "not stored yet"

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

    def _machine_text(self) -> str:
        machine = self.manifest.get("machine")
        if not isinstance(machine, Mapping) or not machine:
            return REPRODUCIBILITY
        items = "; ".join(f"{k}: {v}" for k, v in machine.items())
        return f"Made on {items}. {REPRODUCIBILITY}"

    def _machine_html(self) -> str:
        return f'<p class="meta">{html.escape(self._machine_text())}</p>'

    def _section_html(self, s: Section) -> list[str]:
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
            for key, value in self._variant_facts(s.experiment, {}):
                out.append(f"<p>{html.escape(key)}: {html.escape(value)}</p>")
            return out
        for e in s.entries:
            out += self._entry_html(e, len(s.entries) > 1)
        return out

    def _entry_html(self, e: Any, several: bool) -> list[str]:
        out = []
        if several or e.name != e.experiment:
            # the book's setting shares its name with the section, whose heading has the id
            anchor = f' id="{_anchor(e.name)}"' if e.name != e.experiment else ""
            out.append(f"<h3{anchor}>results/{html.escape(e.name)}</h3>")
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
        claim_rows = _claim_rows(entry_claims(e), _claim_row_html, "sub")
        if claim_rows:
            out.append("<h3>claims" + (" (interim)" if e.interim else "") + "</h3>")
            out.append("<table><tr><th>claim</th><th>verdict</th><th>outcome</th>"
                       "<th>difference ± s.e.</th><th>p</th><th>runs</th></tr>")  # fmt: skip
            out += [*claim_rows, "</table>"]
        numbers = [
            f'<tr><td>{html.escape(name)}</td><td class="num">{_mean_se(mean, se)}</td></tr>'
            for name, mean, se in key_numbers(e.summary)
        ]
        if numbers:
            out += ["<h3>key numbers (mean ± s.e. over runs)</h3><table>", *numbers, "</table>"]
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
        out += [self._machine_text(), ""]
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
                for key, value in self._variant_facts(s.experiment, {}):
                    out += [f"- **{key}**: {value}", ""]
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
                claim_rows = _claim_rows(entry_claims(e), _claim_row_md, "↳ ")
                if claim_rows:
                    out += ["| claim | verdict | outcome | difference ± s.e. | p | runs |",
                            "|---|---|---|---|---|---|", *claim_rows, ""]  # fmt: skip
                numbers = [
                    f"| {_md_cell(name)} | {_mean_se(mean, se)} |"
                    for name, mean, se in key_numbers(e.summary)
                ]
                if numbers:
                    out += ["| key number | mean ± s.e. |", "|---|---|", *numbers, ""]
                book = book_numbers(e.summary)
                if book:
                    out += [f"The book's numbers: {_md_cell(book)}", ""]
        return "\n".join(out) + "\n"


def _claim_rows(claims: list[Claim], row: Callable[[Claim, str], str], sub: str) -> list[str]:
    """``row(claim, "")`` of each claim, each followed by ``row(c, sub)`` of its paired
    comparisons."""
    out = []
    for claim in claims:
        out.append(row(claim, ""))
        out += [row(c, sub) for c in claim.comparisons]
    return out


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
    return _mean_se(claim.difference, claim.se)


def _mean_se(mean: float, se: float | None) -> str:
    return _fmt(mean) + ("" if se is None else f" ± {_fmt(se)}")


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
