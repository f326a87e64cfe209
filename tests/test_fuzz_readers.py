"""Random mutations of real files fed to every reader: only the package's own errors come out.

Real files first (a ``fig4_3 --quick`` run's ``config.json``, ``summary.json`` and
``trials.jsonl``; a saved policy with its features, a saved LSCDE with its generator, a saved
Episodes archive), then seeded mutations of each: a value replaced by one of another type,
NaN, infinity, a huge number or an empty container; a key or item deleted; a node nested
thousands deep; a node made large; the text cut short or a byte flipped; an array replaced
by one of another shape or dtype, or by a header that declares far more data than it holds.
Each mutated file goes to each reader that takes it (``load_run``, ``statrl show``,
``read_trials``, a resuming ``run_experiment``, ``io.load``, ``Episodes.load``), which
must return or raise its own error type (``RunDirError``, ``TrialsFileError``, the runner's
errors, ``ModelFileError``, ``EpisodesFileError``). The default tests take a seeded hundred
or so mutations of each file; the ``slow`` ones thousands, with other seeds. Scenario files
have their own fuzz test (``tests/test_reliability_scenario.py``).
"""

from __future__ import annotations

import io as pyio
import json
import pathlib
import shutil
import zipfile

import numpy as np
import pytest

from statrl_drake import io, runner, runs
from statrl_drake.cli import main
from statrl_drake.data import Episodes, EpisodesFileError
from statrl_drake.density import LSCDE
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.io import ModelFileError
from statrl_drake.policies import GibbsPolicy

TESTS_DIR = pathlib.Path(__file__).resolve().parent
RUNNER_ERRORS = (
    runner.ResumeMismatchError,
    runner.TrialsFileError,
    runner.OutputDirError,
    runner.ConfigError,
)

_WEIRD = [None, True, False, 0, -1, 1.5, -2.5, 10**30, 1e308, "", "x", [], {}, [None], {"a": 1}]
_NON_FINITE = ["NaN", "Infinity", "-Infinity", "1e999"]


# ------------------------------------------------------------------ mutations
def _nodes(value, path=()):
    """Every (path, node) of a JSON value, iteratively."""
    stack, found = [(path, value)], []
    while stack:
        where, node = stack.pop()
        found.append((where, node))
        if isinstance(node, dict):
            stack.extend((where + (key,), child) for key, child in node.items())
        elif isinstance(node, list):
            stack.extend((where + (i,), child) for i, child in enumerate(node))
    return found


def _replace(value, path, new):
    if not path:
        return new
    parent = value
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = new
    return value


def _delete(value, path):
    parent = value
    for key in path[:-1]:
        parent = parent[key]
    del parent[path[-1]]
    return value


_TOKEN = "__statrl_fuzz_token__"


def mutate_json(text: str, rng: np.random.Generator) -> tuple[str, str]:
    """A mutation of JSON text and what it did."""
    op = int(rng.integers(8))
    if op == 6:  # cut short
        cut = int(rng.integers(len(text)))
        return text[:cut], f"cut at {cut}"
    if op == 7:  # a byte changed
        data = bytearray(text.encode())
        at = int(rng.integers(len(data)))
        data[at] = int(rng.integers(256))
        return data.decode("utf-8", "surrogateescape"), f"byte {at} changed"
    value = json.loads(text)
    nodes = _nodes(value)
    path, node = nodes[int(rng.integers(len(nodes)))]
    if op == 0:
        new = _WEIRD[int(rng.integers(len(_WEIRD)))]
        return json.dumps(_replace(value, path, new)), f"{path} -> {new!r}"
    if op == 1 and path:
        return json.dumps(_delete(value, path)), f"{path} deleted"
    if op == 2:  # non-finite numbers, as text JSON libraries write them
        word = _NON_FINITE[int(rng.integers(len(_NON_FINITE)))]
        return json.dumps(_replace(value, path, _TOKEN)).replace(f'"{_TOKEN}"', word), (
            f"{path} -> {word}"
        )
    if op == 3:  # nested deep
        depth = int(rng.choice([99, 101, 300, 5000, 100_000]))
        text = json.dumps(_replace(value, path, _TOKEN))
        return text.replace(f'"{_TOKEN}"', "[" * depth + "]" * depth), f"{path} nested {depth}"
    if op == 4:  # made large
        size = int(rng.choice([10, 10_000, 200_000]))
        new = [1.0] * size if rng.random() < 0.5 else "y" * size
        return json.dumps(_replace(value, path, new)), f"{path} -> size {size}"
    # op 5 (and op 1 at the root): a container turned into the other kind
    new = list(node.values()) if isinstance(node, dict) else {"k": node}
    return json.dumps(_replace(value, path, new)), f"{path} container swapped"


# ------------------------------------------------------------------ real files
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> pathlib.Path:
    out = tmp_path_factory.mktemp("fig4_3")
    runner.run_experiment("fig4_3", quick=True, out_dir=out, progress=False)
    return out


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> dict[str, pathlib.Path]:
    folder = tmp_path_factory.mktemp("saved")
    rng = np.random.default_rng(0)
    x = rng.normal(size=(40, 1))
    kernels = FeatureConcat([GaussianKernel([[0.0], [1.0]], 0.5), ConstantFeature()])
    paths = {
        "policy": folder / "policy.npz",
        "lscde": folder / "lscde.npz",
        "episodes": folder / "episodes.npz",
    }
    io.save(GibbsPolicy(StateActionCopy(kernels, 2), np.arange(6.0) / 6, tau=0.5), paths["policy"])
    LSCDE(n_centers=5, random_state=np.random.default_rng(1)).fit(x, x).save(paths["lscde"])
    Episodes(
        rng.normal(size=(3, 5, 2)),
        rng.integers(2, size=(3, 4, 1)),
        rng.normal(size=(3, 4)),
        n_actions=2,
        logp_behavior=np.full((3, 4), -0.7),
    ).save(paths["episodes"])
    return paths


def _own_errors_only(read, own, what: str):
    try:
        return read()
    except own:
        return None
    except Exception as error:  # noqa: BLE001 - the point of the test
        pytest.fail(f"{what}: {type(error).__name__}: {str(error)[:300]}")


# ------------------------------------------------------------------ run directories
_RUN_FILES = [runner.CONFIG_FILE, runner.SUMMARY_FILE, runner.TRIALS_FILE]


@pytest.mark.parametrize("name", _RUN_FILES)
def test_mutated_run_files_give_only_run_dir_errors(run_dir, tmp_path, capsys, name):
    _fuzz_run_files(run_dir, tmp_path, name, 120, _RUN_FILES.index(name))
    capsys.readouterr()


@pytest.mark.slow  # 2,000 mutations of each file (~5 minutes each)
@pytest.mark.parametrize("name", _RUN_FILES)
def test_many_mutated_run_files_give_only_run_dir_errors(run_dir, tmp_path, capsys, name):
    _fuzz_run_files(run_dir, tmp_path, name, 2000, 1000 + _RUN_FILES.index(name))
    capsys.readouterr()


def _fuzz_run_files(run_dir, tmp_path, name: str, n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    original = (run_dir / name).read_text()
    work = tmp_path / "run"
    shutil.copytree(run_dir, work)
    for i in range(n):
        if name == runner.TRIALS_FILE:
            lines = original.splitlines()
            k = int(rng.integers(len(lines)))
            lines[k], how = mutate_json(lines[k], rng)
            text = "\n".join(lines) + ("\n" if rng.random() < 0.8 else "")
        else:
            text, how = mutate_json(original, rng)
        (work / name).write_bytes(text.encode("utf-8", "surrogateescape"))
        what = f"{name} mutation {i} ({how})"
        run = _own_errors_only(lambda: runs.load_run(work), runs.RunDirError, what)
        if run is not None and run.summary is not None:
            _own_errors_only(lambda run=run: runs.format_summary(run.summary), (), what)
        code = _own_errors_only(lambda: main(["show", str(work)]), (), what)
        assert code in (0, 2), what
        if name == runner.TRIALS_FILE:
            _own_errors_only(lambda: runner.read_trials(work / name), runner.TrialsFileError, what)


@pytest.fixture
def toy(toy, monkeypatch: pytest.MonkeyPatch):
    """The suite's toy experiment, drawing no figures."""
    monkeypatch.setattr(toy, "plot", lambda config, trials, summary, out_dir: [])
    return toy


@pytest.mark.parametrize("name", [runner.CONFIG_FILE, runner.TRIALS_FILE])
def test_a_run_resuming_from_mutated_files_gives_only_the_runners_errors(
    toy, tmp_path, capsys, name
):
    _fuzz_resume(toy, tmp_path, name, 25, 7 + len(name))
    capsys.readouterr()


@pytest.mark.slow  # 1,500 resumed runs of each file (~1-2 minutes each)
@pytest.mark.parametrize("name", [runner.CONFIG_FILE, runner.TRIALS_FILE])
def test_many_runs_resuming_from_mutated_files_give_only_the_runners_errors(
    toy, tmp_path, capsys, name
):
    _fuzz_resume(toy, tmp_path, name, 1500, 3000 + len(name))
    capsys.readouterr()


def _fuzz_resume(toy, tmp_path, name: str, n: int, seed: int) -> None:
    good = tmp_path / "good"
    runner.run_experiment(toy, out_dir=good, quick=True, progress=False)
    original = (good / name).read_text()
    rng = np.random.default_rng(seed)
    for i in range(n):
        work = tmp_path / f"run{i}"
        shutil.copytree(good, work)
        if name == runner.TRIALS_FILE:
            lines = original.splitlines()
            k = int(rng.integers(len(lines)))
            lines[k], how = mutate_json(lines[k], rng)
            text = "\n".join(lines) + "\n"
        else:
            text, how = mutate_json(original, rng)
        (work / name).write_bytes(text.encode("utf-8", "surrogateescape"))
        _own_errors_only(
            lambda work=work: runner.run_experiment(toy, out_dir=work, quick=True, progress=False),
            RUNNER_ERRORS,
            f"{name} mutation {i} ({how})",
        )
        shutil.rmtree(work)


# ------------------------------------------------------------------ saved models, episodes
def _arrays(path: pathlib.Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def _bad_array(rng: np.random.Generator, like: np.ndarray) -> tuple[object, str]:
    choice = int(rng.integers(7))
    if choice == 0:
        return np.zeros(like.shape + (2,)), "an extra axis"
    if choice == 1:
        return np.full(like.shape, np.nan), "NaN"
    if choice == 2:
        return np.array(["a"] * max(like.size, 1)), "strings"
    if choice == 3:
        return np.zeros((0,)), "empty"
    if choice == 4:
        if like.dtype.kind == "f":
            return like.astype(np.int8), "another dtype"
        return (like + 0.5 if like.dtype.kind in "biu" else np.zeros(3)), "another dtype"
    if choice == 5:
        return np.array(10**18, dtype=np.int64), "a huge scalar"
    return "declared", "a header declaring (1e6, 1e6)"


def _write_archive(path: pathlib.Path, arrays: dict) -> None:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for key, array in arrays.items():
            buffer = pyio.BytesIO()
            if isinstance(array, str):  # only a header, declaring far more than it holds
                np.lib.format.write_array_header_1_0(
                    buffer, {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
                )
            else:
                np.save(buffer, array, allow_pickle=False)
            archive.writestr(f"{key}.npy", buffer.getvalue())


_KINDS = ["policy", "lscde", "episodes"]


@pytest.mark.parametrize("kind", _KINDS)
def test_mutated_saved_files_give_only_file_errors(saved, tmp_path, kind):
    _fuzz_saved(saved[kind], tmp_path, kind, 150, _KINDS.index(kind) + 100)


@pytest.mark.slow  # 3,000 mutations of each file (~1-2 minutes each)
@pytest.mark.parametrize("kind", _KINDS)
def test_many_mutated_saved_files_give_only_file_errors(saved, tmp_path, kind):
    _fuzz_saved(saved[kind], tmp_path, kind, 3000, _KINDS.index(kind) + 2000)


def _fuzz_saved(source: pathlib.Path, tmp_path, kind: str, n: int, seed: int) -> None:
    arrays = _arrays(source)
    raw = source.read_bytes()
    rng = np.random.default_rng(seed)
    path = tmp_path / "mutated.npz"
    readers = [(io.load, ModelFileError)]
    if kind == "episodes":
        readers.append((Episodes.load, EpisodesFileError))
    for i in range(n):
        op = int(rng.integers(4))
        mutated = dict(arrays)
        if op == 0 and "metadata" in arrays:
            text, how = mutate_json(str(arrays["metadata"]), rng)
            mutated["metadata"] = np.array(text.encode("utf-8", "replace").decode("utf-8"))
            _write_archive(path, mutated)
        elif op <= 1:
            key = sorted(arrays)[int(rng.integers(len(arrays)))]
            mutated[key], how = _bad_array(rng, arrays[key])
            how = f"{key}: {how}"
            _write_archive(path, mutated)
        elif op == 2:
            cut = int(rng.integers(len(raw)))
            path.write_bytes(raw[:cut])
            how = f"cut at {cut}"
        else:
            data = bytearray(raw)
            at = int(rng.integers(len(data)))
            data[at] ^= 1 << int(rng.integers(8))
            path.write_bytes(bytes(data))
            how = f"bit flipped at {at}"
        for read, own in readers:
            _own_errors_only(
                lambda read=read: read(path), own, f"{kind} mutation {i} ({how}), {read}"
            )
