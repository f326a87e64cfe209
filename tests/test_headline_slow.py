"""The main job's claim, on a reduced run: M-PGPE with LSCDE improves the Drake robot's
real return (excluded from the default suite; ``python -m pytest -m slow``)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.mark.slow
def test_reduced_fig10_9_main_job_improves_the_real_return(tmp_path):
    from statrl_drake.runner import run_experiment

    result = run_experiment(
        "fig10_9",
        n_trials=1,
        out_dir=tmp_path,
        progress=False,
        overrides={
            "methods": "m_pgpe_lscde",
            "target_window": 60.0,
            "n_iterations": 50,
            "test_every": 25,
        },
    )
    trial = result.trials[0]["m_pgpe_lscde"]
    real = np.asarray(trial["test_return"])
    assert real[-1] > real[0] + 0.1, real
    improvement = result.summary["improvement"]["m_pgpe_lscde"]
    assert improvement["mean_difference"] == pytest.approx(real[-1] - real[0])
