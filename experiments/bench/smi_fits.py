"""Robustness of SMI fits: many ``SMIReducer`` fits on Table 11.1's rows, failures counted.

Run ``python -m statrl_drake.experiments.bench.smi_fits [--fits K --rows auto_mpg,housing]``.

Every fit is the one ``table11_1`` makes (:func:`statrl_drake.experiments._ch11.fit_reducer`
with the table's settings: every candidate dimension, the reducer's restarts) on a fresh
random split of the row at the book's ``n``, standardised with the training split. The
script counts fits that raised, and, by wrapping the eigensolver that
:func:`statrl_drake.density.solvers.symmetric_eigh` calls, how many eigendecompositions
needed a fallback driver (divide and conquer did not converge) and how many needed the
subnormal-flushed matrix. The rows cycle in the order given, so ``--fits 30 --rows
auto_mpg,housing,concrete`` fits each row 10 times. Auto MPG comes first by default: its
output (miles per gallon) is mostly whole numbers, the kind of data on which the
divide-and-conquer driver was seen to fail. One process, one BLAS thread.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from statrl_drake.experiments import _ch11
from statrl_drake.experiments.table11_1 import Config, settings
from threadpoolctl import threadpool_limits

import statrl_drake.density.solvers as lscde

_N = {"housing": 100, "auto_mpg": 100, "concrete": 300}


def _counting_eigh(counts: dict):
    """``scipy.linalg.eigh`` that counts calls and failures per driver."""
    inner = lscde.eigh

    def eigh(a, driver=None, check_finite=True):
        key = (driver, bool(np.any((a != 0) & (np.abs(a) < np.finfo(float).tiny))))
        counts["calls"][key] = counts["calls"].get(key, 0) + 1
        try:
            return inner(a, driver=driver, check_finite=check_finite)
        except (np.linalg.LinAlgError, ValueError):
            counts["failed"][key] = counts["failed"].get(key, 0) + 1
            raise

    return eigh


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fits", type=int, default=100)
    parser.add_argument("--rows", default="auto_mpg,housing,concrete")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rows = [r.strip() for r in args.rows.split(",") if r.strip()]
    unknown = [r for r in rows if r not in _N]
    if unknown:
        parser.error(f"unknown rows {unknown}; choose from {sorted(_N)}")
    data = {r: _ch11.load_uci(r) for r in rows}
    counts: dict = {"calls": {}, "failed": {}}
    lscde.eigh = _counting_eigh(counts)
    failures, seconds = [], []
    root = np.random.SeedSequence(args.seed)
    with threadpool_limits(1):
        for k, child in enumerate(root.spawn(args.fits)):
            row = rows[k % len(rows)]
            X, Y = data[row]
            rng = np.random.default_rng(child)
            idx = rng.permutation(len(X))[: _N[row]]
            x, y = X[idx], Y[idx]
            x = (x - x.mean(0)) / np.where(x.std(0) > 0, x.std(0), 1.0)
            y = (y - y.mean(0)) / np.where(y.std(0) > 0, y.std(0), 1.0)
            start = time.process_time()
            try:
                _ch11.fit_reducer("smi", x, y, int(rng.integers(2**31)), settings(Config()))
                status = "ok"
            except Exception as err:  # noqa: BLE001 - counting every kind of failure is the point
                failures.append((k, row, f"{type(err).__name__}: {err}"))
                status = "FAILED"
            seconds.append(time.process_time() - start)
            print(f"fit {k + 1}/{args.fits} {row}: {status} ({seconds[-1]:.1f} s CPU)", flush=True)
    calls = sum(counts["calls"].values())
    dc_failed = sum(v for (d, _), v in counts["failed"].items() if d == "evd")
    with_subnormals = sum(v for (_, s), v in counts["calls"].items() if s)
    print(f"\n{args.fits} SMI fits on {', '.join(rows)}: {len(failures)} failed")
    for k, row, msg in failures:
        print(f"  fit {k} ({row}): {msg}")
    print(
        f"eigendecompositions: {calls} calls, {with_subnormals} on matrices with subnormal "
        f"entries, {dc_failed} divide-and-conquer failures caught by the fallback"
    )
    print(f"CPU per fit: mean {np.mean(seconds):.1f} s, max {np.max(seconds):.1f} s")
    return {"failures": failures, "calls": calls, "dc_failed": dc_failed}


if __name__ == "__main__":
    main()
