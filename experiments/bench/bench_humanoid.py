"""Benchmarks of the CB-i humanoid tasks:
``python -m statrl_drake.experiments.bench.bench_humanoid [--quick]``.

Prints

1. episodes per second of ``humanoid_2dof`` and ``humanoid_9dof`` (T = 100) under linear
   policies ``a = theta^T s``: theta = 0 (the robot settles and rests: the cheapest case)
   and theta drawn from the book's initial PGPE prior (mean ~ N(0, 1), standard deviation 1,
   §9.3.3.1), whose violent motions keep the joints against their stops (the costliest);
2. where an episode's time goes: the share spent in Python (cProfile: the policy's decisions
   and the engine's bookkeeping) and the engine against a bare ``Simulator.AdvanceTo`` of
   the same plant with constant targets;
3. the plant and integrator choice for the 9-joint robot: time per episode and the worst and
   median joint-angle error after one control period, against an accurate continuous
   reference, for continuous RK3 (error-controlled), the discrete plant with the PD
   damping in the joints (the scenarios' choice) at several steps, the discrete plant with
   the PD damping in the controller, and Drake's own implicit PD controllers (SAP);
4. the projected single-core time of a full Fig. 9.9 trial: 400 iterations of N = 3
   episodes of the 9-joint task, with 50 test episodes every iteration or every 10.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from statrl_drake.drake.humanoid import JOINTS, HumanoidReach
from statrl_drake.drake.scenario import Scenario, load_scenario
from statrl_drake.drake.tasks import make_env
from statrl_drake.rollout import FunctionSampler


@dataclass
class BenchConfig:
    """What to run."""

    episodes: int = 20
    """Episodes per timing."""
    repeats: int = 3
    """Timings are the best of this many runs."""
    accuracy_samples: int = 40
    """(state, target) pairs for the one-step accuracy table."""


def best_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def initial_prior_sampler(n_params: int, seed: int = 0, scale: float = 1.0):
    """The book's initial PGPE prior: theta ~ N(eta, 1), eta ~ N(0, 1) drawn once."""
    eta = np.random.default_rng(seed).normal(size=n_params)

    def sample(rng: np.random.Generator) -> np.ndarray:
        return scale * (eta + rng.normal(size=n_params))

    return FunctionSampler(sample)


def policies(env: HumanoidReach):
    n = env.linear_policy().n_params
    return {
        "theta = 0": None,
        "initial prior": initial_prior_sampler(n),
    }


def time_episodes(env: HumanoidReach, sampler, n: int, repeats: int) -> float:
    """Best wall time [s] per episode of ``n`` episodes of the scenario's horizon."""
    policy = env.linear_policy()
    env.rollout(policy, 1, 2, np.random.default_rng(0), param_sampler=sampler)  # build
    total = best_time(
        lambda: env.rollout(policy, n, None, np.random.default_rng(1), param_sampler=sampler),
        repeats,
    )
    return total / n


# ----------------------------------------------------------------- 1. speed
def bench_speed(cfg: BenchConfig) -> dict[str, float]:
    print("1. episodes per second (T = 100, control period 0.05 s, linear policy)")
    rates = {}
    for name in ("humanoid_2dof", "humanoid_9dof"):
        env = make_env(name)
        for label, sampler in policies(env).items():
            seconds = time_episodes(env, sampler, cfg.episodes, cfg.repeats)
            rates[name, label] = seconds
            print(
                f"   {name:14s} {label:20s} {1 / seconds:7.1f} ep/s  ({1e3 * seconds:6.1f} "
                f"ms/episode)"
            )
    return {f"{k[0]}/{k[1]}": v for k, v in rates.items()}


# ------------------------------------------------------------ 2. where time goes
def bench_breakdown(cfg: BenchConfig) -> None:
    print("2. where an episode's time goes (initial-prior policies)")
    for name in ("humanoid_2dof", "humanoid_9dof"):
        env = make_env(name)
        sampler = policies(env)["initial prior"]
        policy = env.linear_policy()
        env.rollout(policy, 1, 2, np.random.default_rng(0), param_sampler=sampler)
        profile = cProfile.Profile()
        start = time.perf_counter()
        profile.enable()
        env.rollout(policy, cfg.episodes, None, np.random.default_rng(1), param_sampler=sampler)
        profile.disable()
        wall = time.perf_counter() - start
        stats = pstats.Stats(profile)
        advance = sum(
            v[2]
            for k, v in stats.stats.items()
            if k[2].endswith("AdvanceTo}") or "AdvanceTo" in k[2]
        )
        everything = sum(v[2] for v in stats.stats.values())
        python = everything - advance
        decide = sum(v[3] for k, v in stats.stats.items() if k[2] == "_decide")
        # Bare simulation: constant targets at the start pose, the same plant and actuation.
        x0 = env.sample_initial_plant_state(np.random.default_rng(0))
        command = env.observe(x0)[: env.action_dim]
        ticks = [k * env.control_period for k in range(1, env.horizon + 1)]
        env.simulate_constant(command, x0, ticks[:1])
        bare_one = best_time(
            lambda env=env, c=command, x=x0, t=ticks[-1:]: env.simulate_constant(c, x, t),
            cfg.repeats,
        )
        bare_steps = best_time(
            lambda env=env, c=command, x=x0, t=ticks: env.simulate_constant(c, x, t), cfg.repeats
        )
        rest = time_episodes(env, None, cfg.episodes, cfg.repeats)
        n = cfg.episodes
        print(
            f"   {name:14s} {1e3 * wall / n:6.1f} ms/episode under cProfile: C++ AdvanceTo "
            f"{100 * advance / everything:4.1f}% (the policy's decisions called from it "
            f"{100 * decide / everything:4.1f}% of all), Python outside it "
            f"{100 * python / everything:4.1f}%"
        )
        print(
            f"   {'':14s} constant targets: bare one AdvanceTo {1e3 * bare_one:5.1f} ms, one "
            f"AdvanceTo per control step {1e3 * bare_steps:5.1f} ms, engine (theta = 0) "
            f"{1e3 * rest:5.1f} ms (overhead {100 * (rest / bare_steps - 1):4.0f}%)"
        )


# ------------------------------------------------------ 3. integrator choice
def _variant(time_step: float, pd_damping: str, scheme: str = "runge_kutta3", accuracy=1e-3):
    s = load_scenario("humanoid_9dof")
    s.plant.time_step = time_step
    s.plant.pd_damping = pd_damping
    s.simulator.integration_scheme = scheme
    s.simulator.accuracy = accuracy
    s.simulator.max_step_size = 0.01 if time_step == 0 else 0.05
    return s


class SapPd:
    """The 9-joint robot with Drake's own PD-controlled actuators (implicit in SAP)."""

    def __init__(self, scenario: Scenario, time_step: float) -> None:
        from pydrake.multibody.parsing import Parser

        from statrl_drake.drake.scenario import package_map

        builder = DiagramBuilder()
        config = MultibodyPlantConfig(time_step=time_step, use_sampled_output_ports=False)
        self.plant, _ = AddMultibodyPlant(config, builder)
        parser = Parser(self.plant)
        parser.package_map().AddMap(package_map())
        parser.AddModels(
            parser.package_map().ResolveUrl("package://statrl_drake_models/cbi_upper_body.urdf")
        )
        for act in scenario.actuators:
            actuator = self.plant.AddJointActuator(act.joint, self.plant.GetJointByName(act.joint))
            actuator.set_controller_gains(PdControllerGains(p=act.pd.kp, d=act.pd.kd))
        self.plant.Finalize()
        n = len(scenario.actuators)
        # Desired state [q_d; v_d] in actuator order: the actuators were added in the
        # scenario's order, so the targets map straight in, with zero target velocities.
        self.source = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        to_state = builder.AddSystem(MatrixGain(np.vstack([np.eye(n), np.zeros((n, n))])))
        builder.Connect(self.source.get_output_port(), to_state.get_input_port())
        robot = self.plant.GetModelInstanceByName("cbi_upper_body")
        builder.Connect(to_state.get_output_port(), self.plant.get_desired_state_input_port(robot))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        builder.Connect(zero.get_output_port(), self.plant.get_actuation_input_port())
        self.simulator = Simulator(builder.Build())
        self.order = [a.joint for a in scenario.actuators]

    def simulate(self, command, x0, duration: float) -> np.ndarray:
        context = self.simulator.get_mutable_context()
        context.SetTime(0.0)
        self.source.get_mutable_source_value(
            self.source.GetMyMutableContextFromRoot(context)
        ).SetFromVector(command)
        self.plant.SetPositionsAndVelocities(self.plant.GetMyMutableContextFromRoot(context), x0)
        self.simulator.Initialize()
        self.simulator.AdvanceTo(duration)
        return self.plant.GetPositionsAndVelocities(self.plant.GetMyContextFromRoot(context))


def _samples(env: HumanoidReach, n: int):
    """Random states inside the action box with moderate speeds, targets 0.3 rad away."""
    rng = np.random.default_rng(0)
    low = np.asarray(env.scenario.actions.low)
    high = np.asarray(env.scenario.actions.high)
    states, commands = [], []
    for _ in range(n):
        q = rng.uniform(low, high)
        x = np.zeros(18)
        for k, joint in enumerate(JOINTS):
            x[env.plant_handle.position_index[joint]] = q[k]
            x[env.plant_handle.velocity_index[joint]] = rng.normal()
        states.append(x)
        commands.append(np.clip(q + rng.normal(0.0, 0.3, 9), low, high))
    return states, commands


def bench_integrators(cfg: BenchConfig) -> None:
    print(
        "3. 9-joint plant and integrator: ms per episode (initial prior) and joint-angle "
        "error after one 0.05 s step (40 random states and targets vs RK3 at accuracy 1e-9)"
    )
    reference = HumanoidReach(_variant(0.0, "controller", "runge_kutta3", 1e-9))
    period = reference.control_period
    states, commands = _samples(reference, cfg.accuracy_samples)
    truth = [
        reference.simulate_constant(u, x, period) for x, u in zip(states, commands, strict=True)
    ]
    sampler = initial_prior_sampler(162)
    rows = [
        ("continuous RK3, accuracy 1e-3, PD in controller", _variant(0.0, "controller")),
        ("continuous RK3, accuracy 1e-3, D as joint damping", _variant(0.0, "joint")),
        ("discrete 10 ms, D as joint damping (scenario)", _variant(0.01, "joint")),
        ("discrete 5 ms, D as joint damping", _variant(0.005, "joint")),
        ("discrete 2 ms, D as joint damping", _variant(0.002, "joint")),
        ("discrete 1 ms, PD in controller", _variant(0.001, "controller")),
        ("discrete 10 ms, PD in controller", _variant(0.01, "controller")),
    ]
    n = max(2, cfg.episodes // 4)
    for label, scenario in rows:
        env = HumanoidReach(scenario)
        errors = _errors(
            [env.simulate_constant(u, x, period) for x, u in zip(states, commands, strict=True)],
            truth,
        )
        try:
            seconds = f"{1e3 * time_episodes(env, sampler, n, 1):8.1f}"
        except RuntimeError:
            seconds = "  failed"
        print(f"   {label:52s} {seconds} ms/ep   error max {errors[0]:.1e}, median {errors[1]:.1e}")
    x0 = reference.sample_initial_plant_state(np.random.default_rng(0))
    start = np.array([x0[reference.plant_handle.position_index[j]] for j in JOINTS])
    for time_step in (0.01, 0.005):
        sap = SapPd(reference.scenario, time_step)
        stepped = [sap.simulate(u, x, period) for x, u in zip(states, commands, strict=True)]
        errors = _errors(stepped, truth)
        seconds = best_time(lambda sap=sap: sap.simulate(start, x0, 100 * period), 1)
        label = f"discrete {1e3 * time_step:.0f} ms, Drake's PD actuators (SAP), at rest"
        print(
            f"   {label:52s} {1e3 * seconds:8.1f} ms/ep   error max {errors[0]:.1e}, "
            f"median {errors[1]:.1e}"
        )
    motion = np.abs(np.array(truth)[:, :9] - np.array(states)[:, :9])
    print(f"   (the median joint moves {np.median(motion):.2f} rad in one step)")


def _errors(states, truth) -> tuple[float, float]:
    e = np.abs(np.array(states)[:, :9] - np.array(truth)[:, :9]).max(axis=1)
    return float(e.max()), float(np.median(e))


# --------------------------------------------------------------- 4. projection
def bench_projection(seconds: dict[str, float]) -> None:
    violent = seconds["humanoid_9dof/initial prior"]
    resting = seconds["humanoid_9dof/theta = 0"]
    print("4. projected single-core time of one Fig. 9.9 trial (400 iterations, N = 3)")
    for label, test_every in (("50 test episodes every iteration", 1), ("every 10", 10)):
        episodes = 400 * 3 + (400 // test_every) * 50
        print(
            f"   {label:34s} {episodes:6d} episodes: {episodes * violent / 60:5.1f} min if every "
            f"episode is as violent as the initial prior's, {episodes * resting / 60:5.1f} "
            f"min if all are calm"
        )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes and repeats")
    args = parser.parse_args(argv)
    cfg = BenchConfig(episodes=4, repeats=1, accuracy_samples=8) if args.quick else BenchConfig()
    seconds = bench_speed(cfg)
    bench_breakdown(cfg)
    bench_integrators(cfg)
    bench_projection(seconds)


if __name__ == "__main__":
    main()
