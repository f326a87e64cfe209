"""PETS from MBRL-Lib on ``pets_compare``'s tasks and protocol, run from its own environment.

The outside line of :mod:`statrl_drake.experiments.pets_compare`: MBRL-Lib's own PETS
pieces (``mbrl.models.GaussianMLP`` ensemble of probabilistic networks with learned
variance, ``OneDTransitionRewardModel`` with input normalisation and delta targets,
``ModelTrainer``, ``ModelEnv`` and the ``TrajectoryOptimizerAgent`` with its
``CEMOptimizer``), configured as MBRL-Lib's published cart-pole run
(``examples/conf/overrides/pets_cartpole.yaml``, ``algorithm/pets.yaml``,
``dynamics_model/gaussian_mlp_ensemble.yaml`` of mbrl 0.2.0), except where said:

- an ensemble of **5** networks, all of them used, with **TS-infinity** propagation
  (``propagation_method="fixed_model"``: each particle keeps one member for the whole
  planning horizon); MBRL-Lib's file has 7 networks, 5 elites and ``random_model`` (TS-1).
  ``--members 7 --elites 5 --propagation random_model`` gives the file's setting;
- 4 layers of 200 SiLU units, learning rate 7.5e-4, weight decay 3e-5, batch 256, 25
  epochs per training, no validation split (the file's values);
- CEM: population 350, 5 iterations, horizon 15, elite ratio 0.1, alpha 0.1, 20 particles
  (the file's values), the mean of the elites as the plan;
- the model is retrained after every real episode (MBRL-Lib: every 50 steps), as every
  method of ``pets_compare`` learns between episodes;
- rewards are the task's known reward ``r(s, a, s')`` (MBRL-Lib's ``learned_rewards:
  false``; the reward function gets the current observation too, which the humanoid's
  control cost needs), and model draws go through the task's state box and angle wrap, the
  conventions the kernel models are rolled out under.

The real loop, the start states and the records are ``pets_compare``'s own
(:func:`~statrl_drake.experiments.pets_compare.learning_run` with a PETS learner), so each
run is paired with the kernel methods' run of the same seed. The output is one line per
seed in ``OUT/<task>.jsonl`` (returns, cumulative CPU seconds, held-out log-likelihood of
each episode's transitions under the ensemble's mixture of its members' Gaussians, steps,
the PETS settings), and ``OUT/cartpole_pets.html``, a Meshcat recording of one more
cart-pole episode after the first seed's run.

Install (a separate venv; MBRL-Lib is not a dependency of the package, see
``experiments/bench/README.md``)::

    python3.11 -m venv /work/pets-venv
    /work/pets-venv/bin/pip install "torch==2.13.0+cpu" omegaconf hydra-core termcolor tqdm
    /work/pets-venv/bin/pip install --no-deps mbrl==0.2.0
    echo "import site; site.addsitedir('/work/main/.venv/lib/python3.11/site-packages')" \\
        > /work/pets-venv/lib/python3.11/site-packages/zz_statrl_project.pth

Run (from the repository root)::

    /work/pets-venv/bin/python experiments/bench/pets_peer.py --tasks cartpole --trials 10 \\
        --out pets_peer [--set population=100 ...]

then ``statrl run pets_compare`` from the same directory reads ``pets_peer/``. The
``--set`` overrides are those of ``statrl run --set`` for ``pets_compare``'s Config, and
must be the same for both, so the protocols match (checked per line).
"""

from __future__ import annotations

import argparse
import copy
import json
import pathlib
import sys
import time

import numpy as np

# ------------------------------------------------------------------ the PETS settings
PETS_DEFAULTS = {
    "members": 5,
    "elites": 5,
    "propagation": "fixed_model",
    "num_layers": 4,
    "hid_size": 200,
    "model_lr": 7.5e-4,
    "model_wd": 3e-5,
    "model_batch_size": 256,
    "num_epochs_train_model": 25,
    "population": 350,
    "cem_iterations": 5,
    "planning_horizon": 15,
    "elite_ratio": 0.1,
    "alpha": 0.1,
    "particles": 20,
}


def _imports():
    try:
        import mbrl.models  # noqa: F401
        import mbrl.planning  # noqa: F401
        import mbrl.util.common  # noqa: F401
        import omegaconf  # noqa: F401
        import torch  # noqa: F401
    except ImportError as err:
        sys.exit(f"pets_peer needs MBRL-Lib and torch in its own venv ({err}); see the docstring")


def pets_config(settings: dict, obs_dim: int, act_dim: int, low, high, seed: int):
    import omegaconf

    s = settings
    return omegaconf.OmegaConf.create(
        {
            "seed": seed,
            "device": "cpu",
            "dynamics_model": {
                "_target_": "mbrl.models.GaussianMLP",
                # hydra >= 1.1 instantiates nested configs; GaussianMLP instantiates its own
                "_recursive_": False,
                "device": "cpu",
                "num_layers": s["num_layers"],
                "in_size": obs_dim + act_dim,
                "out_size": obs_dim,
                "ensemble_size": s["members"],
                "hid_size": s["hid_size"],
                "deterministic": False,
                "propagation_method": s["propagation"],
                "learn_logvar_bounds": False,
                "activation_fn_cfg": {"_target_": "torch.nn.SiLU"},
            },
            "algorithm": {
                "learned_rewards": False,
                "target_is_delta": True,
                "normalize": True,
                "normalize_double_precision": True,
                "agent": {
                    "_target_": "mbrl.planning.TrajectoryOptimizerAgent",
                    "_recursive_": False,
                    "action_lb": list(map(float, low)),
                    "action_ub": list(map(float, high)),
                    "planning_horizon": s["planning_horizon"],
                    "replan_freq": 1,
                    "verbose": False,
                    "optimizer_cfg": {
                        "_target_": "mbrl.planning.CEMOptimizer",
                        "num_iterations": s["cem_iterations"],
                        "elite_ratio": s["elite_ratio"],
                        "population_size": s["population"],
                        "alpha": s["alpha"],
                        "lower_bound": "???",
                        "upper_bound": "???",
                        "return_mean_elites": True,
                        "device": "cpu",
                        "clipped_normal": False,
                    },
                },
            },
            "overrides": {
                "num_elites": s["elites"],
                "model_lr": s["model_lr"],
                "model_wd": s["model_wd"],
                "model_batch_size": s["model_batch_size"],
                "validation_ratio": 0.0,
                "num_epochs_train_model": s["num_epochs_train_model"],
                "patience": 25,
                "num_steps": 100_000,
            },
        }
    )


class _Spaces:
    """What ``mbrl.models.ModelEnv`` reads of a Gymnasium env: its two spaces."""

    def __init__(self, obs_dim: int, low, high) -> None:
        import gymnasium

        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64)
        self.action_space = gymnasium.spaces.Box(
            np.asarray(low), np.asarray(high), dtype=np.float64
        )


class _Projected:
    """MBRL-Lib's dynamics model with the task's conventions on its draws: next states into
    the task's state box, angles wrapped (what ``ModelEnv`` of this package does to every
    model's draws), and the current observation kept for the reward."""

    def __init__(self, model, box) -> None:
        self._model, self._box, self.current_obs = model, box, None

    def __getattr__(self, name):
        return getattr(self._model, name)

    def __len__(self):
        return len(self._model)

    def sample(self, act, model_state, deterministic=False, rng=None):
        import torch

        self.current_obs = model_state["obs"]
        nxt, rew, term, state = self._model.sample(act, model_state, deterministic, rng)
        fixed = np.asarray(nxt.cpu().numpy(), dtype=float)
        lo, hi = self._box.state_low, self._box.state_high
        if lo is not None or hi is not None:
            fixed = np.clip(fixed, lo, hi)
        if self._box.project is not None:
            fixed = self._box.project(fixed)
        nxt = torch.as_tensor(fixed, dtype=nxt.dtype)
        state = dict(state, obs=nxt)
        return nxt, rew, term, state


class _NoModel:
    def sample(self, X, rng):  # never called: only the box and projection are read
        raise RuntimeError("not a model")


class PETSLearner:
    """PETS in ``pets_compare``'s loop (its ``Learner`` interface)."""

    def __init__(self, task, settings: dict, seed: int) -> None:
        import mbrl.models
        import mbrl.planning
        import mbrl.util.common
        import torch

        torch.manual_seed(seed)  # MBRL-Lib's randperm and initialisation use the global RNG
        self.task, self.settings = task, settings
        ds = int(np.asarray(task.env.sample_initial_states(1, np.random.default_rng(0))).shape[-1])
        da = task.action_low.size
        cfg = pets_config(settings, ds, da, task.action_low, task.action_high, seed)
        self.cfg = cfg
        self.model = mbrl.util.common.create_one_dim_tr_model(cfg, (ds,), (da,))
        self.buffer = mbrl.util.common.create_replay_buffer(
            cfg, (ds,), (da,), rng=np.random.default_rng(seed),
            obs_type=np.double, action_type=np.double, reward_type=np.double,
        )  # fmt: skip
        self.trainer = mbrl.models.ModelTrainer(
            self.model, optim_lr=settings["model_lr"], weight_decay=settings["model_wd"]
        )
        self.dynamics = _Projected(self.model, task.model_env(_NoModel()))
        generator = torch.Generator().manual_seed(seed)
        self.model_env = mbrl.models.ModelEnv(
            _Spaces(ds, task.action_low, task.action_high), self.dynamics,
            self._termination, self._reward, generator=generator,
        )  # fmt: skip
        self.agent = mbrl.planning.create_trajectory_optim_agent_for_model(
            self.model_env, cfg.algorithm.agent, num_particles=settings["particles"]
        )
        self.n_added = 0
        self.acting_cpu = 0.0

    @staticmethod
    def _termination(act, next_obs):
        import torch

        return torch.zeros(next_obs.shape[0], 1, dtype=torch.bool)

    def _reward(self, act, next_obs):
        import torch

        s = self.dynamics.current_obs.cpu().numpy().astype(float)
        r = self.task.env.reward(s, act.cpu().numpy().astype(float),
                                 next_obs.cpu().numpy().astype(float))  # fmt: skip
        return torch.as_tensor(np.asarray(r, dtype=np.float32).reshape(-1, 1))

    def learn(self, real, last=None) -> None:
        import mbrl.util.common

        tr = real[self.n_added :].transitions()
        for s, a, r, s2 in zip(tr.states, tr.actions, tr.rewards, tr.next_states, strict=True):
            self.buffer.add(s, a, s2, float(r), False, False)
        self.n_added = real.n_episodes
        mbrl.util.common.train_model_and_save_model_and_data(
            self.model, self.trainer, self.cfg.overrides, self.buffer
        )

    def act(self):
        self.agent.reset()
        return _AgentPolicy(self), None

    def loglik(self, X, Y) -> float:
        """Mean log-density of ``s'`` under the equal mixture of the members' Gaussians."""
        import torch

        ds = Y.shape[1]
        with torch.no_grad():
            model_in = self.model._get_model_input(X[:, :ds], X[:, ds:])
            mean, logvar = self.model.model.forward(model_in.float(), use_propagation=False)
        target = torch.as_tensor(Y - X[:, :ds], dtype=torch.float64)
        mean, logvar = mean.double(), logvar.double()
        per = -0.5 * (np.log(2 * np.pi) + logvar + (target - mean) ** 2 / logvar.exp()).sum(-1)
        mix = torch.logsumexp(per, dim=0) - np.log(per.shape[0])
        return float(mix.mean())

    def final(self) -> dict:
        return {}


class _AgentPolicy:
    """The PETS agent as a policy of this package (``sample(states, rng)``, one row)."""

    stochastic = False
    discrete = False
    n_params = 0

    def __init__(self, learner: PETSLearner) -> None:
        self.learner = learner
        self.action_dim = learner.task.action_low.size

    @property
    def params(self):
        return np.zeros(0)

    @params.setter
    def params(self, value):
        if np.asarray(value).size:
            raise ValueError("the PETS agent has no parameters")

    def __deepcopy__(self, memo):  # a PolicySystem copies its policy: share the agent
        return self

    def sample(self, states, rng=None):
        s = np.atleast_2d(np.asarray(states, dtype=float))
        t0 = time.process_time()
        out = np.stack([np.asarray(self.learner.agent.act(row), dtype=float) for row in s])
        self.learner.acting_cpu += time.process_time() - t0
        return out.reshape(s.shape[0], self.action_dim)


# ------------------------------------------------------------------------- main
def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="cartpole", help="comma-separated pets_compare tasks")
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--first-trial", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0, help="root seed, as statrl run --seed")
    parser.add_argument("--out", default="pets_peer")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=JSON",
                        help="pets_compare Config override (as statrl run --set)")  # fmt: skip
    parser.add_argument("--pets", action="append", default=[], metavar="KEY=JSON",
                        help=f"PETS setting override, keys {sorted(PETS_DEFAULTS)}")  # fmt: skip
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args(argv)
    _imports()
    import torch
    from threadpoolctl import threadpool_limits

    from statrl_drake.experiments import pets_compare as pc
    from statrl_drake.runner import trial_seeds

    torch.set_num_threads(1)
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        overrides[key] = json.loads(value)
    config = pc.Config(**overrides)
    settings = dict(PETS_DEFAULTS)
    for item in args.pets:
        key, _, value = item.partition("=")
        if key not in settings:
            sys.exit(f"unknown PETS setting {key!r}; known: {sorted(settings)}")
        settings[key] = json.loads(value)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = trial_seeds(args.seed, args.first_trial + args.trials)[args.first_trial :]
    for name in args.tasks.split(","):
        task = pc.make_task(name, int(config.horizons[name]))
        for i, seed in enumerate(seeds):
            t0 = time.time()
            learner = PETSLearner(
                task, settings, pc.method_seed(seed, pc.TASKS.index(name), "pets")
            )
            with threadpool_limits(1):
                record, real, last = pc.learning_loop(task, learner, config, seed)
            line = {"seed": seed, "protocol": pc.protocol_key(config, name),
                    "pets_config": settings, **record}  # fmt: skip
            with open(out / f"{name}.jsonl", "a") as fh:
                fh.write(json.dumps(line) + "\n")
            print(f"{name} trial {args.first_trial + i} seed {seed}: final return "
                  f"{record['returns'][-1]:.3f}, CPU {record['cpu'][-1]:.1f} s, "
                  f"wall {time.time() - t0:.0f} s", flush=True)  # fmt: skip
            if name == "cartpole" and i == 0 and args.first_trial == 0 and not args.no_record:
                from statrl_drake.drake import record as record_html

                learner.learn(real, last)
                policy, _ = learner.act()
                record_html(task.env, copy.deepcopy(policy), out / "cartpole_pets.html",
                            seed=0, horizon=task.horizon)  # fmt: skip


if __name__ == "__main__":
    main()
