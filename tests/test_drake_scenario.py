"""Scenario files: the three tasks load; bad files fail at load time naming the field."""

from pathlib import Path

import pytest

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.scenario import ScenarioError, load_scenario, systems_dir

TASKS = ("cartpole", "mountain_car", "acrobot")


@pytest.mark.parametrize("name", TASKS)
def test_task_scenarios_load(name):
    s = load_scenario(systems_dir() / f"{name}.yaml")
    assert s.name == name
    assert s.control_period == pytest.approx(0.1)
    assert s.n_actions == 3
    assert s.action_dim == 1
    assert s.source.startswith("Sugiyama (2015)")


def test_book_numbers_in_the_scenarios():
    cart = load_scenario("cartpole")
    assert [v[0] for v in cart.actions.values] == [50.0, -50.0, 0.0]
    assert cart.plant.gravity[2] == -9.8
    car = load_scenario("mountain_car")
    assert [v[0] for v in car.actions.values] == [0.2, -0.2, 0.0]
    assert car.plant.params == {"mass": 0.2, "friction": 0.3, "gravity": 9.8}
    acro = load_scenario("acrobot")
    assert [v[0] for v in acro.actions.values] == [50.0, 0.0, -50.0]
    assert [a.joint for a in acro.actuators] == ["elbow"]  # the shoulder is passive


def _write_variant(tmp_path: Path, name: str, old: str, new: str) -> Path:
    text = (systems_dir() / f"{name}.yaml").read_text()
    assert old in text, f"test setup: {old!r} not in {name}.yaml"
    path = tmp_path / f"bad_{name}.yaml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("horizon: 100", "horizn: 100", "horizon"),  # misspelt key -> unknown field
        (
            "values: [[50.0], [-50.0], [0.0]]",
            "values: [[50.0], [-50.0, 1.0], [0.0]]",
            "actions.values[1]",
        ),
        ("cartpole.urdf", "no_such_robot.urdf", "plant.directives[0].add_model.file"),
        ("wrap: zero_to_two_pi", "wrap: modulo", "observation[0].wrap"),
        ("control_period: 0.1", "control_period: -0.1", "control_period"),
        ("position: [0.0, 6.283185307179586]", "position: [6.3, 0.0]", "initial_state[0].position"),
        ("  name: cos_angle", "  name: ''", "reward.name"),
    ],
)
def test_bad_scenario_names_the_field(tmp_path, old, new, field):
    path = _write_variant(tmp_path, "cartpole", old, new)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert str(path) in message
    assert field.split("[")[0] in message
    if "[" in field:
        assert field in message


def test_unknown_nested_field_has_its_path(tmp_path):
    path = _write_variant(tmp_path, "cartpole", "wrap: zero_to_two_pi", "wrapp: zero_to_two_pi")
    with pytest.raises(ScenarioError, match=r"observation\[0\]\.wrapp"):
        load_scenario(path)


def test_unknown_joint_fails_when_the_plant_is_built(tmp_path):
    path = _write_variant(tmp_path, "cartpole", "- joint: cart_slider\n", "- joint: cart_slidr\n")
    with pytest.raises(ScenarioError, match=r"actuators\[0\]\.joint: unknown joint 'cart_slidr'"):
        DrakeEnv(path)
    path = _write_variant(
        tmp_path, "acrobot", "{joint: elbow, quantity: velocity", "{joint: knee, quantity: velocity"
    )
    with pytest.raises(ScenarioError, match=r"observation\[3\]\.joint: unknown joint 'knee'"):
        DrakeEnv(path)


def test_missing_scenario_file():
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("/nonexistent/robot.yaml")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("no_such_task")


PD_YAML = """
name: pd_link
plant:
  directives:
  - add_model:
      name: pd_link
      file: package://statrl_drake_models/pd_link.urdf
actuators:
- joint: hinge
  pd: {kp: KP, kd: 2.0}
observation:
- {joint: hinge, quantity: position, units: deg}
actions:
  values: [[0.0], [0.5]]
initial_state:
- {joint: hinge}
reward: {name: cos_angle}
"""


def test_pd_gains_load_and_are_checked(tmp_path):
    path = tmp_path / "pd_link.yaml"
    path.write_text(PD_YAML.replace("KP", "50.0"))
    s = load_scenario(path)
    assert s.actuators[0].pd.kp == 50.0 and s.actuators[0].pd.kd == 2.0
    env = DrakeEnv(path)
    assert env.observe([0.5, 0.0])[0] == pytest.approx(0.5 * 180 / 3.141592653589793)
    path.write_text(PD_YAML.replace("KP", "-1.0"))
    with pytest.raises(ScenarioError, match=r"actuators\[0\]\.pd\.kp"):
        load_scenario(path)


def test_unknown_task_name():
    from statrl_drake.drake.tasks import make_env

    with pytest.raises(ValueError, match="unknown Drake task 'pendubot'"):
        make_env("pendubot")


def test_a_bare_task_name_is_the_shipped_scenario_even_beside_a_folder_of_that_name(
    tmp_path, monkeypatch
):
    (tmp_path / "cartpole").mkdir()  # e.g. an output folder named after the task
    monkeypatch.chdir(tmp_path)
    assert load_scenario("cartpole").name == "cartpole"
