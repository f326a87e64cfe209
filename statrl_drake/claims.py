"""What a summary claims and how each claim came out: its t-tests and yes/no checks, read.

An experiment's ``summary.json`` holds, under ``"claims"``, the book's claims it tests: a
one-sided t-test as a dict (``claim``, ``verdict``, ``mean_difference``, ``se_difference``,
``p_value``, ``n_runs``; a "best of" claim lists its paired tests in ``comparisons``) or a
yes/no check as a boolean, nested under any keys. :func:`flatten_claims` reads them into
:class:`Claim` rows, :func:`claim_outcome` says how each came out (one of
:data:`OUTCOMES`), and :func:`key_numbers` / :func:`book_numbers` pick the numbers a reader
compares with the book's. The reproduction report (:mod:`statrl_drake.report`) is built on
them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "OUTCOMES",
    "Claim",
    "book_numbers",
    "claim_outcome",
    "entry_claims",
    "final_numbers",
    "flatten_claims",
    "key_numbers",
]

OUTCOMES = ("reproduced", "partly", "not reproduced", "not yet run")
"""How a claim came out, in the report's order (see :func:`claim_outcome`)."""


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
        if is_number(claim.get(key)):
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
                        f"{k} {format_number(claims[k])}"
                        for k in ("spearman_rho", "rho", "tau", "t")
                        if is_number(claims.get(k))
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


def entry_claims(entry: Any) -> list[Claim]:
    """The claims of an entry's summary (a :class:`statrl_drake.report.ResultEntry`; none
    before it has one)."""
    if entry.summary is None:
        return []
    return flatten_claims(entry.summary.get("claims"))


# ----------------------------------------------------------------------------- key numbers
def key_numbers(summary: Mapping) -> list[tuple[str, float, float | None]]:
    """``(name, mean, se)`` of the summary's final numbers (what ``statrl show`` prints),
    else its scalar top-level numbers."""
    rows = final_numbers(summary)
    if rows:
        return rows
    scalars = []
    for key, value in summary.items():
        if key in ("meta", "claims", "book", "n_trials", "n_runs"):
            continue
        if is_number(value):
            se = summary.get(f"{key}_se")
            scalars.append((key, value, se if is_number(se) else None))
        elif isinstance(value, Mapping) and value and all(is_number(v) for v in value.values()):
            ses = summary.get(f"{key}_se")
            for sub, v in value.items():
                se = ses.get(sub) if isinstance(ses, Mapping) else None
                scalars.append((f"{key}/{sub}", v, se if is_number(se) else None))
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


# --------------------------------------------------------------------------------- numbers
def is_number(value: Any) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number_or_none(value: Any) -> float | None:
    return float(value) if is_number(value) else None


def format_number(value: float | None) -> str:
    """Four significant digits (three in scientific notation for very small or large
    values); ``""`` for None."""
    if value is None:
        return ""
    if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
        return f"{value:.3g}"
    return f"{value:.4g}"


def final_numbers(summary: Mapping) -> list[tuple[str, float, float | None]]:
    """The final numbers of a summary, what ``statrl show`` prints: ``(method, mean, se)``
    from ``final_mean``/``final_se`` maps, per-method entries holding ``final_mean``, a
    ``final`` map of numbers, else the last points of curves with their standard errors."""
    means, ses = summary.get("final_mean"), summary.get("final_se")
    if isinstance(means, Mapping):
        ses = ses if isinstance(ses, Mapping) else {}
        return [(k, v, _number_or_none(ses.get(k))) for k, v in means.items() if is_number(v)]
    rows = [
        (key, value["final_mean"], _number_or_none(value.get("final_se")))
        for key, value in summary.items()
        if isinstance(value, Mapping) and is_number(value.get("final_mean"))
    ]
    final = summary.get("final")
    if not rows and isinstance(final, Mapping):
        rows = [(k, v, None) for k, v in final.items() if is_number(v)]
    if not rows:
        rows = _curve_ends(summary)
    return rows


def _curve_ends(summary: Mapping) -> list[tuple[str, float, float | None]]:
    """The last points of curves stored as ``KEY`` -> (group ->) method -> list, with their
    standard errors in ``KEY_se`` of the same shape (``returns`` / ``returns_se``)."""
    rows: list[tuple[str, float, float | None]] = []

    def walk(values: Any, ses: Any, name: str) -> None:
        if isinstance(values, Mapping):
            for key, value in values.items():
                se = ses.get(key) if isinstance(ses, Mapping) else None
                walk(value, se, f"{name}/{key}" if name else str(key))
        elif isinstance(values, list) and values and is_number(values[-1]):
            se = ses[-1] if isinstance(ses, list) and ses and is_number(ses[-1]) else None
            rows.append((name, values[-1], se))

    for key, value in summary.items():
        if isinstance(value, Mapping) and isinstance(summary.get(f"{key}_se"), Mapping):
            walk(value, summary[f"{key}_se"], "")
    return rows
