"""The chapter-10 humanoid: bimodal actuator noise, random data collection, model rewards."""

import math

import numpy as np
import pytest

from statrl_drake.density import GaussianProcessModel
from statrl_drake.drake.humanoid import RandomTargetPolicy
from statrl_drake.drake.scenario import ScenarioError, load_scenario
from statrl_drake.drake.systems import PolicySystem
from statrl_drake.drake.tasks import make_env
from statrl_drake.model_based import collect_transitions, m_pgpe
from statrl_drake.policies import GaussianPrior
from statrl_drake.rollout import FunctionSampler


@pytest.fixture(scope="module")
def env2():
    return make_env("humanoid_2dof_noisy")


def _transitions(ep):
    ds = ep.states.shape[2]
    s = ep.states[:, :-1].reshape(-1, ds)
    s1 = ep.states[:, 1:].reshape(-1, ds)
    return s, ep.actions.reshape(s.shape[0], -1), s1


def test_noisy_scenarios_carry_the_books_noise_and_reward_constants():
    for name in ("humanoid_2dof_noisy", "humanoid_9dof_noisy"):
        s = load_scenario(name)
        mix = s.actions.actuator_noise
        assert [c.weight for c in mix] == [0.6, 0.4]
        assert np.degrees([c.mean for c in mix]) == pytest.approx([0.0, -5.0], abs=1e-4)
        assert np.degrees([c.std for c in mix]) == pytest.approx([3.0, 3.0], abs=1e-4)
        assert s.reward.params["cost_weight"] == 5e-6 and s.reward.params["cost_cap"] == 1e6


def test_actuator_noise_mixture_moments():
    w, m, sd = np.array([0.6, 0.4]), np.radians([0.0, -5.0]), np.radians([3.0, 3.0])
    system = PolicySystem(
        RandomTargetPolicyStub(),
        observation_size=2,
        control_period=0.05,
        box_low=np.zeros(2),
        box_high=np.ones(2),
        action_dim=2,
        actuator_noise=(w, m, sd),
    )
    draws = np.degrees(system.draw_actuator_noise(np.random.default_rng(0), 400_000))
    assert draws.mean() == pytest.approx(-2.0, abs=0.03)
    # Var = sum w (s^2 + m^2) - mean^2 = 9 + 0.4 * 25 - 4 = 15 deg^2.
    assert draws.var() == pytest.approx(15.0, rel=0.01)
    # Bimodal: the share of draws below -5 deg matches the mixture's CDF.
    from scipy.stats import norm

    below = 0.6 * norm.cdf(-5.0, 0.0, 3.0) + 0.4 * norm.cdf(-5.0, -5.0, 3.0)
    assert np.mean(draws < -5.0) == pytest.approx(below, abs=0.003)


class RandomTargetPolicyStub:
    n_params = 0
    params = np.zeros(0)
    discrete = False

    def sample(self, states, rng):
        return np.zeros((len(states), 2))


def test_actuator_noise_is_validated():
    s = load_scenario("humanoid_2dof_noisy")
    s.actions.actuator_noise[0].weight = 0.5
    with pytest.raises(ScenarioError, match="sum to"):
        s.validate("test")
    s = load_scenario("humanoid_2dof_noisy")
    s.actions.actuator_noise[1].std = -1.0
    with pytest.raises(ScenarioError, match="std"):
        s.validate("test")


def test_recorded_actions_are_the_policys_and_commands_carry_the_noise(env2):
    policy = RandomTargetPolicy(env2)
    ep, info = env2.rollout_with_info(
        policy,
        6,
        40,
        np.random.default_rng(3),
        initial_state_sampler=FunctionSampler(env2.sample_uniform_state),
    )
    a = ep.actions
    low, high = env2.action_low, env2.action_high
    assert np.all((a >= low - 1e-12) & (a <= high + 1e-12))
    q = ep.states[:, :-1, :2]
    inside = np.all(np.abs(a - q) <= math.radians(5.0) + 1e-12, axis=-1)
    at_edge = np.any((np.isclose(a, low)) | np.isclose(a, high), axis=-1)
    assert np.all(inside | at_edge)  # U[q - 5 deg, q + 5 deg], clipped into the box
    # Commands = clip(action + noise): away from the box edges the difference is the noise.
    interior = np.all((a > low + 0.4) & (a < high - 0.4), axis=-1)
    noise = np.degrees(info.commands - a)[interior]
    assert noise.size > 200
    assert noise.mean() == pytest.approx(-2.0, abs=0.6)
    assert noise.std() == pytest.approx(math.sqrt(15.0), abs=0.6)


def test_observation_reward_equals_the_engines_reward(env2):
    for sampler, policy in (
        (FunctionSampler(env2.sample_uniform_state), RandomTargetPolicy(env2)),
        (None, env2.linear_policy(np.random.default_rng(0).standard_normal(8))),
    ):
        ep = env2.rollout(policy, 3, 30, np.random.default_rng(1), initial_state_sampler=sampler)
        r = env2.reward(*_transitions(ep)).reshape(ep.rewards.shape)
        np.testing.assert_allclose(r, ep.rewards, rtol=0, atol=1e-12)


def test_observation_reward_nine_joints_equals_the_engines_reward():
    env9 = make_env("humanoid_9dof_noisy")
    ep = env9.rollout(
        RandomTargetPolicy(env9),
        2,
        20,
        np.random.default_rng(2),
        initial_state_sampler=FunctionSampler(env9.sample_uniform_state),
    )
    r = env9.reward(*_transitions(ep)).reshape(ep.rewards.shape)
    np.testing.assert_allclose(r, ep.rewards, rtol=0, atol=1e-12)
    assert env9.state_low.shape == (18,) and np.all(np.isinf(env9.state_low[9:]))


def test_uniform_start_states_and_same_seed_same_rollouts(env2):
    rng = np.random.default_rng(0)
    xs = np.array([env2.sample_uniform_state(rng) for _ in range(200)])
    obs = env2.observe(xs)
    assert np.all((obs[:, :2] >= env2.action_low) & (obs[:, :2] <= env2.action_high))
    assert np.all(obs[:, 2:] == 0.0)
    assert (
        obs[:, 0].min() < env2.action_low[0] + 0.2 and obs[:, 0].max() > env2.action_high[0] - 0.2
    )
    kw = dict(initial_state_sampler=FunctionSampler(env2.sample_uniform_state))
    a = env2.rollout(RandomTargetPolicy(env2), 3, 20, np.random.default_rng(5), **kw)
    b = env2.rollout(RandomTargetPolicy(env2), 3, 20, np.random.default_rng(5), **kw)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    with pytest.raises(ValueError, match="plant states of 4"):
        env2.rollout(
            RandomTargetPolicy(env2),
            1,
            5,
            rng,
            initial_state_sampler=FunctionSampler(lambda r: np.zeros(3)),
        )


def test_model_env_of_the_task_and_m_pgpe_on_a_collected_budget(env2):
    rng = np.random.default_rng(0)
    real = env2.rollout(
        RandomTargetPolicy(env2),
        4,
        25,
        rng,
        initial_state_sampler=FunctionSampler(env2.sample_uniform_state),
    )
    X, Y = collect_transitions(real)
    model = GaussianProcessModel(max_train_samples=60, max_iter=20, random_state=0)
    policy = env2.linear_policy()
    prior = GaussianPrior(np.zeros(8), np.ones(8))
    seen = []
    result = m_pgpe(
        env2,
        model,
        policy,
        prior,
        budget_episodes=4,
        n_iterations=3,
        n_artificial=10,
        n_baseline=10,
        horizon=25,
        gamma=0.9,
        learning_rate=0.1,
        rng=np.random.default_rng(1),
        test_episodes=2,
        real_episodes=real,
        model_env=env2.model_env,
        test_every=2,
        callback=lambda step: seen.append((step.iteration, step.test_return is not None)),
    )
    assert result.model.x_train_.shape == (60, 6)
    np.testing.assert_array_equal(result.test_iterations, [0, 2, 3])
    assert result.test_returns.shape == (3,) and np.all(np.isfinite(result.test_returns))
    assert seen == [(0, False), (1, True), (2, True)]
    assert result.real_episodes is real
    # The task's model env starts where the task starts and keeps angles at the stops.
    sim = env2.model_env(result.model)
    episodes = sim.rollout(policy, 5, 10, np.random.default_rng(2), param_sampler=prior)
    np.testing.assert_allclose(episodes.states[:, 0], env2.sample_initial_states(5, rng))
    assert np.all(episodes.states[..., :2] >= env2.state_low[:2] - 1e-12)
    with pytest.raises(ValueError, match="budget_episodes"):
        m_pgpe(
            env2,
            model,
            policy,
            prior,
            budget_episodes=5,
            n_iterations=1,
            horizon=25,
            gamma=0.9,
            learning_rate=0.1,
            rng=rng,
            real_episodes=real,
        )
    assert X.shape == (100, 6) and Y.shape == (100, 4)


def test_gp_subset_of_data_and_bad_values():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (300, 2))
    Y = np.sin(2 * X[:, :1]) + 0.1 * rng.standard_normal((300, 1))
    gp = GaussianProcessModel(max_train_samples=80, random_state=0).fit(X, Y)
    assert gp.x_train_.shape == (80, 2)
    mean, _ = gp.predict(X)
    assert np.sqrt(np.mean((mean - np.sin(2 * X[:, :1])) ** 2)) < 0.1
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="max_train_samples"):
            GaussianProcessModel(max_train_samples=bad).fit(X, Y)


def test_fig10_9_collection_option(tmp_path):
    import statrl_drake.experiments.fig10_9 as fig

    from statrl_drake.runner import run_experiment

    with pytest.raises(ValueError, match="collection"):
        fig.Config(collection="bogus")
    result = run_experiment(
        "fig10_9",
        quick=True,
        out_dir=tmp_path,
        progress=False,
        overrides={"collection": "policy", "methods": "m_pgpe_lscde"},
    )
    s = result.summary["m_pgpe_lscde"]
    assert len(s["curve_mean"]) == len(s["x"]) and np.all(np.isfinite(s["curve_mean"]))
    assert len(s["model_return_mean"]) == len(s["x"]) - 1


def test_uniform_start_speeds_cover_their_box_and_keep_the_angles(env2):
    xs = np.array(
        [env2.sample_uniform_state(np.random.default_rng(i), speed=40.0) for i in range(300)]
    )
    rest = np.array([env2.sample_uniform_state(np.random.default_rng(i)) for i in range(300)])
    obs, obs_rest = env2.observe(xs), env2.observe(rest)
    np.testing.assert_array_equal(obs[:, :2], obs_rest[:, :2])  # angles drawn first
    assert np.all(np.abs(obs[:, 2:]) <= 40.0)
    assert obs[:, 2:].min() < -36 and obs[:, 2:].max() > 36
    per_joint = env2.sample_uniform_state(np.random.default_rng(1), speed=[0.0, 5.0])
    assert env2.observe(per_joint[None])[0, 2] == 0.0
    with pytest.raises(ValueError, match="speed"):
        env2.sample_uniform_state(np.random.default_rng(0), speed=-1.0)


def test_fig10_9_hypothesis_options_and_claims(tmp_path):
    """Each option of the data-scheme study runs, and the summary tests the book's claims
    on paired final returns."""
    import statrl_drake.experiments.fig10_9 as fig

    from statrl_drake.runner import run_experiment

    for field, bad in (("lscde_widths", "both"), ("model_units", "furlongs")):
        with pytest.raises(ValueError, match=field):
            fig.Config(**{field: bad})
    result = run_experiment(
        "fig10_9",
        quick=True,
        n_trials=2,
        out_dir=tmp_path,
        progress=False,
        overrides={
            "start_speed": 40.0,
            "prior_scale": 0.1,
            "target_window": 60.0,
            "lscde_widths": "separate",
            "model_units": "degrees",
        },
    )
    s = result.summary
    assert [c["claim"] for c in s["claims"]] == [c[2] for c in fig.CLAIMS]
    for c in s["claims"] + list(s["improvement"].values()):
        assert c["n_runs"] == 2 and c["verdict"] in (
            "supported",
            "contradicted",
            "not significant",
        )
    lscde = [t["m_pgpe_lscde"] for t in result.trials]
    assert all(t["sigma_y"] > 0 for t in lscde)


def test_fig10_9_drake_rollout_gives_the_numpy_trial():
    """The quick fig10_9 trial is the same whether M-PGPE's artificial trajectories run in
    numpy or through the learned model as a Drake plant."""
    import dataclasses

    import statrl_drake.experiments.fig10_9 as fig

    config = dataclasses.replace(fig.Config().quick(), methods=("m_pgpe_lscde",))
    with pytest.raises(ValueError, match="rollout"):
        dataclasses.replace(config, rollout="ray")
    a = fig.run_trial(config, 11)["m_pgpe_lscde"]
    b = fig.run_trial(dataclasses.replace(config, rollout="drake"), 11)["m_pgpe_lscde"]
    for key in ("test_return", "model_return", "final"):
        assert a[key] == b[key]


def test_humanoid_trials_report_every_update():
    import dataclasses

    import statrl_drake.experiments.fig10_8 as f8
    import statrl_drake.experiments.fig10_9 as f9

    seen = []
    config = f9.Config().quick()
    plain = f9.run_trial(config, 3)
    reported = f9.run_trial(config, 3, progress=lambda done, total: seen.append((done, total)))
    for m in plain:  # reporting does not change the trial (but for its wall time)
        plain[m].pop("seconds", None), reported[m].pop("seconds", None)
    assert reported == plain
    total = 2 * config.n_iterations + (config.budget // config.iw_k) * config.updates_per_batch
    assert [d for d, _ in seen] == list(range(1, total + 1)) and {t for _, t in seen} == {total}
    seen.clear()
    c8 = dataclasses.replace(f8.Config().quick())
    f8.run_trial(c8, 0, progress=lambda done, total: seen.append((done, total)))
    total = sum((c8.budget // k) * c8.updates_per_batch for k in c8.schedules)
    assert [d for d, _ in seen] == list(range(1, total + 1))
