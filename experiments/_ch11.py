"""Shared parts of Tables 11.1 and 11.2 (§11.3), one idea per module, all importable here.

- :mod:`statrl_drake.experiments._ch11_data`: the UCI data sets and the noisy humanoid's
  transitions;
- :mod:`statrl_drake.experiments._ch11_methods`: the methods {SCE, SMI, no reduction} x
  {LSCDE, eps-KDE} and the outside references, one run on a split (the units of the error
  and how the dimension is chosen are described there);
- :mod:`statrl_drake.experiments._ch11_report`: the summary over runs, the book's values,
  the markdown and PNG tables;
- :func:`statrl_drake.experiments.stats.mark_best`: the book's bold face, a paired t-test.
"""

from __future__ import annotations

from statrl_drake.experiments._ch11_data import (
    HUMANOID_SCENARIOS,
    UCI,
    NoisyRandomWalkPolicy,
    UciSpec,
    collect_humanoid,
    humanoid_env,
    load_uci,
)
from statrl_drake.experiments._ch11_methods import (
    ALL_METHODS,
    ESTIMATORS,
    METHODS,
    OUTSIDE_METHODS,
    REDUCED_METHODS,
    REDUCERS,
    TABLE_LSCDE_OPTIONS,
    MethodSettings,
    candidate_dims,
    evaluate_split,
    fit_method,
    fit_reducer,
    make_estimator,
)
from statrl_drake.experiments._ch11_report import (
    BOOK_TABLE_11_1,
    BOOK_TABLE_11_2,
    DATASET_LABELS,
    METHOD_LABELS,
    SUMMARY_KEYS,
    markdown_tables,
    plot_tables,
    summarize_runs,
)
from statrl_drake.experiments.stats import mark_best

__all__ = [
    "ALL_METHODS",
    "BOOK_TABLE_11_1",
    "BOOK_TABLE_11_2",
    "DATASET_LABELS",
    "ESTIMATORS",
    "HUMANOID_SCENARIOS",
    "METHODS",
    "METHOD_LABELS",
    "OUTSIDE_METHODS",
    "REDUCED_METHODS",
    "REDUCERS",
    "SUMMARY_KEYS",
    "TABLE_LSCDE_OPTIONS",
    "UCI",
    "MethodSettings",
    "NoisyRandomWalkPolicy",
    "UciSpec",
    "candidate_dims",
    "collect_humanoid",
    "evaluate_split",
    "fit_method",
    "fit_reducer",
    "humanoid_env",
    "load_uci",
    "make_estimator",
    "mark_best",
    "markdown_tables",
    "plot_tables",
    "summarize_runs",
]
