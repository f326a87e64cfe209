"""
Trials on a Ray cluster
=======================

An experiment is a module with a ``Config`` and a ``run_trial(config, seed, progress)``; the runner
(:func:`~statrl_drake.runner.run_experiment`) derives each trial's seed from the run's root
seed, streams every finished trial into ``trials.jsonl``, resumes, and writes the summary
and the figure. *Where* the trials run is the backend: ``"serial"``, ``"process"`` or
``"ray"``; the same seeds give the same trials on all three.

Here: Figure 10.4's comparison (M-PGPE with LSCDE and with a GP against IW-PGPE on the
continuous chain walk) in its ``--quick`` size, two trials as Ray tasks, then one more
trial serially, resuming the same run. From the command line this is
``statrl run fig10_4 --quick --trials 2 --backend ray``.
"""

# %%
# Two trials on Ray
# -----------------
# Without an ``address`` (and without ``RAY_ADDRESS`` set) the backend starts a local
# cluster of this machine's cores for the run, listening on 127.0.0.1 only, and stops it
# after. ``address="HOST:6379"`` would use a running cluster instead; every node needs this
# package installed.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from statrl_drake.runner import run_experiment
from statrl_drake.runs import format_summary, load_run

workdir = tempfile.TemporaryDirectory()
out = Path(workdir.name) / "fig10_4-quick"
first = run_experiment(
    "fig10_4", quick=True, n_trials=2, backend="ray", out_dir=out, progress=False
)
print("trials computed on Ray:", len(first.trials))

# %%
# Resume on another backend
# -------------------------
# Asking for three trials of the same configuration computes only the missing one: trial
# ``i``'s seed does not depend on how many trials the run has, so the stored two are kept.
second = run_experiment(
    "fig10_4", quick=True, n_trials=3, backend="serial", out_dir=out, progress=False
)
print("trials in the run:", len(second.trials))
print("the first two unchanged:", second.trials[:2] == first.trials)

# %%
# What the run directory holds
# ----------------------------
# ``trials.jsonl`` (one line per trial), ``config.json``, ``summary.json`` and the figure;
# :func:`~statrl_drake.runs.load_run` reads them back (``statrl show DIR`` prints the same).
print(sorted(path.name for path in out.iterdir()))
run = load_run(out)
print(format_summary(run.summary))

image = plt.imread(second.figures[0])
fig, ax = plt.subplots(figsize=(7, 7 * image.shape[0] / image.shape[1]))
ax.imshow(image)
ax.set_axis_off()
fig.tight_layout()
plt.show()
workdir.cleanup()
