"""Learning curves over trials: mean and standard error per method, and their figure.

Shared by the experiments whose trials each give one test-return curve per method (the
CB-i reaching figures 9.6/9.9 and the chain-walk figures 10.4/10.5).
"""

from __future__ import annotations

import pathlib

import numpy as np
from statrl_drake.experiments.stats import errorbar, mean_se, pyplot, save_figure


def summarize_curves(methods, curves_by_method: dict, iterations) -> dict:
    """``curves_by_method[m]`` is ``(n_trials, n_points)``; returns the summary.json entries
    (mean and standard error: :func:`statrl_drake.experiments.stats.mean_se`)."""
    out: dict = {
        "iterations": list(iterations),
        "methods": list(methods),
        "curve_mean": {},
        "curve_se": {},
        "final_mean": {},
        "final_se": {},
    }
    for method in methods:
        mean, se = mean_se(curves_by_method[method])
        out["curve_mean"][method] = mean.tolist()
        out["curve_se"][method] = se.tolist()
        out["final_mean"][method] = float(mean[-1])
        out["final_se"][method] = float(se[-1])
    return out


def plot_curves(
    summary: dict,
    labels: dict,
    title: str,
    xlabel: str,
    ylabel: str,
    path: pathlib.Path,
    dotted: tuple[str, ...] = (),
    figsize=(6.4, 4.2),
) -> list:
    """Mean and standard-error curves of every method in ``summary``; writes ``path``."""
    fig, ax = pyplot().subplots(figsize=figsize)
    x = np.array(summary["iterations"])
    for method in summary["methods"]:
        errorbar(
            ax,
            x,
            summary["curve_mean"][method],
            summary["curve_se"][method],
            fmt=":" if method in dotted else "-",
            label=labels[method],
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return [save_figure(fig, path)]
