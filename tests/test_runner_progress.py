"""Long experiments report their trials' progress to the runner, and it does not change them."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_limits

from statrl_drake import experiments, runner


@pytest.mark.parametrize(
    "name",
    [
        "fig4_11",
        "fig9_9",
        pytest.param("classic_lspi", marks=pytest.mark.slow),  # three Drake tasks, ~10 s
        # The same code paths (experiments/_ch4.py, _reaching.py) on costlier tasks.
        pytest.param("fig4_7", marks=pytest.mark.slow),
        pytest.param("fig9_6", marks=pytest.mark.slow),
    ],
)
def test_a_long_experiment_reports_its_progress_to_the_end(name):
    module = experiments.load(name)
    config = module.Config().quick()
    seed = runner.trial_seeds(0, 1)[0]
    events: list[tuple[int, int, int]] = []
    reported = runner.run_trials(
        module.run_trial,
        config,
        [seed],
        progress=False,
        on_progress=lambda index, done, total: events.append((index, done, total)),
    )
    assert len(events) >= 2
    totals = {total for _, _, total in events}
    assert len(totals) == 1 and min(totals) > 1
    done = [d for _, d, _ in events]
    assert done == sorted(done) and done[0] >= 1
    assert events[-1] == (0, events[-1][2], events[-1][2])  # the last report: all done
    with threadpool_limits(limits=1, user_api="blas"):  # as the runner runs a trial
        direct = runner.to_json_value(module.run_trial(config, seed))  # progress=None
    assert reported == {0: direct}  # reporting does not change the trial
