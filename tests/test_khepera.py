"""The Khepera robot of §3.3.2: sensors, motion, collisions, the SOM graph, Gymnasium."""

import math

import numpy as np
import pytest

from statrl_drake.drake.khepera import KheperaNavigation, sensor_reading
from statrl_drake.drake.scenario import ScenarioError, load_scenario, systems_dir
from statrl_drake.features.graph import GeodesicGaussianKernel, GraphNotConnectedError
from statrl_drake.policies import UniformPolicy


@pytest.fixture(scope="module")
def quiet():
    """The training arena without sensor or wheel noise."""
    return KheperaNavigation("khepera_train", sensor_noise=False, wheel_noise=False)


def _facing_east_wall(task, gap: float, yaw: float = 0.0) -> np.ndarray:
    """A pose facing the east wall (x = +0.4) with its rim ``gap`` from it, at y = 0."""
    half = task.arena.size[0] / 2
    return np.array([half - task.robot.body_radius - gap, 0.0, yaw])


def test_sensor_reads_1023_touching_and_0_in_open_space(quiet):
    rng = np.random.default_rng(0)
    # Turned by -10 deg, sensor s3 (+10 deg) looks straight at the wall its origin touches.
    touching = quiet.sense(_facing_east_wall(quiet, 0.0, yaw=math.radians(-10)), rng)
    assert touching[2] == 1023 and 0 < touching[3] < 1023
    open_space = quiet.sense(np.array([0.0, 0.0, 0.3]), rng)  # the arena's empty middle
    assert np.all(open_space == 0)


def test_reading_falls_monotonically_with_distance(quiet):
    gaps = np.linspace(0.0, 0.06, 25)
    yaw = math.radians(-10)  # s3 looks straight at the wall
    front = np.array([quiet.sense(_facing_east_wall(quiet, g, yaw))[2] for g in gaps])
    assert np.all(np.diff(front) <= 0)
    assert front[0] == 1023 and front[-1] == 0 and front[len(gaps) // 2] > 0
    spec = quiet.sensors
    d = np.linspace(0, 2 * spec.range, 50)
    assert np.all(np.diff(sensor_reading(d, spec)) <= 0)


def test_ray_distance_is_the_distance_along_the_ray(quiet):
    # The +45 deg sensor sees the wall at (gap + rim offset) / cos(45 deg) along its ray.
    gap = 0.01
    pose = _facing_east_wall(quiet, gap)
    d = quiet.ray_distances(pose)
    r = quiet.robot.body_radius
    expected_front = (gap + r - r * math.cos(math.radians(10))) / math.cos(math.radians(10))
    expected_45 = (gap + r - r * math.cos(math.radians(45))) / math.cos(math.radians(45))
    assert d[2] == pytest.approx(expected_front, abs=2e-4)
    assert d[1] == pytest.approx(expected_45, abs=2e-4)
    assert np.isinf(d[0]) and np.isinf(d[6])  # the left and back rays see nothing


def test_forward_moves_by_the_commanded_wheel_speed(quiet):
    pose = np.array([0.0, 0.0, 0.7])
    step = quiet.step(pose, 0, None)
    v = 10 * quiet.robot.pulse_length / 0.01  # 10 pulses per 10 ms
    dist = v * quiet.control_period
    assert not step.collided and step.reward == 1.0
    np.testing.assert_allclose(step.pose[:2], dist * np.array([math.cos(0.7), math.sin(0.7)]))
    assert step.pose[2] == pytest.approx(0.7)
    turn = quiet.step(pose, 2, None)  # left rotation, wheels (-5, +5)
    w = 2 * 5 * quiet.robot.pulse_length / 0.01 / quiet.robot.wheel_base
    np.testing.assert_allclose(turn.pose, [0.0, 0.0, 0.7 + w * quiet.control_period], atol=1e-12)
    assert turn.reward == 0.0


def test_collision_is_detected_rewarded_minus_2_and_the_robot_stays(quiet):
    pose = _facing_east_wall(quiet, 0.005)
    step = quiet.step(pose, 0, None)
    assert step.collided and step.reward == -2.0
    np.testing.assert_array_equal(step.pose, pose)
    assert quiet.collides(_facing_east_wall(quiet, -0.001))
    assert not quiet.collides(_facing_east_wall(quiet, 0.001))
    back = quiet.step(pose, 1, None)  # backing away is free
    assert not back.collided and back.reward == 0.0


def test_rollouts_are_deterministic_per_seed():
    task = KheperaNavigation("khepera_train")
    a = task.rollout(UniformPolicy(4), 3, 20, np.random.default_rng(5))
    b = task.rollout(UniformPolicy(4), 3, 20, np.random.default_rng(5))
    c = task.rollout(UniformPolicy(4), 3, 20, np.random.default_rng(6))
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.rewards, b.rewards)
    assert not np.array_equal(a.states, c.states)
    assert a.states.shape == (3, 21, 8) and np.all((a.states >= 0) & (a.states <= 1023))


def test_bad_scenario_values_name_the_field(tmp_path):
    text = (systems_dir() / "khepera_train.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("shape: cylinder", "shape: cone"))
    with pytest.raises(ScenarioError, match=r"plant\.arena\.obstacles\[2\]\.shape"):
        load_scenario(bad)
    bad.write_text(text.replace("start: [0.0, 0.0, 90.0]", "start: [0.2, -0.15, 0.0]"))
    with pytest.raises(ScenarioError, match=r"differential_drive\.start"):
        KheperaNavigation(bad)
    bad.write_text(text.replace("collision: -2.0", "colision: -2.0"))
    with pytest.raises(ScenarioError, match="reward.params"):
        KheperaNavigation(bad)
    bad.write_text(text.replace("  - [5.0, -5.0]\n", "  - [5.0]\n"))
    with pytest.raises(ScenarioError, match=r"actions\.values\[3\]"):
        load_scenario(bad)


def test_gymnasium_env_checker_passes():
    from gymnasium.utils.env_checker import check_env

    from statrl_drake.drake.gym import make_gym_env

    env = make_gym_env("khepera_test", fixed_start=True, terminate_on_collision=True)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    np.testing.assert_allclose(info["pose"], env.unwrapped.task.start_pose)
    steps = 0
    truncated = terminated = False
    while not (truncated or terminated):
        obs, reward, terminated, truncated, info = env.step(0)
        steps += 1
    assert reward in (1.0, -2.0) and (terminated == info["collided"])
    assert steps <= env.unwrapped.task.horizon


# ------------------------------------------------------------------ the SOM graph
@pytest.fixture(scope="module")
def small_graph():
    from statrl_drake.experiments import _khepera

    config = _khepera.KheperaConfig().quick()
    data = _khepera.collect(config, np.random.default_rng(0))
    graph, info = _khepera.som_graph(data, config, seed=1)
    return config, data, graph, info


def test_som_graph_is_connected_and_built_from_the_samples(small_graph):
    config, data, graph, info = small_graph
    assert graph.components()[0] == 1
    assert info["n_nodes"] + info["dead_units"] + info["dropped_nodes"] == info["som_nodes"]
    assert info["som_nodes"] == config.som_shape[0] * config.som_shape[1]
    # Edge weights are the Euclidean distances of their nodes.
    i, j = graph.adjacency.nonzero()
    w = np.asarray(graph.adjacency[i, j]).ravel()
    x = graph.coordinates
    np.testing.assert_allclose(w, np.linalg.norm(x[i] - x[j], axis=1))


def test_som_graph_that_falls_apart_says_why():
    import dataclasses

    from statrl_drake.experiments import _khepera

    config = dataclasses.replace(
        _khepera.KheperaConfig().quick(), n_series=4, series_length=3, som_shape=(5, 5)
    )
    data = _khepera.collect(config, np.random.default_rng(2))
    with pytest.raises(GraphNotConnectedError, match="components"):
        _khepera.som_graph(data, dataclasses.replace(config, min_component_fraction=1.0), seed=0)


def test_off_node_ggk_equals_on_node_ggk_at_a_node(small_graph):
    _, data, graph, _ = small_graph
    centers = np.arange(0, graph.n_nodes, 3)
    ggk = GeodesicGaussianKernel(graph, centers, sigma=1000.0, off_node="nearest")
    np.testing.assert_allclose(ggk(graph.coordinates), ggk.node_values, rtol=0, atol=1e-15)
    # Off the nodes: ED to the nearest node plus the geodesic distance from it.
    s = data.states[0, :5]
    idx, ed = graph.locate(s)
    sp = graph.shortest_paths(centers).T[idx]
    np.testing.assert_allclose(ggk(s), np.exp(-((ed[:, None] + sp) ** 2) / (2 * 1000.0**2)))


# ------------------------------------------------------------------ the experiments
def test_fig3_13_summary_has_the_documented_keys(tmp_path):
    from statrl_drake.runner import run_experiment

    result = run_experiment("fig3_13", quick=True, out_dir=tmp_path, progress=False)
    s = result.summary
    assert s["n_kernels"] == [10] and set(s["exploration"]) == {"ggk", "ogk"}
    assert all(len(v) == len(s["n_kernels"]) for v in s["exploration"].values())
    assert s["claims"][-1]["claim"].startswith("GGK explores more than OGK")


def test_fig3_15_records_both_policies_in_meshcat(tmp_path):
    from statrl_drake.drake.meshcat import embedded_commands
    from statrl_drake.runner import run_experiment

    result = run_experiment("fig3_15", quick=True, out_dir=tmp_path, progress=False)
    names = sorted(p.name for p in result.artifacts)
    assert names == ["fig3_16_ggk.html", "fig3_17_ogk.html"]
    for path in result.artifacts:
        commands = embedded_commands(path.read_text())
        assert any(b"set_animation" in c and b"khepera" in c for c in commands)
