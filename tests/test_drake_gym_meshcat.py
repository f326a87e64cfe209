"""The Gymnasium bridge passes check_env; the Meshcat recording is offline HTML on no port."""

import socket

import numpy as np
import pytest

from statrl_drake.drake.meshcat import embedded_commands, external_script_urls, record
from statrl_drake.drake.tasks import TASKS, make_env
from statrl_drake.model_based import UniformBoxPolicy
from statrl_drake.policies import UniformPolicy

gymnasium = pytest.importorskip("gymnasium")


def _random_policy(env):
    if env.discrete:
        return UniformPolicy(env.n_actions)
    return UniformBoxPolicy(env.action_low, env.action_high)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
@pytest.mark.parametrize("name", list(TASKS))
def test_gym_env_passes_check_env(name):
    """Every registered task: check_env passes (its only remarks are the unbounded velocity
    entries), with the task's action space; a task whose class says it has no control loop
    is refused with that reason."""
    from gymnasium.utils.env_checker import check_env

    from statrl_drake.drake.gym import make_gym_env
    from statrl_drake.drake.registry import RobotTask

    cls = TASKS[name]
    if issubclass(cls, RobotTask) and not cls.gym_control_loop:
        with pytest.raises(ValueError, match="no Gymnasium control loop"):
            make_gym_env(name)
        return
    env = make_gym_env(name, max_episode_steps=None)
    check_env(env, skip_render_check=True)
    task = make_env(name)
    if task.discrete:
        assert env.action_space == gymnasium.spaces.Discrete(task.n_actions)
    else:
        assert env.action_space.shape == (task.action_dim,)


def test_gym_episode_matches_the_rollout_reward_and_truncates():
    from statrl_drake.drake.gym import make_gym_env

    env = make_gym_env("cartpole")
    obs, info = env.reset(seed=5)
    assert info == {}
    assert obs.shape == (2,) and 0.0 <= obs[0] < 2 * np.pi
    steps = 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(0)
        steps += 1
        assert reward == pytest.approx(np.cos(obs[0]))
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 100
    again, _ = env.reset(seed=5)
    first, _ = env.reset(seed=6)
    assert np.array_equal(make_gym_env("cartpole").reset(seed=5)[0], again)
    assert not np.array_equal(first, again)


def test_gym_rejects_an_action_outside_the_set():
    from statrl_drake.drake.gym import make_gym_env

    env = make_gym_env("mountain_car")
    env.reset(seed=0)
    with pytest.raises((ValueError, RuntimeError), match="outside the action set"):
        env.step(7)


def _open_ports(ports) -> set[int]:
    found = set()
    for port in ports:
        with socket.socket() as s:
            s.settimeout(0.2)
            if s.connect_ex(("127.0.0.1", port)) == 0:
                found.add(port)
    return found


@pytest.mark.parametrize("name", list(TASKS))
def test_meshcat_recording_is_self_contained_and_leaves_no_port(tmp_path, name):
    ports = range(7000, 7020)
    before = _open_ports(ports)
    env = make_env(name)
    horizon = min(20, env.horizon)
    path = record(env, _random_policy(env), tmp_path / f"{name}.html", seed=0, horizon=horizon)
    html = path.read_text()
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert external_script_urls(html) == []
    commands = embedded_commands(html)
    animations = [c for c in commands if b"set_animation" in c]
    assert len(animations) == 1
    assert len(animations[0]) > 1000  # keyframes of the control steps, not an empty clip
    assert _open_ports(ports) <= before


def test_external_script_detector_finds_remote_code():
    page = '<script src="https://cdn.example.org/three.js"></script><script type="module">'
    page += 'import * as T from "https://unpkg.com/x.js";</script>'
    assert external_script_urls(page) == [
        "https://cdn.example.org/three.js",
        "https://unpkg.com/x.js",
    ]
    assert external_script_urls('<script src="data:text/javascript,1"></script>') == []


def test_a_cartpole_recording_keeps_the_cart_in_view_and_scrolls_the_track(tmp_path):
    msgpack = pytest.importorskip("msgpack")
    path = record(make_env("cartpole"), UniformPolicy(3), tmp_path / "c.html", seed=1, horizon=40)
    (animation,) = [c for c in embedded_commands(path.read_text()) if b"set_animation" in c]
    tracks = {
        a["path"]: a["clip"]["tracks"][0]["keys"]
        for a in msgpack.unpackb(animation, strict_map_key=False)["animations"]
    }
    cart = [key["value"][0] for key in tracks["/drake/visualizer/cartpole/cart"]]
    ticks = [key["value"][0] for key in tracks["/track/ticks"]]
    assert cart == [0.0] * len(cart)  # drawn in place (it travels metres in 4 s)
    assert len(ticks) == len(cart) and all(abs(x) < 0.5 for x in ticks)
    assert max(ticks) - min(ticks) > 0.05  # the track moves under it
