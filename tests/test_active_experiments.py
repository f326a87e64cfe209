"""Chapter-5 chain-walk experiments: summary keys, determinism, the claims' structure."""

import numpy as np
from statrl_drake.experiments import _ch5, fig5_3, fig5_4, fig5_5


def test_fig5_3_keys_by_evaluation_policy_and_deterministic():
    config = fig5_3.Config().quick()
    trials = [fig5_3.run_trial(config, s) for s in (0, 1)]
    assert fig5_3.run_trial(config, 0) == trials[0]
    summary = fig5_3.summarize(config, trials)
    assert set(summary["G"]) == set(summary["J"]) == set(_ch5.EVALUATION_POLICIES)
    for letters in _ch5.EVALUATION_POLICIES:
        assert len(summary["G"][letters]) == len(config.epsilons)
        assert all(g >= 0 for g in summary["G"][letters])
        t = trials[0][letters]
        assert t["G_OPT"] == min(t["G"]) and t["G_PL"] == t["G"][0]
        assert t["G_AL"] == t["G"][int(np.argmin(t["J"]))]
    q = fig5_4.summarize(config, trials)["G_quantiles"]["LLLLRRRRRR"]
    assert set(q) == {"AL", "PL", "OPT"}
    assert all(list(v.values()) == sorted(v.values()) for v in q.values())


def test_fig5_5_keys_method_then_strategy():
    config = fig5_5.Config().quick()
    trial = fig5_5.run_trial(config, 4)
    assert fig5_5.run_trial(config, 4) == trial
    summary = fig5_5.summarize(config, [trial, fig5_5.run_trial(config, 5)])
    for m in ("AL", "PL"):
        for strategy in ("decreasing", "fixed"):
            assert len(summary["returns"][m][strategy]) == 3
            assert len(summary["returns_se"][m][strategy]) == 3
    assert set(summary["t_test_p"]) == {"decreasing", "fixed"}
    assert all(c["alpha"] == 0.01 for c in summary["claims"])
    # PL always samples with the current policy; AL with one of the four candidates.
    assert trial["fixed"]["PL"]["chosen"] == [0, 0, 0]
    assert set(trial["fixed"]["AL"]["chosen"]) <= {0, 1, 2, 3}
