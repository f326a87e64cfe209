"""The summary and the tables of Tables 11.1 and 11.2 (§11.3), beside the book's values.

:func:`summarize_runs` turns the runs of
:func:`statrl_drake.experiments._ch11_methods.evaluate_split` into means, standard errors,
failures and the marks of :func:`statrl_drake.experiments.stats.mark_best`, with the
book's printed values (:data:`BOOK_TABLE_11_1`, :data:`BOOK_TABLE_11_2`) and its claims
checked on ours; :func:`markdown_tables` and :func:`plot_tables` render them.
"""

from __future__ import annotations

import pathlib
from collections.abc import Sequence

import numpy as np
from statrl_drake.experiments._ch11_methods import ALL_METHODS, REDUCED_METHODS
from statrl_drake.experiments.stats import mark_best, mean_se

METHOD_LABELS = {
    "sce_lscde": "SCE / LSCDE",
    "sce_kde": "SCE / eps-KDE",
    "smi_lscde": "SMI / LSCDE",
    "smi_kde": "SMI / eps-KDE",
    "none_lscde": "none / LSCDE",
    "none_kde": "none / eps-KDE",
    "sir_lscde": "SIR / LSCDE",
    "none_smkde": "none / statsmodels KDE",
    "none_lscdepi": "none / LSCDE per-input",
}

# -------------------------------------------------------------------------- book numbers
BOOK_TABLE_11_1 = {
    # data set: ((d_x, d_y), n, scale, {method: (mean, standard error)}), book Table 11.1.
    # The book prints Housing's (d_x, d_y) as (3, 1); Table 11.2 and the data have 13 inputs.
    "housing": ((13, 1), 100, 1, {
        "sce_lscde": (-1.73, 0.09), "sce_kde": (-1.57, 0.11), "smi_lscde": (-1.91, 0.05),
        "smi_kde": (-1.62, 0.08), "none_lscde": (-1.41, 0.05), "none_kde": (-1.13, 0.01)}),
    "auto_mpg": ((7, 1), 100, 1, {
        "sce_lscde": (-1.80, 0.04), "sce_kde": (-1.74, 0.06), "smi_lscde": (-1.85, 0.04),
        "smi_kde": (-1.77, 0.05), "none_lscde": (-1.75, 0.04), "none_kde": (-1.46, 0.04)}),
    "concrete": ((8, 1), 300, 1, {
        "sce_lscde": (-1.36, 0.03), "sce_kde": (-1.20, 0.06), "smi_lscde": (-1.30, 0.03),
        "smi_kde": (-1.18, 0.04), "none_lscde": (-1.11, 0.02), "none_kde": (-0.80, 0.03)}),
    "joints2": ((6, 4), 100, 1, {
        "sce_lscde": (-10.49, 0.86), "sce_kde": (-7.50, 0.54), "smi_lscde": (-8.00, 0.84),
        "smi_kde": (-7.44, 0.60), "none_lscde": (-3.95, 0.13), "none_kde": (-3.65, 0.14)}),
    "joints4": ((12, 8), 200, 10, {
        "sce_lscde": (-2.81, 0.21), "sce_kde": (-1.73, 0.14), "smi_lscde": (-2.06, 0.25),
        "smi_kde": (-1.38, 0.16), "none_lscde": (-0.83, 0.03), "none_kde": (-0.75, 0.01)}),
    "joints9": ((27, 18), 500, 100, {
        "sce_lscde": (-8.37, 0.83), "sce_kde": (-2.44, 0.17), "smi_lscde": (-9.74, 0.63),
        "smi_kde": (-2.37, 0.51), "none_lscde": (-1.60, 0.36), "none_kde": (-0.89, 0.02)}),
}  # fmt: skip
"""Book Table 11.1: printed value = error / scale (the "Scale" column), standard errors."""

BOOK_TABLE_11_2 = {
    # data set: {method: (mean, standard error)} of the chosen dimension, book Table 11.2.
    "housing": {"sce_lscde": (3.9, 0.74), "sce_kde": (2.0, 0.79),
                "smi_lscde": (2.0, 0.39), "smi_kde": (1.3, 0.15)},
    "auto_mpg": {"sce_lscde": (3.2, 0.66), "sce_kde": (1.3, 0.15),
                 "smi_lscde": (2.1, 0.67), "smi_kde": (1.1, 0.10)},
    "concrete": {"sce_lscde": (1.0, 0.00), "sce_kde": (1.0, 0.00),
                 "smi_lscde": (1.2, 0.13), "smi_kde": (1.0, 0.00)},
    "joints2": {"sce_lscde": (2.9, 0.31), "sce_kde": (2.7, 0.21),
                "smi_lscde": (2.5, 0.31), "smi_kde": (2.0, 0.00)},
    "joints4": {"sce_lscde": (5.2, 0.68), "sce_kde": (6.2, 0.63),
                "smi_lscde": (5.4, 0.67), "smi_kde": (4.6, 0.43)},
    "joints9": {"sce_lscde": (13.8, 1.28), "sce_kde": (15.3, 0.94),
                "smi_lscde": (11.4, 0.75), "smi_kde": (13.2, 1.02)},
}  # fmt: skip

DATASET_LABELS = {
    "housing": "Housing",
    "auto_mpg": "Auto MPG",
    "concrete": "Concrete",
    "joints2": "2 Joints",
    "joints4": "4 Joints",
    "joints9": "9 Joints",
}


# -------------------------------------------------------------------- summary, table
SUMMARY_KEYS = (
    "error", "error_unit_range", "loglik", "loglik_unit_range", "dim", "seconds", "cpu_seconds"
)
"""The per-cell quantities summarised over runs (``loglik*``: held-out mean log-density)."""


def _stats(values) -> dict:
    """Mean, standard error (0 for one run) and median over runs."""
    mean, se = mean_se(values)
    return {"mean": mean, "se": se, "median": float(np.median(values)), "n": len(values)}


def _succeeded(cell) -> bool:
    return cell is not None and "failed" not in cell


def summarize_runs(datasets: Sequence[str], trials: list[dict]) -> dict:
    """Per data set and method: mean/se of the errors, log-likelihoods and dimensions over
    the runs where the method succeeded, the failures, the marks, the book's values.

    A quantity absent from every successful run of a method (e.g. ``loglik`` in runs
    stored before it was recorded) is absent from the summary; ``failures[ds][method]``
    gives ``{"n": count, "messages": {message: count}}`` for methods that failed.
    """
    present = {m for t in trials for ds in datasets for m in t[ds] if m in ALL_METHODS}
    out: dict = {
        "datasets": list(datasets),
        "methods": [m for m in ALL_METHODS if m in present],
        "n_runs": len(trials),
    }
    for key in SUMMARY_KEYS:
        out[key] = {}
    for key in ("failures", "best_or_comparable", "best_or_comparable_unit_range"):
        out[key] = {}
    out["book"] = {}
    out["book_dim"] = {}
    out["book_scale"] = {}
    for ds in datasets:
        runs = [t[ds] for t in trials]
        methods = [m for m in ALL_METHODS if any(m in r for r in runs)]
        for key in SUMMARY_KEYS:
            out[key][ds] = {}
        out["failures"][ds] = {}
        for m in methods:
            ok = [r[m] for r in runs if _succeeded(r.get(m))]
            for key in SUMMARY_KEYS:
                values = [c[key] for c in ok if key in c]
                if values:
                    out[key][ds][m] = _stats(values)
            failed = [r[m]["failed"] for r in runs if m in r and not _succeeded(r[m])]
            if failed:
                messages = {f: failed.count(f) for f in dict.fromkeys(failed)}
                out["failures"][ds][m] = {"n": len(failed), "messages": messages}
        for key, mark in (("error", "best_or_comparable"),
                          ("error_unit_range", "best_or_comparable_unit_range")):  # fmt: skip
            out[mark][ds] = mark_best(
                {m: [r[m][key] if _succeeded(r.get(m)) else np.nan for r in runs] for m in methods}
            )
        book = BOOK_TABLE_11_1.get(ds)
        if book is not None:
            (dxy, n, scale, cells) = book
            out["book"][ds] = {
                m: {"mean": v[0] * scale, "se": v[1] * scale} for m, v in cells.items()
            }
            out["book_scale"][ds] = scale
            out["book"][ds]["_d_xy"] = list(dxy)
            out["book"][ds]["_n"] = n
            out["book_dim"][ds] = {
                m: {"mean": v[0], "se": v[1]} for m, v in BOOK_TABLE_11_2[ds].items()
            }
    out["claims"] = _claims(out, datasets)
    return out


def _claims(summary: dict, datasets) -> dict:
    """The book's readings of Tables 11.1 / 11.2, checked on our numbers."""
    out = {}
    for ds in datasets:
        err = summary["error"][ds]
        marks = summary["best_or_comparable"][ds]
        row = {}
        if "sce_lscde" in err:
            row["sce_lscde_best_or_comparable"] = bool(marks.get("sce_lscde", False))
        for est in ("lscde", "kde"):
            none, sce = f"none_{est}", f"sce_{est}"
            if none in err and sce in err:
                row[f"sce_beats_no_reduction_{est}"] = bool(err[sce]["mean"] < err[none]["mean"])
        dims = summary["dim"][ds]
        d_x = {m: v for m, v in dims.items() if m.startswith("none")}
        if d_x:
            full = next(iter(d_x.values()))["mean"]
            row["reduced_dims_below_d_x"] = bool(
                all(dims[m]["mean"] < full for m in REDUCED_METHODS if m in dims)
            )
        out[ds] = row
    return out


def _fmt(mean: float, se: float, scale: float) -> str:
    return f"{mean / scale:.2f}({se / scale:.2f})"


def _fmt_sig(mean: float, se: float) -> str:
    """Three significant digits: standardised errors of 8- or 18-D outputs are tiny."""
    return f"{mean:.3g}({se:.2g})"


def _cell(summary: dict, ds: str, m: str, unit_range: bool, scale: float = 1.0) -> str:
    """``error(se) / loglik(se)`` of one cell, ``[k failed]`` appended; ``-`` if nothing.

    The error is divided by the book's ``scale``; the log-likelihood is not scaled.
    """
    err_key, ll_key = (
        ("error_unit_range", "loglik_unit_range") if unit_range else ("error", "loglik")
    )
    v, ll = summary[err_key][ds].get(m), summary.get(ll_key, {}).get(ds, {}).get(m)
    if v is None:
        text = "-"
    elif unit_range:
        text = _fmt(v["mean"], v["se"], scale)
    else:
        text = _fmt_sig(v["mean"], v["se"])
    if ll is not None:
        text += f" / {ll['mean']:.2f}({ll['se']:.2f})"
    failed = summary.get("failures", {}).get(ds, {}).get(m)
    if failed:
        text += f" [{failed['n']} failed]"
    return text


def markdown_tables(summary: dict, row_info: dict[str, tuple[tuple[int, int], int]]) -> str:
    """Tables 11.1 and 11.2 as markdown: ours (both units) and the book's, bold = marked.

    ``row_info[ds] = ((d_x, d_y), n)``.
    """
    methods = summary["methods"]
    head = "| Dataset | (d_x, d_y) | n | " + " | ".join(METHOD_LABELS[m] for m in methods)
    lines = [
        f"Runs: {summary['n_runs']}. Each cell: mean (standard error) of the held-out CDE"
        " error (the book's criterion, smaller is better) / of the held-out mean"
        " log-likelihood log p-hat(y|x) (larger is better, not scaled), over the runs where"
        " the method succeeded ([k failed]: runs where it raised; see Failures below);"
        " **bold**: the best mean error and the methods the paired t-test at 5% cannot"
        " tell from it.",
        "",
        "### Table 11.1, ours, y in unit-range units (our reading of the book's units)",
        "",
        head + " | Scale |",
        "|" + "---|" * (len(methods) + 4),
    ]
    for ds in summary["datasets"]:
        scale = summary["book_scale"].get(ds, 1)
        cells = []
        for m in methods:
            text = _cell(summary, ds, m, unit_range=True, scale=scale)
            if summary["best_or_comparable_unit_range"][ds].get(m):
                text = f"**{text}**"
            cells.append(text)
        dxy, n = row_info[ds]
        lines.append(
            f"| {DATASET_LABELS.get(ds, ds)} | {tuple(dxy)} | {n} | "
            + " | ".join(cells)
            + f" | x{scale} |"
        )
    lines += [
        "",
        "Medians over runs of the same errors (one bad run can dominate a mean):",
        "",
        "| Dataset | " + " | ".join(METHOD_LABELS[m] for m in methods) + " | Scale |",
        "|" + "---|" * (len(methods) + 2),
    ]
    for ds in summary["datasets"]:
        scale = summary["book_scale"].get(ds, 1)
        cells = []
        for m in methods:
            v = summary["error_unit_range"][ds].get(m)
            cells.append("-" if v is None else f"{v['median'] / scale:.2f}")
        lines.append(f"| {DATASET_LABELS.get(ds, ds)} | " + " | ".join(cells) + f" | x{scale} |")
    lines += [
        "",
        "### Table 11.1, book (its printed values; its bold face is lost in our copy of the text)",
        "",
        head + " | Scale |",
        "|" + "---|" * (len(methods) + 4),
    ]
    for ds in summary["datasets"]:
        book = summary["book"].get(ds)
        if book is None:
            continue
        scale = summary["book_scale"][ds]
        cells = [_fmt(book[m]["mean"], book[m]["se"], scale) if m in book else "-" for m in methods]
        lines.append(
            f"| {DATASET_LABELS.get(ds, ds)} | {tuple(book['_d_xy'])} | {book['_n']} | "
            + " | ".join(cells)
            + f" | x{scale} |"
        )
    lines += [
        "",
        "### Table 11.1, ours, y standardised with the training split's mean and deviation",
        "",
        head + " |",
        "|" + "---|" * (len(methods) + 3),
    ]
    for ds in summary["datasets"]:
        cells = []
        for m in methods:
            text = _cell(summary, ds, m, unit_range=False)
            if summary["best_or_comparable"][ds].get(m):
                text = f"**{text}**"
            cells.append(text)
        dxy, n = row_info[ds]
        lines.append(
            f"| {DATASET_LABELS.get(ds, ds)} | {tuple(dxy)} | {n} | " + " | ".join(cells) + " |"
        )
    reduced = [m for m in methods if not m.startswith("none")]
    lines += [
        "",
        "### Table 11.2: chosen dimension of z, ours [book]",
        "",
        "| Dataset | (d_x, d_y) | " + " | ".join(METHOD_LABELS[m] for m in reduced) + " |",
        "|" + "---|" * (len(reduced) + 2),
    ]
    for ds in summary["datasets"]:
        cells = []
        for m in reduced:
            v = summary["dim"][ds].get(m)
            b = summary["book_dim"].get(ds, {}).get(m)
            text = "-" if v is None else f"{v['mean']:.1f}({v['se']:.2f})"
            if b is not None:
                text += f" [{b['mean']:.1f}({b['se']:.2f})]"
            cells.append(text)
        dxy, _ = row_info[ds]
        lines.append(f"| {DATASET_LABELS.get(ds, ds)} | {tuple(dxy)} | " + " | ".join(cells) + " |")
    failures = [
        f"- {DATASET_LABELS.get(ds, ds)}, {METHOD_LABELS[m]}: {f['n']} of {summary['n_runs']}"
        " runs: " + "; ".join(f"{msg} (x{k})" for msg, k in f["messages"].items())
        for ds in summary["datasets"]
        for m, f in summary.get("failures", {}).get(ds, {}).items()
    ]
    lines += ["", "### Failures", ""] + (failures or ["None."])
    return "\n".join(lines) + "\n"


def plot_tables(
    summary: dict, row_info: dict, title: str, path: pathlib.Path
) -> list[pathlib.Path]:
    """A PNG of Table 11.1 (ours in unit-range units above the book's) and Table 11.2."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    methods = summary["methods"]
    reduced = [m for m in methods if not m.startswith("none")]
    datasets = summary["datasets"]
    col_labels = ["Dataset", "(dx, dy)", "n"] + [METHOD_LABELS[m] for m in methods] + ["Scale"]
    ours_rows, ours_bold, book_rows, dim_rows = [], [], [], []
    for ds in datasets:
        scale = summary["book_scale"].get(ds, 1)
        dxy, n = row_info[ds]
        label = DATASET_LABELS.get(ds, ds)
        cells, bold = [], []
        for m in methods:
            cells.append(_cell(summary, ds, m, unit_range=True, scale=scale).replace(" / ", "\n"))
            bold.append(bool(summary["best_or_comparable_unit_range"][ds].get(m)))
        ours_rows.append([label, str(tuple(dxy)), str(n)] + cells + [f"x{scale}"])
        ours_bold.append(bold)
        book = summary["book"].get(ds)
        if book is not None:
            book_rows.append(
                [label, str(tuple(book["_d_xy"])), str(book["_n"])]
                + [
                    _fmt(book[m]["mean"], book[m]["se"], scale) if m in book else "-"
                    for m in methods
                ]
                + [f"x{scale}"]
            )
        dim_cells = []
        for m in reduced:
            v = summary["dim"][ds].get(m)
            b = summary["book_dim"].get(ds, {}).get(m)
            text = "-" if v is None else f"{v['mean']:.1f}({v['se']:.2f})"
            dim_cells.append(text + (f"  [{b['mean']:.1f}]" if b else ""))
        dim_rows.append([label, str(tuple(dxy))] + dim_cells)

    n_rows = len(ours_rows) + len(book_rows) + len(dim_rows)
    fig = Figure(
        figsize=(
            13.5 + 1.6 * max(0, len(methods) - 6),
            2.4 + 0.36 * (n_rows + len(ours_rows)) + 1.2,
        )
    )
    FigureCanvasAgg(fig)
    panels = [
        (f"{title}: Table 11.1, ours ({summary['n_runs']} runs; y per output divided by its "
         "range; per cell the error over the held-out log-likelihood; bold = best error and "
         "comparable, paired t-test 5%)", col_labels, ours_rows, ours_bold),
        ("Table 11.1, the book's values", col_labels, book_rows, None),
        ("Table 11.2: chosen dimension, ours [book]",
         ["Dataset", "(dx, dy)"] + [METHOD_LABELS[m] for m in reduced], dim_rows, None),
    ]  # fmt: skip
    heights = [len(p[2]) * (2 if k == 0 else 1) + 1.8 for k, p in enumerate(panels)]
    grid = fig.add_gridspec(len(panels), 1, height_ratios=heights)
    for k, (panel_title, cols, rows, bold) in enumerate(panels):
        ax = fig.add_subplot(grid[k])
        ax.axis("off")
        ax.set_title(panel_title, fontsize=9.5, loc="left")
        if not rows:
            continue
        table = ax.table(cellText=rows, colLabels=cols, loc="center", cellLoc="center")
        table.auto_set_font_size(False)
        table.set_fontsize(8.5)
        table.scale(1.0, 2.4 if k == 0 else 1.3)  # two lines per cell in ours
        if bold is not None:
            for i, row_bold in enumerate(bold):
                for j, is_bold in enumerate(row_bold):
                    if is_bold:
                        table[i + 1, j + 3].get_text().set_fontweight("bold")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return [path]
