"""pets_compare: the shared protocol, PETS files read or reported missing, the claims."""

from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest
from statrl_drake.experiments import pets_compare as pc


def _config(tmp_path, **kw):
    base = dataclasses.replace(pc.Config().quick(), tasks=("chain",), pets_results=str(tmp_path))
    return dataclasses.replace(base, **kw)


@pytest.fixture(scope="module")
def chain_trials(tmp_path_factory):
    config = _config(tmp_path_factory.mktemp("pets"))
    return config, [pc.run_trial(config, seed) for seed in (3, 4)]


def test_every_method_has_one_entry_per_real_episode(chain_trials):
    config, trials = chain_trials
    n = config.episodes["chain"]
    for trial in trials:
        for method in config.methods:
            run = trial["chain"][method]
            if method == "pets":
                assert "no file" in run["missing"]
                continue
            assert len(run["returns"]) == len(run["cpu"]) == len(run["loglik"]) == n
            assert run["steps"] == [config.horizons["chain"] * (k + 1) for k in range(n)]
            assert np.all(np.diff(run["cpu"]) >= 0)
            model_based = method != "pgpe"
            assert all((v is not None) == model_based for v in run["loglik"][1:])
            assert run["loglik"][0] is None


def test_the_random_episodes_are_shared_by_all_methods(chain_trials):
    config, trials = chain_trials
    for trial in trials:
        first = {trial["chain"][m]["returns"][0] for m in config.methods if m != "pets"}
        assert len(first) == 1
    assert trials[0]["chain"]["cem_lscde"] != trials[1]["chain"]["cem_lscde"]


def test_run_trial_is_deterministic(tmp_path):
    config = _config(tmp_path, methods=("cem_ensemble", "pgpe"))

    def without_cpu(trial):  # CPU seconds are measured, not computed
        return {
            m: {k: v for k, v in run.items() if k != "cpu"} for m, run in trial["chain"].items()
        }

    assert without_cpu(pc.run_trial(config, 7)) == without_cpu(pc.run_trial(config, 7))


def _write_pets(config, trials, shift):
    """A PETS file as pets_peer.py writes it: our cem_lscde curves plus ``shift``."""
    lines = []
    for trial in trials:
        ours = trial["chain"]["cem_lscde"]
        lines.append(
            {
                "seed": trial["seed"],
                "protocol": pc.protocol_key(config, "chain"),
                "returns": [r + shift for r in ours["returns"]],
                "cpu": [100.0 * (c + 1) for c in ours["cpu"]],
                "loglik": ours["loglik"],
                "steps": ours["steps"],
                "pets_config": {},
            }
        )
    folder = pathlib.Path(config.pets_results)
    folder.mkdir(exist_ok=True)
    (folder / "chain.jsonl").write_text("\n".join(json.dumps(x) for x in lines))


def test_pets_results_are_read_and_tested(chain_trials, tmp_path):
    config, trials = chain_trials
    config = dataclasses.replace(config, pets_results=str(tmp_path))
    _write_pets(config, trials, shift=5.0)
    read = [
        t | {"chain": t["chain"] | {"pets": pc.read_pets(config, "chain", t["seed"])}}
        for t in trials
    ]
    summary = pc.summarize(config, read)
    entry = summary["tasks"]["chain"]
    assert "pets" in entry["methods"] and "chain/pets" not in summary["missing"]
    claims = {c["claim"]: c for c in entry["claims"]}
    beats = next(c for k, c in claims.items() if "CEM-MPC (LSCDE) matches" in k)
    assert beats["mean_difference"] == pytest.approx(-5.0)
    cheap = next(c for k, c in claims.items() if "CEM-MPC (LSCDE) spends" in k)
    assert cheap["mean_difference"] > 0
    assert entry["best"] != "pets"


def test_pets_of_another_protocol_is_missing(chain_trials, tmp_path):
    config, trials = chain_trials
    config = dataclasses.replace(config, pets_results=str(tmp_path))
    _write_pets(config, trials, shift=0.0)
    other = dataclasses.replace(config, episodes={**config.episodes, "chain": 4})
    assert "no run for seed" in pc.read_pets(other, "chain", trials[0]["seed"])["missing"]
    summary = pc.summarize(config, trials)
    assert "chain/pets" in summary["missing"]


def test_summary_and_figure(chain_trials, tmp_path):
    config, trials = chain_trials
    summary = pc.summarize(config, trials)
    entry = summary["tasks"]["chain"]
    assert set(entry["loglik_mean"]) == {m for m in entry["methods"] if m != "pgpe"}
    assert entry["claims"] == []  # no PETS, nothing to test against
    (path,) = pc.plot(config, trials, summary | {"meta": {}}, tmp_path)
    assert path.stat().st_size > 10_000


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"tasks": ("walker",)}, "unknown tasks"),
        ({"methods": ("cem_nn",)}, "unknown methods"),
        ({"episodes": {"chain": 1}}, "exceed random_episodes"),
        ({"horizons": {}}, "horizons"),
    ],
)
def test_bad_config(kw, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(pc.Config(tasks=("chain",)), **kw)


def test_cartpole_has_a_continuous_force_and_a_centred_angle():
    env = pc.cartpole_env()
    np.testing.assert_array_equal(env.action_low, [-50.0])
    np.testing.assert_array_equal(env.action_high, [50.0])
    ep = env.rollout(_uniform(env), 2, 20, np.random.default_rng(0))
    assert np.all(ep.states[..., 0] >= -np.pi) and np.all(ep.states[..., 0] < np.pi)


def _uniform(env):
    from statrl_drake.model_based import UniformBoxPolicy

    return UniformBoxPolicy(env.action_low, env.action_high)
