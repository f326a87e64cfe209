"""Every run's summary records the machine it ran on: CPU, BLAS builds and the versions."""

from __future__ import annotations

import json

from statrl_drake import machine, runner


def test_machine_info_names_the_cpu_the_blas_kernels_and_the_versions():
    info = machine.machine_info()
    assert info["cpu"] and info["python"] and info["numpy"] and info["scipy"]
    assert info["blas"], "numpy and scipy each load an OpenBLAS"
    for blas in info["blas"]:
        assert blas["library"].startswith("openblas") and blas["architecture"]
    json.dumps(info)  # JSON-ready


def test_a_runs_summary_records_the_machine(tmp_path):
    result = runner.run_experiment("fig1_8", quick=True, out_dir=tmp_path / "run", progress=False)
    stored = json.loads(result.summary_path.read_text())["meta"]["machine"]
    assert stored == json.loads(json.dumps(machine.machine_info()))
