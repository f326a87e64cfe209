"""Benchmarks of the Drake machinery:
``python -m statrl_drake.experiments.bench.bench_drake [--quick] [--only SECTION ...]``.

Prints

1. episodes per second of each Drake task, next to the batched book equations
   (``statrl_drake.envs.classic.BookPendulum`` / ``BookMountainCar``) for the same N and T;
2. the rollout engine's overhead over a bare ``Simulator.AdvanceTo`` of the same plant and
   actuation with a constant command (target: under 50%), both in one run: the best CPU
   time of each, the three timed in turn (one ``AdvanceTo`` per episode, one per control
   step, the engine), and the engine's cost per decision over the stepped bare run; then,
   for the acrobot, what limits it (section ``floor``): the same diagram with a Python
   LeafSystem whose periodic update only sets a constant command, then also evaluates its
   state input, then also with the engine's state logger, against the engine split into
   its Python decision callback, its step-budget monitor and the rest;
3. the speed and one-step accuracy of integrator choices for the cart-pole and acrobot
   (continuous RK3 with error control vs discrete MultibodyPlant steps);
4. PD controller implementations on one joint: MatrixGain (used), Drake's PidController,
   and a Python LeafSystem;
5. throughput of a 2-process :class:`~statrl_drake.drake.pool.RolloutPool` against 1
   process (target: above 1.7x on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.controllers import PidController
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource

from statrl_drake.drake.env import DrakeEnv, add_plant
from statrl_drake.drake.pool import RolloutPool
from statrl_drake.drake.scenario import Scenario, load_scenario
from statrl_drake.drake.systems import add_actuation
from statrl_drake.envs.classic import BookMountainCar, BookPendulum
from statrl_drake.policies import DiscretePolicy, UniformPolicy


@dataclass
class BenchConfig:
    """What to run."""

    episodes: int = 20
    """Episodes per timing (each task runs its scenario horizon)."""
    pool_episodes: int = 40
    """Episodes per process-pool timing."""
    repeats: int = 3
    """Timings are the best of this many runs."""


class ConstantAction(DiscretePolicy):
    """Always action ``index``: the engine with the same dynamics as a constant command."""

    n_params = 0

    def __init__(self, n_actions: int, index: int) -> None:
        self.n_actions, self.index = n_actions, index

    @property
    def params(self) -> np.ndarray:
        return np.zeros(0)

    @params.setter
    def params(self, value) -> None:
        pass

    def probabilities(self, states: np.ndarray) -> np.ndarray:
        p = np.zeros((np.atleast_2d(states).shape[0], self.n_actions))
        p[:, self.index] = 1.0
        return p


def best_time(fn: Callable[[], object], repeats: int, clock=time.perf_counter) -> float:
    times = []
    for _ in range(repeats):
        start = clock()
        fn()
        times.append(clock() - start)
    return min(times)


def time_rollout(env, policy, n: int, horizon: int | None, repeats: int) -> float:
    """Best wall time of ``env.rollout(policy, n, horizon, default_rng(0))``."""
    return best_time(lambda: env.rollout(policy, n, horizon, np.random.default_rng(0)), repeats)


# ----------------------------------------------------------------- 1. speed
def bench_tasks(cfg: BenchConfig) -> None:
    print("1. episodes per second (uniform random policy)")
    book = {"cartpole": BookPendulum(), "mountain_car": BookMountainCar()}
    for name in ("cartpole", "mountain_car", "acrobot"):
        env = DrakeEnv(name)
        policy = UniformPolicy(3)
        env.rollout(policy, 1, 2, np.random.default_rng(0))  # build the diagram
        n, t = cfg.episodes, env.horizon
        drake_s = time_rollout(env, policy, n, t, cfg.repeats)
        line = (
            f"   {name:13s} Drake {n / drake_s:8.1f} ep/s ({1e3 * drake_s / (n * t):.3f} ms/step)"
        )
        if name in book:
            book_s = time_rollout(book[name], policy, n, t, cfg.repeats)
            line += f"   book equations (batched numpy) {n / book_s:9.1f} ep/s"
            line += f"   ratio {drake_s / book_s:6.1f}x"
        print(line + f"   [N={n}, T={t}]")


# --------------------------------------------------------------- 2. overhead
def bare_run(env: DrakeEnv, command, x0s, horizon: int, stepped: bool) -> Callable[[], None]:
    """Bare AdvanceTo of plant + actuation with a constant command, from the same states.

    ``stepped``: stop at every control instant (``AdvanceTo(k * period)``), as any agent
    loop must; otherwise one ``AdvanceTo(T * period)`` per episode.
    """
    period = env.control_period
    ticks = [horizon * period] if not stepped else [k * period for k in range(1, horizon + 1)]

    def run():
        for x0 in x0s:
            env.simulate_constant(command, x0, ticks)

    return run


def bench_overhead(cfg: BenchConfig) -> None:
    """Engine and bare simulation timed in turn, ``repeats`` rounds, best CPU time of each
    (CPU time of this process: other jobs on a shared machine inflate wall time, not it)."""
    print(
        "2. engine overhead over a bare Simulator.AdvanceTo (constant command, same plant; "
        "best CPU time of each, measured in turn)"
    )
    for name in ("cartpole", "mountain_car", "acrobot"):
        env = DrakeEnv(name)
        n, t = cfg.episodes, env.horizon
        index = 2 if name != "acrobot" else 1  # the zero action
        command = env.action_values[index]
        rng = np.random.default_rng(0)
        x0s = [env.sample_initial_plant_state(rng) for _ in range(n)]
        env.simulate_constant(command, x0s[0], [env.control_period])
        constant = ConstantAction(3, index)
        env.rollout(constant, 1, 2, np.random.default_rng(0))
        runs = {
            "bare": bare_run(env, command, x0s, t, False),
            "stepped": bare_run(env, command, x0s, t, True),
            "engine": lambda env=env, constant=constant, n=n, t=t: env.rollout(
                constant, n, t, np.random.default_rng(0)
            ),
        }
        best = {k: np.inf for k in runs}
        for _ in range(cfg.repeats):
            for key, run in runs.items():
                best[key] = min(best[key], best_time(run, 1, time.process_time))
        bare, stepped, engine = best["bare"], best["stepped"], best["engine"]
        print(
            f"   {name:13s} engine {1e3 * engine / n:7.2f} ms/ep   bare: one AdvanceTo "
            f"{1e3 * bare / n:7.2f} ms/ep (overhead {100 * (engine / bare - 1):5.1f}%), "
            f"AdvanceTo per control step {1e3 * stepped / n:7.2f} ms/ep "
            f"(overhead {100 * (engine / stepped - 1):5.1f}%)   "
            f"engine cost per decision {1e6 * (engine - stepped) / (n * t):5.1f} us   "
            f"[N={n}, T={t}; target: overhead under 50%]"
        )


class _TrivialDecider(LeafSystem):
    """A periodic Python discrete update that sets a constant command (optionally after
    evaluating its state input): the least any per-decision Python event costs."""

    def __init__(self, nx: int, command: np.ndarray, period: float, evaluate: bool) -> None:
        super().__init__()
        self.command, self.evaluate = np.asarray(command, dtype=float), evaluate
        self.state_input = self.DeclareVectorInputPort("state", nx)
        self.index = self.DeclareDiscreteState(self.command.size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("command", self.index)

    def _update(self, context, discrete_state) -> None:
        if self.evaluate:
            self.state_input.Eval(context)
        discrete_state.set_value(self.index, self.command)


def _trivial_run(env: DrakeEnv, command, x0s, horizon: int, evaluate: bool, log: bool):
    from pydrake.systems.primitives import VectorLogSink

    from statrl_drake.drake.diagram import COMMAND_INPUT, add_task
    from statrl_drake.drake.env import fresh_integrator

    builder = DiagramBuilder()
    parts = add_task(builder, env, COMMAND_INPUT)
    nx, period = parts.handle.n_state, env.control_period
    decider = builder.AddSystem(_TrivialDecider(nx, command, period, evaluate))
    builder.Connect(parts.handle.state_port, decider.get_input_port())
    builder.Connect(decider.get_output_port(), parts.driver.get_input_port())
    if log:
        logger = builder.AddSystem(VectorLogSink(nx, period))
        builder.Connect(parts.handle.state_port, logger.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    ApplySimulatorConfig(env.scenario.simulator, simulator)
    context = simulator.get_mutable_context()

    def run():
        for x0 in x0s:
            diagram.SetDefaultContext(context)
            context.SetTime(0.0)
            parts.handle.set_state(context, x0)
            fresh_integrator(simulator, env.scenario)
            simulator.Initialize()
            simulator.AdvanceTo(horizon * period)

    return run


def bench_floor(cfg: BenchConfig) -> None:
    """What bounds the engine's overhead on the acrobot: a trivial Python event per decision
    against the engine's own parts (best CPU time of each, measured in turn)."""
    import dataclasses

    print(
        "2b. acrobot: the floor of a per-decision Python event and the engine's parts "
        "(best CPU time of each, measured in turn)"
    )
    env = DrakeEnv("acrobot")
    n, t = cfg.episodes, env.horizon
    command = env.action_values[1]
    rng = np.random.default_rng(0)
    x0s = [env.sample_initial_plant_state(rng) for _ in range(n)]
    env.simulate_constant(command, x0s[0], [env.control_period])
    constant = ConstantAction(3, 1)
    env.rollout(constant, 1, 2, np.random.default_rng(0))
    built = env._built[int(constant.n_params)]
    system_type = type(built.policy_system)
    decide, spent = system_type._decide_plain_choice, [0.0]

    def timed_decide(self, context, discrete_state):
        start = time.thread_time()
        decide(self, context, discrete_state)
        spent[0] += time.thread_time() - start

    def engine():
        env.rollout(constant, n, t, np.random.default_rng(0))

    def engine_timed():
        spent[0] = 0.0
        system_type._decide_plain_choice = timed_decide
        try:
            engine()
        finally:
            system_type._decide_plain_choice = decide

    def engine_without_monitor():
        env._built[int(constant.n_params)] = dataclasses.replace(built, budget=None)
        built.simulator.clear_monitor()
        try:
            engine()
        finally:
            env._built[int(constant.n_params)] = built
            built.simulator.set_monitor(built.budget)

    runs = {
        "bare, one AdvanceTo": bare_run(env, command, x0s, t, False),
        "bare, AdvanceTo per control step": bare_run(env, command, x0s, t, True),
        "Python event: constant command": _trivial_run(env, command, x0s, t, False, False),
        "  + evaluate the state input": _trivial_run(env, command, x0s, t, True, False),
        "  + the state logger": _trivial_run(env, command, x0s, t, True, True),
        "engine without the step-budget monitor": engine_without_monitor,
        "engine": engine,
    }
    best = {k: np.inf for k in runs}
    decide_best = np.inf
    for _ in range(max(3, cfg.repeats)):
        for key, run in runs.items():
            best[key] = min(best[key], best_time(run, 1, time.process_time))
        engine_timed()
        decide_best = min(decide_best, spent[0])
    bare, stepped = best["bare, one AdvanceTo"], best["bare, AdvanceTo per control step"]
    for key, seconds in best.items():
        print(
            f"   {key:40s} {1e3 * seconds / n:7.2f} ms/ep   over one AdvanceTo "
            f"{100 * (seconds / bare - 1):6.1f}%   over stepped "
            f"{100 * (seconds / stepped - 1):6.1f}%"
        )
    print(
        f"   engine's Python decision callback (policy sample, observation, checks, record): "
        f"{1e3 * decide_best / n:.2f} ms/ep, {1e6 * decide_best / (n * t):.1f} us a decision "
        f"(thread CPU time, timer included)   [N={n}, T={t}]"
    )


# ------------------------------------------------------- 3. integrator choice
def _variant(name: str, time_step: float, scheme: str, accuracy: float) -> Scenario:
    s = load_scenario(name)
    s.plant.time_step = time_step
    s.simulator.integration_scheme = scheme
    s.simulator.accuracy = accuracy
    return s


def bench_integrators(cfg: BenchConfig) -> None:
    print("3. integrators: time for N episodes and worst state error after one 0.1 s step")
    for name in ("cartpole", "acrobot"):
        reference = DrakeEnv(_variant(name, 0.0, "runge_kutta5", 1e-10))
        _, info = reference.rollout_with_info(UniformPolicy(3), 2, 40, np.random.default_rng(1))
        x = info.states[:, :-1].reshape(-1, info.states.shape[-1])[::4]
        u = info.commands.reshape(-1, info.commands.shape[-1])[::4]
        y = info.states[:, 1:].reshape(-1, info.states.shape[-1])[::4]
        used = load_scenario(name).simulator.accuracy
        for label, args in (
            (f"continuous RK3, accuracy {used:.0e} (scenario)", (0.0, "runge_kutta3", used)),
            ("continuous RK3, accuracy 1e-4", (0.0, "runge_kutta3", 1e-4)),
            ("continuous RK3, accuracy 1e-6", (0.0, "runge_kutta3", 1e-6)),
            ("discrete plant, 1 ms", (1e-3, "runge_kutta3", 1e-4)),
            ("discrete plant, 5 ms", (5e-3, "runge_kutta3", 1e-4)),
        ):
            if label.endswith("1e-4") and used == 1e-4:
                continue
            env = DrakeEnv(_variant(name, *args))
            err = max(
                np.abs(env.simulate_constant(ui, xi, 0.1) - yi).max()
                for xi, ui, yi in zip(x, u, y, strict=True)
            )
            policy = UniformPolicy(3)
            env.rollout(policy, 1, 2, np.random.default_rng(0))
            n = max(2, cfg.episodes // 2)
            seconds = best_time(
                lambda env=env, policy=policy, n=n: env.rollout(
                    policy, n, None, np.random.default_rng(0)
                ),
                1,
            )
            print(f"   {name:9s} {label:38s} {1e3 * seconds / n:8.2f} ms/ep   error {err:.1e}")


# ------------------------------------------------------------------ 4. PD
class PythonPd(LeafSystem):
    """The PD law in Python: evaluated by the plant at every derivative evaluation."""

    def __init__(self, kp: float, kd: float, target: float) -> None:
        super().__init__()
        self.kp, self.kd, self.target = kp, kd, target
        self.DeclareVectorInputPort("state", 2)
        self.DeclareVectorOutputPort("torque", 1, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        q, v = self.get_input_port().Eval(context)
        output.SetAtIndex(0, self.kp * (self.target - q) - self.kd * v)


def _pd_scenario(time_step: float) -> Scenario:
    from pydrake.multibody.parsing import AddModel, ModelDirective

    from statrl_drake.drake.scenario import (
        ActionSpec,
        Actuator,
        ObservationEntry,
        PdGains,
        PlantSpec,
        RewardSpec,
    )

    directive = ModelDirective(
        add_model=AddModel(file="package://statrl_drake_models/pd_link.urdf", name="pd_link")
    )
    return Scenario(
        name="pd_link",
        plant=PlantSpec(directives=[directive], time_step=time_step),
        actuators=[Actuator(joint="hinge", pd=PdGains(kp=50.0, kd=2.0))],
        observation=[ObservationEntry(joint="hinge")],
        actions=ActionSpec(values=[[1.0]]),
        reward=RewardSpec(name="cos_angle"),
    )


def bench_pd(cfg: BenchConfig) -> None:
    print("4. PD on one joint (kp=50, kd=2, 10 s simulated): MatrixGain vs PidController vs Python")
    for time_step in (0.0, 1e-3):
        s = _pd_scenario(time_step)
        row = []
        for kind in ("MatrixGain", "PidController", "Python"):
            builder = DiagramBuilder()
            handle = add_plant(builder, s)
            if kind == "MatrixGain":
                source = builder.AddSystem(ConstantVectorSource([1.0]))
                actuation = add_actuation(
                    builder, handle.layout, source.get_output_port(), handle.state_port, 2
                )
            elif kind == "PidController":
                pid = builder.AddSystem(PidController([50.0], [0.0], [2.0]))
                target = builder.AddSystem(ConstantVectorSource([1.0, 0.0]))
                builder.Connect(handle.state_port, pid.get_input_port_estimated_state())
                builder.Connect(target.get_output_port(), pid.get_input_port_desired_state())
                actuation = pid.get_output_port_control()
            else:
                pd = builder.AddSystem(PythonPd(50.0, 2.0, 1.0))
                builder.Connect(handle.state_port, pd.get_input_port())
                actuation = pd.get_output_port()
            builder.Connect(actuation, handle.actuation_port)
            simulator = Simulator(builder.Build())
            ApplySimulatorConfig(s.simulator, simulator)

            def run(simulator=simulator):
                simulator.get_mutable_context().SetTime(0.0)
                simulator.Initialize()
                simulator.AdvanceTo(10.0)

            row.append(f"{kind} {1e3 * best_time(run, cfg.repeats):7.1f} ms")
        plant = "continuous RK3" if time_step == 0 else "discrete 1 ms "
        print(f"   {plant}  " + "   ".join(row))


# ----------------------------------------------------------------- 5. pool
def _timed_chunk(policy, seeds, horizon):
    """Run in a pool worker: its share of the episodes, with its own CPU time."""
    from statrl_drake.drake import pool as pool_module

    start = time.process_time()
    episodes = pool_module._worker_rollout(policy, seeds, horizon, None)
    return episodes, time.process_time() - start


def _pool_run(pool: RolloutPool, policy, n: int) -> tuple[float, float]:
    """Wall time of ``n`` episodes split over the pool, and the workers' summed CPU time."""
    seeds = np.random.default_rng(0).integers(0, 2**63 - 1, size=n)
    start = time.perf_counter()
    futures = [
        pool._executor.submit(_timed_chunk, policy, chunk, None)
        for chunk in np.array_split(seeds, pool.n_workers)
    ]
    cpu = sum(f.result()[1] for f in futures)
    return time.perf_counter() - start, cpu


def bench_pool(cfg: BenchConfig) -> None:
    cores = os.cpu_count()
    print(f"5. process pool (cartpole, {cfg.pool_episodes} episodes, {cores} cores)")
    policy = UniformPolicy(3)
    rates = {}
    for workers in (1, 2):
        with RolloutPool("cartpole", n_workers=workers) as pool:
            pool.rollout(policy, 2 * workers, 5, np.random.default_rng(0))  # start workers
            time.sleep(1.0)  # let a late worker finish importing
            runs = [_pool_run(pool, policy, cfg.pool_episodes) for _ in range(cfg.repeats)]
        wall, cpu = min(runs)
        rates[workers] = cfg.pool_episodes / wall
        print(
            f"   {workers} worker(s): {rates[workers]:7.1f} ep/s   worker CPU / wall = "
            f"{cpu / wall:.2f} cores actually obtained"
        )
    print(f"   speed-up 2 vs 1: {rates[2] / rates[1]:.2f}x")
    serial = DrakeEnv("cartpole").rollout(policy, 6, 20, np.random.default_rng(3))
    with RolloutPool("cartpole", n_workers=2) as pool:
        pooled = pool.rollout(policy, 6, 20, np.random.default_rng(3))
    print(f"   pooled episodes identical to serial: {np.array_equal(serial.states, pooled.states)}")


SECTIONS = {
    "tasks": bench_tasks,
    "overhead": bench_overhead,
    "floor": bench_floor,
    "integrators": bench_integrators,
    "pd": bench_pd,
    "pool": bench_pool,
}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes and repeats")
    parser.add_argument(
        "--only",
        choices=sorted(SECTIONS),
        action="append",
        help="run only these sections (repeatable); all by default",
    )
    parser.add_argument("--repeats", type=int, help="timings are the best of this many runs")
    args = parser.parse_args(argv)
    cfg = BenchConfig(episodes=4, pool_episodes=8, repeats=1) if args.quick else BenchConfig()
    if args.repeats is not None:
        cfg.repeats = args.repeats
    for name, section in SECTIONS.items():
        if not args.only or name in args.only:
            section(cfg)


if __name__ == "__main__":
    main()
