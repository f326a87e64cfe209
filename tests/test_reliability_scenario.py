"""Bad scenario files: one ScenarioError naming the file and the field, at load or build."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.scenario import ScenarioError, load_scenario, systems_dir


def _variant(tmp_path: Path, old: str, new: str, name: str = "cartpole") -> Path:
    text = (systems_dir() / f"{name}.yaml").read_text()
    assert old in text, f"test setup: {old!r} not in {name}.yaml"
    path = tmp_path / f"bad_{name}.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


def _message(callable_, path: Path) -> str:
    with pytest.raises(ScenarioError) as info:
        callable_(path)
    message = str(info.value)
    assert str(path) in message, message
    return message


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("integration_scheme:", "integration_schem:", "simulator.integration_schem"),
        ("file: package:", "flie: package:", "plant.directives[0].add_model.flie"),
        ("horizon: 100", "horizon: 2.5", "horizon"),
        ("horizon: 100", "horizon: many", "horizon"),
        ("horizon: 100", "horizon: true", "horizon"),
        ("control_period: 0.1", "control_period: fast", "control_period"),
        ("accuracy: 1.0e-4", "accuracy: fast", "simulator.accuracy"),
        ("params: {observation_index: 0}", "params: {observation_index: zero}", "reward.params"),
        ("values: [[50.0], [-50.0], [0.0]]", "values: [[50.0], [fifty], [0.0]]", "actions.values"),
        ("name: cartpole\ndescription", "name: [cartpole]\ndescription", "name"),
    ],
)
def test_a_bad_value_or_a_nested_typo_names_the_field(tmp_path, old, new, field):
    message = _message(load_scenario, _variant(tmp_path, old, new))
    assert field in message, message


def test_a_float_written_without_a_dot_still_loads(tmp_path):
    path = _variant(tmp_path, "accuracy: 1.0e-4", "accuracy: 1e-4")
    assert load_scenario(path).simulator.accuracy == pytest.approx(1e-4)


@pytest.mark.parametrize("text", ["", "# only a comment\n", "\n\n"])
def test_an_empty_file_says_so(tmp_path, text):
    path = tmp_path / "empty.yaml"
    path.write_text(text)
    assert "is empty" in _message(load_scenario, path)


def test_an_unknown_reward_is_a_scenario_error_naming_the_file(tmp_path):
    path = _variant(tmp_path, "name: cos_angle", "name: cos_angel")
    message = _message(DrakeEnv, path)
    assert "reward.name" in message and "cos_angel" in message and "cos_angle" in message


def test_an_unknown_reward_parameter_fails_at_build_naming_it(tmp_path):
    path = _variant(tmp_path, "params: {observation_index: 0}", "params: {observation_indx: 0}")
    message = _message(DrakeEnv, path)
    assert "reward.params" in message and "observation_indx" in message


def test_a_humanoid_reward_is_known_to_a_plain_drake_env():
    env = DrakeEnv(systems_dir() / "humanoid_2dof.yaml")
    assert env.scenario.reward.name == "humanoid_reach"


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("- joint: cart_slider\n", "- joint: cart_slidr\n", "actuators[0].joint"),
        (
            "{joint: pole_hinge, quantity: velocity",
            "{joint: pole, quantity: velocity",
            "observation[1]",
        ),
        ("- joint: pole_hinge\n  position", "- joint: pole\n  position", "initial_state[0].joint"),
    ],
)
def test_joint_errors_name_the_file(tmp_path, old, new, field):
    message = _message(DrakeEnv, _variant(tmp_path, old, new))
    assert field in message, message


def test_mountain_car_plant_errors_name_the_file(tmp_path):
    path = _variant(tmp_path, "mass: 0.2", "mas: 0.2", name="mountain_car")
    assert "plant.params" in _message(DrakeEnv, path)


# ------------------------------------------------- values checked at load, not at rollout
@pytest.mark.parametrize(
    "old, new, field",
    [
        ("params: {observation_index: 0}", "params: {observation_index: 99}",
         "reward.params.observation_index"),
        ("params: {observation_index: 0}", "params: {observation_index: .nan}",
         "reward.params.observation_index"),
        ("params: {observation_index: 0}", "params: {observation_index: 0.5}",
         "reward.params.observation_index"),
        ("integration_scheme: runge_kutta3", "integration_scheme: bogus",
         "simulator.integration_scheme"),
        ("accuracy: 1.0e-4", "accuracy: .nan", "simulator.accuracy"),
        ("horizon: 100", "horizon: 100000000000000000000", "horizon"),
    ],
)  # fmt: skip
def test_a_value_that_would_fail_the_first_rollout_is_refused_at_load(tmp_path, old, new, field):
    message = _message(load_scenario, _variant(tmp_path, old, new))
    assert field in message, message


def test_the_horizon_bound_is_documented_and_enforced(tmp_path):
    from statrl_drake.drake.scenario import MAX_HORIZON

    ok = _variant(tmp_path, "horizon: 100", f"horizon: {MAX_HORIZON}")
    assert load_scenario(ok).horizon == MAX_HORIZON
    message = _message(
        load_scenario, _variant(tmp_path, "horizon: 100", f"horizon: {MAX_HORIZON + 1}")
    )
    assert f"maximum {MAX_HORIZON}" in message


_PENDULUM = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "pydrake_pendulum.yaml"


_ARM_LINK = '<link name="arm">'


def _pendulum_with(tmp_path: Path, old: str, new: str) -> Path:
    """The pydrake pendulum scenario on a copy of its URDF with ``old`` replaced by ``new``
    in the swinging link (``arm``)."""
    from statrl_drake.drake.scenario import resolve_model_file

    uri = "package://drake/examples/pendulum/Pendulum.urdf"
    urdf = resolve_model_file(uri).read_text()
    head, link, tail = urdf.partition(_ARM_LINK)
    assert link and old in tail, f"test setup: {old!r} not in the pendulum's arm link"
    model = tmp_path / "pendulum.urdf"
    model.write_text(head + link + tail.replace(old, new, 1))
    text = _PENDULUM.read_text()
    assert uri in text
    path = tmp_path / "bad_pendulum.yaml"
    path.write_text(text.replace(uri, f"file://{model}"))
    return path


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ('<mass value="0.5"/>', '<mass value="0"/>', "mass 0"),
        ('<mass value="0.5"/>', '<mass value="-1"/>', "mass"),
    ],
)
def test_a_moving_body_without_positive_mass_is_refused_when_the_plant_is_built(
    tmp_path, old, new, expected
):
    path = _pendulum_with(tmp_path, old, new)
    message = _message(DrakeEnv, path)
    assert expected in message and "plant.directives" in message, message


def test_a_physically_invalid_inertia_is_refused_when_the_plant_is_built(tmp_path):
    from statrl_drake.drake.scenario import resolve_model_file

    urdf = resolve_model_file("package://drake/examples/pendulum/Pendulum.urdf").read_text()
    start = urdf.index("<inertia ", urdf.index(_ARM_LINK))
    end = urdf.index("/>", start) + 2
    bad = '<inertia ixx="-1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
    path = _pendulum_with(tmp_path, urdf[start:end], bad)
    message = _message(DrakeEnv, path)
    assert "plant.directives" in message and ("inertia" in message or "mass" in message), message


# ----------------------------------------------------------------------- the fuzz test
def _mutations(rng, data):
    """One random mutation of parsed YAML ``data`` (in place): a leaf's type or value, a
    deleted key, deep nesting or a large size."""
    paths = []

    def walk(node, where):
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, value in items:
            paths.append((node, key))
            if isinstance(value, dict | list) and len(where) < 12:
                walk(value, where + (key,))

    walk(data, ())
    node, key = paths[rng.integers(len(paths))]
    deep = 0
    for _ in range(int(rng.integers(70, 200))):
        deep = [deep]
    choices = [
        float("nan"), float("inf"), -1, 0, 1e300, 10**30, -1e-300, "x", "", True, None, [], {},
        [0.0] * 20_000, deep, {"nested": {"a": [1, {"b": None}]}}, [[float("nan")]],
    ]  # fmt: skip
    if isinstance(node, dict) and rng.random() < 0.2:
        del node[key]
    else:
        node[key] = choices[rng.integers(len(choices))]


def test_random_mutations_of_every_real_scenario_give_only_scenario_errors(tmp_path):
    """A small seeded loop: every systems/*.yaml, mutated (types, NaN, nesting, sizes,
    deleted keys, truncated text), fed to load_scenario and to the class that runs it."""
    import yaml

    from statrl_drake.drake.registry import task_class

    rng = np.random.default_rng(29)
    files = sorted(systems_dir().glob("*.yaml"))
    outcomes = {"refused": 0, "accepted": 0}
    for round_ in range(2):
        for source in files:
            text = source.read_text()
            if round_ == 1:  # truncated text
                mutated = text[: int(rng.integers(1, len(text)))]
            else:
                data = yaml.safe_load(text)
                for _ in range(int(rng.integers(1, 3))):
                    _mutations(rng, data)
                mutated = yaml.safe_dump(data, width=10**6)
            path = tmp_path / f"{source.stem}_{round_}.yaml"
            path.write_text(mutated)
            try:
                scenario = load_scenario(path)
                # building every accepted one takes a minute: a seeded quarter of them
                if scenario.grid is None and rng.random() < 0.25:
                    task_class(scenario)(scenario)
                outcomes["accepted"] += 1
            except ScenarioError as err:
                assert str(path) in str(err) or source.stem in str(err), err
                outcomes["refused"] += 1
    assert outcomes["refused"] > outcomes["accepted"] > 0 or outcomes["refused"] > 0, outcomes
