"""The documented variants of the book's experiments: the settings that reproduce a figure
where the book's printed protocol does not learn here.

Some of the book's printed settings do not learn on our tasks (the reasons are measured in
each experiment's docstring): the Gibbs temperature of chapter 4 grows every round, the
5-degree random targets of fig10_9 never show the models where the policies go, the
17-degree turns of fig3_13's Khepera make rocking as good as turning away, and fig8_5's
initial policy throws the ball off the tray. For each, one documented change of the
``Config`` reproduces the figure. Both are run: ``statrl run NAME`` runs the book's printed
setting, ``statrl run NAME --set ...`` the variant, and both are stored in ``results/``
under the names below. After a run, :func:`closing_lines` says which of the two ran and
names the other.

Every variant's ``set`` holds its overrides as they are written on the command line (text);
:func:`matching_variant` compares them with a run's overrides, numbers by value.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["VARIANTS", "Variant", "closing_lines", "matching_variant", "variants_of"]


@dataclass(frozen=True)
class Variant:
    """One documented variant of an experiment."""

    experiment: str
    """The registered experiment it changes (``statrl list``)."""
    entry: str
    """Its directory under ``results/`` (the book's setting is stored under ``experiment``)."""
    set: Mapping[str, str]
    """The ``--set`` overrides, as text, as on the command line."""
    what: str
    """What it changes and why, in one sentence."""
    book: str = ""
    """What the book's printed setting gives here, in one sentence (empty: it also learns)."""
    extra: Mapping[str, str] = field(default_factory=dict)
    """Further overrides that come with the variant but are not what defines it (e.g. fewer
    methods, to save time); a run without them is still this variant."""

    def command(self) -> str:
        """The ``statrl run`` line that makes this variant."""
        parts = [f"statrl run {self.experiment}"]
        parts += [f"--set {key}={value}" for key, value in {**self.set, **self.extra}.items()]
        return " ".join(parts)


_INVERSE = {"temperature": "inverse"}
_BOOK_TEMPERATURE = (
    "the book's Gibbs temperature grows every round, so the policies grow more random and "
    "no learner improves"
)
_INVERSE_WHAT = (
    "the inverse temperature (tau = 1/(2L) on the chain walk, 1/L on the Drake tasks): the "
    "policies grow greedier every round, and the learners learn"
)

VARIANTS: tuple[Variant, ...] = (
    Variant("fig4_4", "fig4_4_inverse", _INVERSE, _INVERSE_WHAT, _BOOK_TEMPERATURE),
    Variant("fig4_5", "fig4_5_inverse", _INVERSE, _INVERSE_WHAT, _BOOK_TEMPERATURE),
    Variant("fig4_7", "fig4_7_inverse", _INVERSE, _INVERSE_WHAT, _BOOK_TEMPERATURE),
    Variant("fig4_11", "fig4_11_inverse", _INVERSE, _INVERSE_WHAT, _BOOK_TEMPERATURE),
    Variant(
        "fig10_9",
        "fig10_9_window60",
        {"target_window": "60"},
        "random targets within 60 degrees of the current angle, so the budget covers where "
        "the learned policies go",
        "5-degree random targets never show the models where the policies go, so M-PGPE "
        "trusts an optimistic model and the real return falls",
    ),
    Variant(
        "fig3_13",
        "fig3_13_fastturn",
        {"train_scenario": "khepera_train_fastturn", "test_scenario": "khepera_test_fastturn"},
        "41.5-degree turns instead of 17: turning away from a wall pays, and GGK's lead over "
        "OGK holds",
        "with 17-degree turns both learners mostly rock in front of obstacles, so GGK and OGK "
        "end level",
        extra={"n_kernels": "20,60,100"},
    ),
    Variant(
        "fig8_5",
        "fig8_5_scaled",
        {"mean_scale": "0.1", "sigma": "0.01"},
        "the book's initial policy shrunk tenfold: the ball stays on the tray and the "
        "sample-reuse methods can be told apart",
        "the book's initial policy throws the ball off the tray within a second, and ten "
        "updates barely change that",
        extra={"methods": "niw,piw,rrr"},
    ),
)
"""Every documented variant, in book order."""


def variants_of(experiment: str) -> tuple[Variant, ...]:
    """The documented variants of ``experiment`` (empty if it has none)."""
    return tuple(v for v in VARIANTS if v.experiment == experiment)


def _text(value: object) -> str:
    if isinstance(value, (list, tuple)):
        return ",".join(_text(v) for v in value)
    text = str(value).strip().strip("[]()").replace(" ", "")
    return text.replace('"', "").replace("'", "")


def matching_variant(experiment: str, overrides: Mapping[str, object]) -> Variant | None:
    """The documented variant whose defining overrides ``overrides`` contains, if any.

    Values are compared as text with blanks removed, numbers by value (``"60"`` matches
    ``60.0``), lists item by item (``"20,60,100"`` matches ``(20, 60, 100)``). Further
    overrides (fewer trials, other methods) do not change which variant ran.
    """
    given = {key: _normalise(value) for key, value in overrides.items()}
    for variant in variants_of(experiment):
        if all(given.get(k) == _normalise(v) for k, v in variant.set.items()):
            return variant
    return None


def _normalise(value: object) -> str:
    text = _text(value)
    try:
        return repr(float(text))
    except ValueError:
        return text


def closing_lines(experiment: str, overrides: Mapping[str, object], width: int = 92) -> list[str]:
    """What ``statrl run`` prints after a run of ``experiment`` with ``overrides``.

    Empty for an experiment without documented variants. Otherwise a few lines (wrapped at
    ``width``) that say which setting ran, the book's printed one or a documented variant,
    and give the command of the other and where its stored run is.
    """
    variants = variants_of(experiment)
    if not variants:
        return []
    ran = matching_variant(experiment, overrides)
    if ran is None:
        lines = []
        for v in variants:
            text = (
                f"{experiment} ran the book's printed setting: here {v.book}."
                if v.book
                else (f"{experiment} ran the book's printed setting.")
            )
            text += f" The documented variant that reproduces the figure: {v.what}."
            lines += textwrap.wrap(text, width, subsequent_indent="  ")
            lines.append(f"    {v.command()}    (stored: results/{v.entry})")
        return lines
    text = (
        f"{experiment} ran the documented variant {ran.entry}, not the book's printed setting: "
        f"{ran.what}. The book's setting:"
    )
    return [
        *textwrap.wrap(text, width, subsequent_indent="  "),
        f"    statrl run {experiment}    (stored: results/{experiment})",
    ]
