"""A campaign on a Ray cluster of two nodes: trials spread over both, and the stored results
are the serial run's.

The cluster is :class:`ray.cluster_utils.Cluster` on this machine: a head node and a second
raylet, one CPU each, both bound to 127.0.0.1. The experiment is this module itself (the
workers import it by name from ``tests/``): each trial draws from its seed, does a little
numpy work, and writes the id of the node it ran on to a side file, outside its result.
Starting two raylets takes tens of seconds on a loaded machine, hence ``slow``.
"""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import time

import numpy as np
import pytest

from statrl_drake import experiments, runner

TESTS_DIR = pathlib.Path(__file__).resolve().parent

NAME = "two_node_toy"
REPRODUCES = "Nothing: trials that say which Ray node ran them"


@dataclasses.dataclass
class Config:
    """Trials of a short least-squares fit; ``node_log`` collects the nodes."""

    n_trials: int = 8
    n_rows: int = 200
    sleep: float = 0.5
    node_log: str = ""

    def quick(self) -> Config:
        return dataclasses.replace(self, n_trials=2)


def run_trial(config: Config, seed: int, progress=None) -> dict:
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(config.n_rows, 3))
    y = x @ np.array([1.0, -2.0, 0.5]) + 0.1 * rng.normal(size=config.n_rows)
    coef = np.linalg.lstsq(x, y, rcond=None)[0]
    time.sleep(config.sleep)  # long enough for the tasks to overlap and spill to node 2
    if config.node_log:
        import ray

        node = ray.get_runtime_context().get_node_id() if ray.is_initialized() else "local"
        with open(config.node_log, "a") as handle:
            handle.write(f"{seed} {node}\n")
    return {"coef": coef, "residual": float(np.sum((x @ coef - y) ** 2))}


def summarize(config: Config, trials: list[dict]) -> dict:
    return {"mean_residual": float(np.mean([t["residual"] for t in trials]))}


def plot(config: Config, trials: list[dict], summary: dict, out_dir: pathlib.Path) -> list:
    return []


@pytest.fixture(scope="module")
def two_nodes():
    with pytest.MonkeyPatch.context() as patch:
        # every address stays 127.0.0.1: with Ray's "cluster" mode off, "localhost" is not
        # resolved to the machine's outward address (set before Ray reads it at import; the
        # constant too, for a Ray another test imported first)
        patch.setenv("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        ray = pytest.importorskip("ray")
        from ray._private import ray_constants
        from ray.cluster_utils import Cluster

        patch.setattr(ray_constants, "ENABLE_RAY_CLUSTER", False)
        patch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        path = os.environ.get("PYTHONPATH")
        patch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(TESTS_DIR), path])))
        patch.delenv("RAY_ADDRESS", raising=False)
        node = {"num_cpus": 1, "node_ip_address": "127.0.0.1", "object_store_memory": 80 << 20}
        cluster = Cluster(initialize_head=True, head_node_args=dict(node, include_dashboard=False))
        try:
            cluster.add_node(**node)
            cluster.wait_for_nodes()
            yield cluster
        finally:
            if ray.is_initialized():
                ray.shutdown()
            cluster.shutdown()


@pytest.mark.slow
def test_a_campaign_spreads_over_two_nodes_and_stores_the_serial_result(two_nodes, tmp_path):
    experiments.register(NAME, __name__)
    try:
        log = tmp_path / "nodes.txt"
        overrides = {"node_log": str(log)}
        serial = runner.run_experiment(
            NAME, out_dir=tmp_path / "serial", progress=False,
            overrides={"node_log": str(tmp_path / "serial.txt")},
        )  # fmt: skip
        spread = runner.run_experiment(
            NAME, out_dir=tmp_path / "ray", progress=False, backend="ray",
            address=two_nodes.address, overrides=overrides,
        )  # fmt: skip
    finally:
        experiments.unregister(NAME)
    nodes = {line.split()[1] for line in log.read_text().splitlines()}
    assert len(nodes) == 2, f"all 8 trials ran on {nodes}"
    assert len(log.read_text().splitlines()) == 8

    def records(result):
        lines = [json.loads(line) for line in result.trials_path.read_text().splitlines()]
        return sorted(({k: v for k, v in r.items() if k != "seconds"} for r in lines),
                      key=lambda r: r["index"])  # fmt: skip

    serial_records, ray_records = records(serial), records(spread)
    assert [r["result"] for r in ray_records] == [r["result"] for r in serial_records]
    assert [r["seed"] for r in ray_records] == [r["seed"] for r in serial_records]
    assert spread.summary["mean_residual"] == serial.summary["mean_residual"]
