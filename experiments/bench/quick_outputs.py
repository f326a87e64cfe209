"""Before/after check of a refactor: every experiment's ``--quick`` trials and summary.

``snapshot DIR`` runs every registered experiment at ``--quick`` (serially, root seed 0) into
``DIR/<name>``; ``compare A B`` reports, per experiment, whether the trials (``trials.jsonl``,
each trial's ``seconds`` and other timing fields aside) and the summaries (run metadata aside)
are identical. Run the snapshot from a frozen copy of the commit before the change and again
after it::

    python -m statrl_drake.experiments.bench.quick_outputs snapshot /tmp/before
    python -m statrl_drake.experiments.bench.quick_outputs snapshot /tmp/after
    python -m statrl_drake.experiments.bench.quick_outputs compare /tmp/before /tmp/after

Exits 1 if any experiment differs or failed on one side only.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time
import traceback

# Keys whose values are measurements of time or of the machine (or the package version),
# not results.
TIMING_KEYS = frozenset(
    {
        "seconds",
        "cpu_seconds",
        "elapsed_seconds",
        "wall_seconds",
        "fit_seconds",
        "time",
        "timing",
        "started",
        "finished",
        "metadata",
        "machine",
        "blas",
        "version",  # the package's version, in the summary's meta
        "ggk_over_ogk",  # fig3_14: a ratio of the two methods' CPU times
        "seconds_mean",  # fig10_9, fig10_12: a method's mean seconds per trial
        "seconds_per_trial",  # fig7_9
        "seconds_per_decision",  # the planners' (planning_*, own_robot)
        "dp_time_growth",  # fig7_10: ratios of CPU times
        "speedup",
        "speedup_at_dp_best",
        "cpu",  # pets_compare: CPU seconds up to each real episode
        "cpu_mean",
    }
)


def _strip(value):
    """``value`` without timing fields; floats rounded to 12 significant digits."""
    if isinstance(value, dict):
        return {
            k: _strip(v)
            for k, v in value.items()
            if k not in TIMING_KEYS and not k.endswith("_seconds") and not k.endswith("_time")
        }
    if isinstance(value, list):
        return [_strip(v) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        return float(f"{value:.12g}")
    return value


def _read(run: pathlib.Path) -> dict | None:
    trials_file, summary_file = run / "trials.jsonl", run / "summary.json"
    if not trials_file.is_file():
        return None
    trials = [json.loads(line) for line in trials_file.read_text().splitlines() if line.strip()]
    trials.sort(key=lambda t: t.get("index", 0))
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else None
    return {"trials": _strip(trials), "summary": _strip(summary)}


def snapshot(out: pathlib.Path, names: list[str] | None) -> int:
    from statrl_drake.experiments import EXPERIMENTS

    from statrl_drake.runner import run_experiment

    out.mkdir(parents=True, exist_ok=True)
    failures = {}
    for name in names or EXPERIMENTS:
        start = time.process_time()
        try:
            run_experiment(name, out_dir=out / name, quick=True, progress=False, fresh=True)
            status = "ok"
        except Exception:  # noqa: BLE001 - a failure is a result to compare
            failures[name] = traceback.format_exc(limit=3)
            status = "FAILED"
        print(f"{name:24s} {status:7s} {time.process_time() - start:7.1f} CPU s", flush=True)
    (out / "failures.json").write_text(json.dumps(failures, indent=1))
    return 0


def _first_difference(a, b, where="") -> str:
    if type(a) is not type(b):
        return f"{where}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a or key not in b:
                return f"{where}.{key}: only in {'after' if key not in a else 'before'}"
            if a[key] != b[key]:
                return _first_difference(a[key], b[key], f"{where}.{key}")
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{where}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if x != y:
                return _first_difference(x, y, f"{where}[{i}]")
    return f"{where}: {str(a)[:80]} vs {str(b)[:80]}"


def compare(before: pathlib.Path, after: pathlib.Path) -> int:
    names = sorted(
        {p.name for p in before.iterdir() if p.is_dir()}
        | {p.name for p in after.iterdir() if p.is_dir()}
    )
    bad = 0
    for name in names:
        a, b = _read(before / name), _read(after / name)
        if a is None and b is None:
            verdict = "failed on both sides"
        elif a is None or b is None:
            verdict = f"DIFFERENT: missing {'before' if a is None else 'after'}"
            bad += 1
        elif a == b:
            verdict = "identical"
        else:
            verdict = "DIFFERENT " + _first_difference(a, b)
            bad += 1
        print(f"{name:24s} {verdict}")
    print(f"{len(names) - bad} of {len(names)} identical")
    return 1 if bad else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    snap = sub.add_parser("snapshot", help="run every experiment at --quick into DIR")
    snap.add_argument("out", type=pathlib.Path)
    snap.add_argument("--only", help="comma-separated experiment names")
    comp = sub.add_parser("compare", help="compare two snapshots")
    comp.add_argument("before", type=pathlib.Path)
    comp.add_argument("after", type=pathlib.Path)
    args = parser.parse_args(argv)
    if args.command == "snapshot":
        return snapshot(args.out, args.only.split(",") if args.only else None)
    return compare(args.before, args.after)


if __name__ == "__main__":
    sys.exit(main())
