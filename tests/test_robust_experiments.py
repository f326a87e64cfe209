"""The ch. 6 experiments: the 4-state MDP's answers, the summaries' keys and claims."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from statrl_drake.experiments import fig6_2, fig6_6, losses

from statrl_drake.envs.gamble import GAMBLE_JACKPOT, GAMBLE_P_JACKPOT, gamble_mdp
from statrl_drake.envs.reward_noise import laplacian_outliers


@pytest.mark.parametrize("negate", [False, True])
def test_gamble_q_values_are_the_mean_and_the_median(negate):
    sign = -1.0 if negate else 1.0
    mean_right = sign * ((1 - GAMBLE_P_JACKPOT) * -1.0 + GAMBLE_P_JACKPOT * GAMBLE_JACKPOT)
    np.testing.assert_allclose(mean_right, sign * 1.0001)
    mdp = gamble_mdp(negate)
    np.testing.assert_allclose(mdp.expected_reward()[0], [sign * 0.1, mean_right])
    np.testing.assert_allclose(fig6_2.exact_q("squared", negate), [sign * 0.1, mean_right],
                               rtol=1e-9)  # fmt: skip
    np.testing.assert_allclose(fig6_2.exact_q("absolute", negate), [sign * 0.1, -sign],
                               atol=1e-7)  # fmt: skip


def test_fig6_2_sampled_fits_are_deterministic_and_claims_hold():
    config = dataclasses.replace(fig6_2.Config().quick(), losses=("squared", "absolute"))
    a = fig6_2.run_trial(config, 3)
    assert a == fig6_2.run_trial(config, 3)
    summary = fig6_2.summarize(config, [a])
    assert summary["choice"]["squared"] == {"original": "right", "negated": "left"}
    assert summary["choice"]["absolute"] == {"original": "left", "negated": "right"}
    assert set(summary["q"]["squared"]["original"]) == {"left", "right"}
    # With 2,000 samples the median of right's rewards is -1 whatever was drawn.
    assert a["sampled"]["original"]["absolute"][1] == pytest.approx(-1.0, abs=1e-6)


def test_laplacian_outliers_have_the_stated_moments():
    rng = np.random.default_rng(0)
    noisy, hit = laplacian_outliers(np.zeros(400_000), rng, prob=0.1, std=2.0)
    assert hit.mean() == pytest.approx(0.1, abs=0.003)
    assert noisy[hit].std() == pytest.approx(2.0, rel=0.02)
    assert np.all(noisy[~hit] == 0.0)
    with pytest.raises(ValueError, match="prob"):
        laplacian_outliers(np.zeros(3), rng, prob=1.5)


def _fake_trials(n, rounds=3, seed=0):
    rng = np.random.default_rng(seed)
    trials = []
    for _ in range(n):
        t = {}
        for env, gap in (("noise_free", 0.0), ("laplacian", 5.0)):
            base = np.linspace(1, 10, rounds) + rng.normal(0, 1, rounds)
            t[env] = {
                "lspi": {"test_return": (base - gap * np.arange(rounds) / rounds).tolist()},
                "lapi": {"test_return": (base + rng.normal(0, 1, rounds)).tolist()},
            }
        trials.append(t)
    return trials


def test_fig6_6_summary_keys_marks_and_claims():
    config = fig6_6.Config()
    summary = fig6_6.summarize(config, _fake_trials(20))
    for key in ("returns", "returns_se", "returns_sd", "best_or_comparable"):
        assert set(summary[key]) == {"noise_free", "laplacian"}
        assert set(summary[key]["laplacian"]) == {"lspi", "lapi"}
        assert len(summary[key]["laplacian"]["lapi"]) == 3
    marks = summary["best_or_comparable"]["laplacian"]
    assert marks["lapi"][-1] and not marks["lspi"][-1]  # LSPI falls 3.3 below at the end
    assert summary["claims"]["laplacian_lapi_vs_lspi"]["verdict"] == "supported"
    assert summary["claims"]["noise_free_lapi_vs_lspi"]["verdict_two_sided"] == "comparable"
    # the outliers' effect, noise-free against noisy runs of the same method
    assert summary["claims"]["laplacian_lowers_lspi"]["verdict"] == "supported"
    assert summary["claims"]["laplacian_lowers_lspi_over_rounds"]["mean_difference"] > 1.0
    assert summary["claims"]["laplacian_lowers_lapi"]["verdict"] != "supported"


def test_unpaired_claim_is_welchs_t_test():
    from scipy import stats
    from statrl_drake.experiments.stats import unpaired

    rng = np.random.default_rng(1)
    a, b = rng.normal(1.0, 1.0, 15), rng.normal(0.0, 3.0, 40)
    test = unpaired(a, b, "a > b", "a", "b")
    ref = stats.ttest_ind(a, b, equal_var=False, alternative="greater")
    assert test["p_value"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert test["t"] == pytest.approx(ref.statistic, rel=1e-10)
    assert test["n_runs"] == [15, 40]
    assert unpaired(b, a, "b > a", "b", "a")["verdict"] in (
        "contradicted",
        "not significant",
    )
    assert unpaired([1.0], b, "x", "a", "b")["verdict"] == "too few runs"
    with pytest.raises(ValueError, match="NaN"):
        unpaired([1.0, np.nan], b, "x", "a", "b")


def test_fig6_6_rejects_unknown_envs():
    with pytest.raises(ValueError, match="envs must be among"):
        fig6_6.run_trial(dataclasses.replace(fig6_6.Config().quick(), envs=("fog",)), 0)


def test_losses_targets_hold_on_two_data_sets():
    config = dataclasses.replace(losses.Config(), n_samples=300)
    trials = [losses.run_trial(config, s) for s in (0, 1)]
    assert trials[0] == losses.run_trial(config, 0)
    checks = losses.summarize(config, trials)["checks"]
    assert checks["chebyshev_has_the_smallest_worst_residual"]
    assert checks["pinball_tau0.1_is_the_90th_percentile"]
    assert checks["absolute_is_the_median"]


def test_fig6_6_outliers_without_noise_nothing_moves_and_with_noise_lspi_does():
    from statrl_drake.experiments import fig6_6_outliers as fo

    quiet = dataclasses.replace(fo.Config().quick(), noise_std=0.0)
    t = fo.run_trial(quiet, 4)
    for m in ("lspi", "lapi"):
        assert t[m]["greedy_agreement"] == 1.0
        assert t[m]["q_change"] == 0.0
        assert all(v == 0.0 for v in t[m]["policy_tv"].values())
        assert all(1 / 3 - 1e-12 <= p <= 1 for p in t[m]["max_probability"].values())
    d = t["diagnostics"]
    assert 0.0 <= d["uncovered_share"] <= 1.0 and len(d["speed_q90"]) == 2
    noisy = fo.run_trial(fo.Config().quick(), 4)
    assert noisy == fo.run_trial(fo.Config().quick(), 4)
    # The squared loss follows every outlier (its gamma = 1 system is near singular).
    assert noisy["lspi"]["q_change"] > 0.01
    summary = fo.summarize(fo.Config().quick(), [noisy, t])
    assert set(summary["claims"]) == {"lspi_greedy_actions_move_more", "lspi_q_moves_more"}
    assert summary["lspi"]["condition_median"] > 0 and summary["lapi"]["condition_median"] is None


def test_fig6_6_outliers_rejects_bad_settings():
    from statrl_drake.experiments import fig6_6_outliers as fo

    with pytest.raises(ValueError, match="n_noise"):
        fo.run_trial(dataclasses.replace(fo.Config().quick(), n_noise=0), 0)
    with pytest.raises(ValueError, match="temperatures"):
        fo.run_trial(dataclasses.replace(fo.Config().quick(), temperatures=(0.0,)), 0)


def test_fig6_6_task_and_temperature_settings():
    with pytest.raises(ValueError, match="task"):
        fig6_6.run_trial(dataclasses.replace(fig6_6.Config().quick(), task="cartpole2"), 0)
    with pytest.raises(ValueError, match="temperature"):
        fig6_6.run_trial(dataclasses.replace(fig6_6.Config().quick(), temperature="hot"), 0)
    with pytest.raises(ValueError, match="camera"):
        config = dataclasses.replace(fig6_6.Config().quick(), task="pendulum", envs=("camera",))
        fig6_6.run_trial(config, 0)
    tau = fig6_6.schedule(dataclasses.replace(fig6_6.Config(), temperature="inverse"))
    assert [tau(k) for k in (1, 2, 4)] == [1.0, 0.5, 0.25]
    assert [fig6_6.schedule(fig6_6.Config())(k) for k in (1, 10, 12)] == [10.0, 1.0, 1.0]
