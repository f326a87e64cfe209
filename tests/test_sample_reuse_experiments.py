"""The chapter-4 experiments' summaries: documented keys, claim lists, per-seed determinism."""

import dataclasses

import numpy as np
from statrl_drake.experiments import fig4_2, fig4_3, fig4_4, fig4_7


def _run(module, config, seeds=(0, 1)):
    trials = [module.run_trial(config, s) for s in seeds]
    return trials, module.summarize(config, trials)


def test_fig4_2_keys_by_n_then_nu():
    config = fig4_2.Config().quick()
    trials, summary = _run(fig4_2, config)
    for key in ("G", "G_iwcv"):
        assert set(summary[key]) == {str(n) for n in config.n_episodes}
        assert list(summary[key]["10"]) == ["0.0", "0.5", "1.0"]
    assert all(np.isfinite(v) and v >= 0 for v in summary["G"]["10"].values())
    assert summary["claims"] and all("verdict" in c for c in summary["claims"])
    assert fig4_2.run_trial(config, 0) == trials[0]


def test_fig4_3_keys_by_n_then_method():
    config = fig4_3.Config().quick()
    _, summary = _run(fig4_3, config)
    for key in ("G", "G_iwcv"):
        assert set(summary[key]["20"]) == {"niw", "piw", "aiw_iwcv"}
    # AIW+IWCV's G is the G of one of the grid's nu, so it lies within the grid's range.
    g_nu = summary["G_nu"]["20"]
    assert min(g_nu.values()) - 1e-12 <= summary["G"]["20"]["aiw_iwcv"]


def test_fig4_4_curves_and_chosen_nu():
    config = fig4_4.Config().quick()
    _, summary = _run(fig4_4, config)
    for n in config.n_per_round:
        assert summary["total_episodes"][str(n)] == [n * i for i in range(config.n_iterations + 1)]
        for m in config.methods:
            assert len(summary["returns"][str(n)][m]) == config.n_iterations + 1
            assert len(summary["returns_se"][str(n)][m]) == config.n_iterations + 1
        assert len(summary["nu_mean"][str(n)]) == config.n_iterations
        assert all(0.0 <= v <= 1.0 for v in summary["nu_mean"][str(n)])
        # Round 1 is on-policy, so every learner makes the same first policy.
        first = {summary["returns"][str(n)][m][1] for m in config.methods}
        assert max(first) - min(first) < 1e-12
    assert summary["claims"]


def test_fig4_7_flat_keys():
    config = dataclasses.replace(fig4_7.Config().quick(), record=False)
    trials, summary = _run(fig4_7, config, seeds=(3,))
    for key in ("returns", "returns_se"):
        assert set(summary[key]) == set(config.methods)
        assert all(len(v) == config.n_iterations + 1 for v in summary[key].values())
    assert len(summary["nu_mean"]) == config.n_iterations
    assert summary["total_episodes"] == [
        config.n_per_round * i for i in range(config.n_iterations + 1)
    ]
    assert fig4_7.run_trial(config, 3) == trials[0]
