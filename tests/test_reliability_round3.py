"""`statrl` and the runner on run directories that are data, values checked once, and the
ways a run can end: every probe is one line on stderr and exit 2, nothing created."""

from __future__ import annotations

import dataclasses
import errno
import io as pyio
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import textwrap

import pytest

from statrl_drake import configs, experiments, runner, runs
from statrl_drake.cli import main

TESTS_DIR = pathlib.Path(__file__).resolve().parent


@pytest.fixture
def toy_run(toy, tmp_path) -> pathlib.Path:
    out = tmp_path / "toy"
    runner.run_experiment(toy, out_dir=out, quick=True, progress=False)
    return out


def _one_error_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.strip().splitlines()]
    err = [line for line in err if not line.startswith("INFO:drake")]
    assert len(err) == 1 and err[0].startswith("statrl: error: "), err
    return err[0]


def _edit_json(path: pathlib.Path, edit) -> None:
    value = json.loads(path.read_text())
    path.write_text(json.dumps(edit(value)))


# ------------------------------------------------------------ run directories are data
_MARKED_EXPERIMENT = textwrap.dedent(
    """
    import dataclasses, pathlib
    pathlib.Path({marker!r}).write_text("imported")
    NAME = "toy"

    @dataclasses.dataclass
    class Config:
        n_trials: int = 2
        n_draws: int = 1
        sleep: float = 0.0
        side_log: str = ""
        nan_seeds: tuple = ()

    def run_trial(config, seed):
        return {{}}

    def summarize(config, trials):
        return {{}}

    def plot(config, trials, summary, out_dir):
        return []
    """
)


@pytest.mark.parametrize("command", ["show", "record"])
def test_show_and_record_never_import_the_module_a_config_json_names(
    toy_run, tmp_path, monkeypatch, capsys, command
):
    marker = tmp_path / "imported.txt"
    package = f"planted_{command}"  # a package of its own per test: sys.modules keeps them
    (tmp_path / package).mkdir()
    (tmp_path / package / "__init__.py").write_text("")
    (tmp_path / package / "experiment.py").write_text(_MARKED_EXPERIMENT.format(marker=str(marker)))
    monkeypatch.syspath_prepend(str(tmp_path))
    module = f"{package}.experiment"
    _edit_json(toy_run / runner.CONFIG_FILE, lambda c: dict(c, experiment="planted", module=module))
    assert main([command, str(toy_run)]) == 2
    line = _one_error_line(capsys)
    assert f"names the experiment 'planted' (module '{module}'), which is not" in line
    assert "--experiment MODULE" in line
    assert not marker.exists() and module not in sys.modules
    # The user may name it on the command line: then it is imported (and checked).
    assert main([command, str(toy_run), "--experiment", module]) == 2
    assert marker.exists()
    assert "is a run of 'planted', not of 'toy'" in _one_error_line(capsys)


def test_a_config_json_naming_a_registered_experiment_by_module_path_still_loads(toy_run):
    _edit_json(toy_run / runner.CONFIG_FILE, lambda c: dict(c, experiment=None))
    run = runs.load_run(toy_run)
    assert run.name == "toy" and run.indices == [0, 1]


def test_load_run_takes_the_experiment_its_caller_names(toy, toy_run, monkeypatch):
    monkeypatch.setattr(experiments, "_EXTRA", {})  # no longer registered
    with pytest.raises(runs.RunDirError, match="not registered"):
        runs.load_run(toy_run)
    run = runs.load_run(toy_run, experiment=toy)
    assert run.module is toy and len(run.trials) == 2 and run.config == toy.Config().quick()


def _set_field(name, value):
    def edit(stored):
        stored["config"][name] = value
        return stored

    return edit


@pytest.mark.parametrize(
    "edit, message",
    [
        (_set_field("n_trials", "two"), "n_trials='two': expected an int"),
        (_set_field("n_trials", 0), r"n_trials=0: expected an int in \[1, 100000\]"),
        (_set_field("n_draws", -1), "n_draws=-1: expected an int >= 0"),
        (_set_field("n_draws", 2.5), "n_draws=2.5: expected an int"),
        (_set_field("sleep", "fast"), "sleep='fast': expected a number"),
        (lambda c: dict(c, root_seed="abc"), "root_seed is 'abc', expected an int >= 0"),
        (lambda c: dict(c, quick="yes"), "quick is 'yes', expected true or false"),
        (lambda c: [c], "not a run's config.json"),
    ],
)
def test_a_config_json_with_a_value_its_config_cannot_hold_is_one_line(
    toy_run, capsys, edit, message
):
    _edit_json(toy_run / runner.CONFIG_FILE, edit)
    with pytest.raises(runs.RunDirError, match=message):
        runs.load_run(toy_run)
    assert main(["show", str(toy_run)]) == 2
    assert "config.json" in _one_error_line(capsys)


def test_nan_in_a_config_json_is_one_line(toy_run, capsys):
    path = toy_run / runner.CONFIG_FILE
    path.write_text(path.read_text().replace('"sleep": 0.0', '"sleep": NaN'))
    assert main(["show", str(toy_run)]) == 2
    assert "it holds NaN" in _one_error_line(capsys)


def test_a_summary_that_is_a_list_is_one_line_and_null_claims_are_printed(toy_run, capsys):
    summary_path = toy_run / runner.SUMMARY_FILE
    good = summary_path.read_text()
    summary_path.write_text("[1, 2]")
    assert main(["show", str(toy_run)]) == 2
    assert "summary.json is not a run's summary: it holds a list" in _one_error_line(capsys)
    summary = json.loads(good)
    summary["claims"] = [{"claim": None, "verdict": None, "mean_difference": None}]
    summary["final_mean"], summary["final_se"] = {"a": 1.0}, {"a": "?"}
    summary_path.write_text(json.dumps(summary))
    assert main(["show", str(toy_run)]) == 0
    out = capsys.readouterr().out
    assert "  None             None" in out and "  a  1\n" in out


def test_a_summary_of_another_run_is_shown_with_a_warning(toy_run, tmp_path, capsys):
    other = tmp_path / "other"
    runner.run_experiment("fig1_8", quick=True, out_dir=other, progress=False)
    shutil.copy(other / runner.SUMMARY_FILE, toy_run / runner.SUMMARY_FILE)
    assert main(["show", str(toy_run)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("fig1_8: 1 trial")
    (warning,) = captured.err.strip().splitlines()
    assert warning.startswith("statrl: warning: ") and "written by a run of 'fig1_8'" in warning
    assert "config.json holds a run of 'toy'" in warning


def test_a_stored_trial_that_lacks_what_record_replays_is_one_line(tmp_path, capsys):
    """A run directory written by hand, never run: the hook gets a result without its keys."""
    from statrl_drake.experiments import classic_lspi

    config = classic_lspi.Config().quick()
    digest = runner.config_hash("classic_lspi", config)
    stored = {"experiment": "classic_lspi", "module": classic_lspi.__name__, "quick": True,
              "config": runner.config_to_dict(config), "config_hash": digest}  # fmt: skip
    (tmp_path / runner.CONFIG_FILE).write_text(json.dumps(stored))
    record = {"index": 0, "seed": runner.trial_seeds(0, 1)[0], "config_hash": digest,
              "seconds": 1.0, "result": {"unexpected": 1}}  # fmt: skip
    (tmp_path / runner.TRIALS_FILE).write_text(json.dumps(record) + "\n")
    assert main(["record", str(tmp_path)]) == 2
    line = _one_error_line(capsys)
    assert "trial 0's stored result cannot be replayed by classic_lspi's record hook" in line
    assert "KeyError: 'pendulum' is missing" in line
    assert not list(tmp_path.glob("*.html")) and not list(tmp_path.glob(".staging-*"))


# ------------------------------------------------------------ nested and oversized input
_DEEP = "[" * 100_000 + "]" * 100_000


def test_a_trials_line_nested_100000_deep_is_one_line_for_show_and_run(toy_run, capsys):
    path = toy_run / runner.TRIALS_FILE
    path.write_text(_DEEP + "\n" + path.read_text())
    before = path.read_bytes()
    assert main(["show", str(toy_run)]) == 2
    assert "line 1 is not a valid trial record (it is nested 100000 deep" in _one_error_line(capsys)
    assert main(["run", "toy", "--quick", "--out", str(toy_run), "--no-progress"]) == 2
    assert "nested 100000 deep" in _one_error_line(capsys)
    assert path.read_bytes() == before


def test_a_config_json_nested_100000_deep_is_one_line(toy_run, capsys):
    (toy_run / runner.CONFIG_FILE).write_text(_DEEP)
    assert main(["show", str(toy_run)]) == 2
    assert "config.json is not readable as the run's config: it is nested 100000" in (
        _one_error_line(capsys)
    )


@pytest.mark.parametrize(
    "record",
    [
        {"index": True, "seed": 1, "config_hash": "x", "result": {}},
        {"index": 10**30, "seed": 1, "config_hash": "x", "result": {}},
        {"index": 0, "seed": -1, "config_hash": "x", "result": {}},
        {"index": 0, "seed": 1, "config_hash": "x", "result": {}, "seconds": "slow"},
    ],
)
def test_a_trial_record_with_an_out_of_range_field_is_damage(toy_run, capsys, record):
    path = toy_run / runner.TRIALS_FILE
    path.write_text(json.dumps(record) + "\n" + path.read_text())
    assert main(["show", str(toy_run)]) == 2
    assert "line 1 is not a valid trial record" in _one_error_line(capsys)


# ------------------------------------------------------------ values checked when parsed
@pytest.mark.parametrize(
    "setting, message",
    [
        ("n_trials=0", r"n_trials=0: expected an int in \[1, 100000\]"),
        ("nus=[0.0, nan]", r"nus='\[0.0, nan\]': not finite"),
        ("nus=0.5,inf", r"nus='0.5,inf': not finite"),
        ("n_episodes=[]", r"n_episodes=\(\): expected a non-empty sequence"),
        ("n_episodes=[10, 'x']", r"n_episodes\[1\]='x': expected an int"),
        ("sigma=-1", r"sigma=-1.0: expected a number > 0"),
        ("sigma=True", r"sigma=True: expected a number"),
        # ranges of COMMON_RANGES (before: found only inside the trials, exit 1)
        ("sigma=0", r"sigma=0.0: expected a number > 0"),
        ("horizon=0", r"horizon=0: expected an int >= 1"),
        ("n_folds=0", r"n_folds=0: expected an int >= 2"),
        ("n_folds=1", r"n_folds=1: expected an int >= 2"),
        ("nus=[2.0]", r"nus\[0\]=2.0: expected a number in \[0, 1\]"),
    ],
)
def test_a_bad_set_value_is_refused_when_parsed_and_creates_nothing(
    tmp_path, capsys, setting, message
):
    out = tmp_path / "run"
    argv = ["run", "fig4_3", "--quick", "--set", setting, "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    assert __import__("re").search(message, _one_error_line(capsys))
    assert not out.exists()


def test_a_common_range_applies_only_where_the_default_lies_in_it():
    @dataclasses.dataclass
    class Config:
        n_trials: int = 2
        horizon: int = 0  # 0: "the scenario's horizon"
        gamma: float = 0.9

    configs.check_config(Config(horizon=0))
    with pytest.raises(configs.ConfigError, match="horizon=-1: expected an int >= 0"):
        configs.check_config(Config(horizon=-1))
    with pytest.raises(configs.ConfigError, match=r"gamma=1.5: expected a number in \(0, 1\]"):
        configs.check_config(Config(gamma=1.5))


def test_set_reads_comma_lists_of_numbers_and_names(toy):
    config = configs.apply_overrides(toy.Config(), {"nan_seeds": "3, 4"})
    assert config.nan_seeds == (3, 4)


@dataclasses.dataclass
class _Declared:
    RANGES = {"gamma": "(0, 1]", "widths": "> 0", "solver": ("a", "b"), "sign": "any"}
    n_trials: int = 3
    gamma: float = 0.9
    widths: tuple = (0.5, 1.0)
    solver: str = "a"
    sign: float = 1.0
    offset: float = 0.0
    grid: tuple = ((1, 2), (3, 4))


@pytest.mark.parametrize(
    "change, message",
    [
        ({"gamma": 0.0}, r"gamma=0.0: expected a number in \(0, 1\]"),
        ({"widths": (0.5, 0.0)}, r"widths\[1\]=0.0: expected a number > 0"),
        ({"solver": "c"}, "solver='c': expected one of 'a', 'b'"),
        ({"grid": ((1, 2), (3, -4))}, r"grid\[1\]\[1\]=-4: expected an int >= 0"),
        ({"grid": ((1, 2), (3, 4.5))}, r"grid\[1\]\[1\]=4.5: expected an int"),
        ({"n_trials": 10**6}, r"n_trials=1000000: expected an int in \[1, 100000\]"),
    ],
)
def test_check_config_reads_types_signs_and_declared_ranges(change, message):
    assert configs.check_config(_Declared()) is None
    assert configs.check_config(_Declared(sign=-1.0, offset=-2.5, gamma=1.0)) is None
    with pytest.raises(configs.ConfigError, match=message):
        configs.check_config(dataclasses.replace(_Declared(), **change))


def test_a_ranges_entry_that_is_not_a_field_or_not_a_range_is_the_experiments_error():
    @dataclasses.dataclass
    class Typo:
        RANGES = {"gama": "(0, 1]"}
        gamma: float = 0.9

    @dataclasses.dataclass
    class Unreadable:
        RANGES = {"gamma": "between 0 and 1"}
        gamma: float = 0.9

    with pytest.raises(configs.ConfigRangesError, match="names fields it does not have: gama"):
        configs.check_config(Typo())
    with pytest.raises(configs.ConfigRangesError, match="'between 0 and 1' cannot be read"):
        configs.check_config(Unreadable())


def test_run_trials_and_load_run_make_the_same_check(toy, toy_run):
    bad = dataclasses.replace(toy.Config(), n_draws=-2)
    with pytest.raises(configs.ConfigError, match="n_draws=-2: expected an int >= 0"):
        runner.run_trials(toy.run_trial, bad, [1, 2], progress=False)
    _edit_json(toy_run / runner.CONFIG_FILE, _set_field("n_draws", -2))
    with pytest.raises(runs.RunDirError, match="n_draws=-2: expected an int >= 0"):
        runs.load_run(toy_run)


def test_every_experiments_default_and_quick_config_passes_the_check():
    for name in experiments.names():
        module = experiments.load(name)
        for config in (module.Config(), module.Config().quick()):
            configs.check_config(config)


def test_a_billion_trials_is_refused_before_anything_runs(toy, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "toy", "--trials", "1000000000", "--out", str(out), "--no-progress"]) == 2
    assert "n_trials=1000000000: expected an int in [1, 100000]" in _one_error_line(capsys)
    assert not out.exists()


# ------------------------------------------------------------ how a run ends
def test_a_sigterm_that_comes_back_as_a_plain_keyboard_interrupt_exits_143(
    toy, tmp_path, monkeypatch, capsys
):
    """Ray's ``ray.wait`` catches the exception the SIGTERM handler raises and raises a plain
    KeyboardInterrupt; the exit code still says SIGTERM."""

    def run_experiment(*args, **kwargs):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
        except KeyboardInterrupt:
            raise KeyboardInterrupt from None

    monkeypatch.setattr(runner, "run_experiment", run_experiment)
    assert main(["run", "toy", "--out", str(tmp_path / "run"), "--no-progress"]) == 143
    assert "terminated (SIGTERM)" in capsys.readouterr().err


def _bash(command: str) -> subprocess.CompletedProcess:
    """``command`` run by bash (for ``$PIPESTATUS``), its output captured as text."""
    return subprocess.run(
        command, shell=True, executable="/bin/bash", capture_output=True, text=True, timeout=120
    )


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """``statrl list | head -1`` and the like: the reader is gone before statrl writes (``true``
    exits at once); statrl prints no BrokenPipeError and exits as a tool killed by SIGPIPE."""
    runner.run_experiment("fig1_8", quick=True, out_dir=tmp_path, progress=False)
    process = _bash(f"{sys.executable} -m statrl_drake.cli show {tmp_path}; echo $? >&2")
    assert process.stderr.strip() == "0"  # nothing but the exit code, whole output read
    process = _bash(
        f"{sys.executable} -m statrl_drake.cli show {tmp_path} | true; echo $PIPESTATUS >&2"
    )
    assert process.stderr.strip() == str(128 + signal.SIGPIPE)


def test_statrl_list_into_head_ends_quietly():
    """``statrl list | head -1``, the probe itself: the listing is longer than one line, so
    head exits while statrl may still be writing."""
    process = _bash(f"{sys.executable} -m statrl_drake.cli list | head -1; echo $PIPESTATUS >&2")
    assert len(process.stdout.splitlines()) == 1 and process.stdout.startswith("fig")
    assert process.stderr.strip() in ("0", str(128 + signal.SIGPIPE)), process.stderr


# ------------------------------------------------------------ a full disk
_UNSHARE = shutil.which("unshare")


def _can_mount_tmpfs() -> bool:
    if _UNSHARE is None or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(
        [_UNSHARE, "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt"],
        capture_output=True,
    )
    return probe.returncode == 0


_FULL_DISK = """
set -e
mount -t tmpfs -o size=400k tmpfs {mnt}
head -c 300000 /dev/zero > {mnt}/filler
set +e
{python} {script} run toy --trials 8 --set n_draws=1000 --out {mnt}/run --no-progress 2> {log}/err1
echo "first=$?"
cp {mnt}/run/trials.jsonl {log}/
rm {mnt}/filler
{python} {script} run toy --trials 8 --set n_draws=1000 --out {mnt}/run --no-progress > /dev/null
echo "second=$?"
cp {mnt}/run/trials.jsonl {log}/resumed.jsonl
"""


@pytest.mark.skipif(not _can_mount_tmpfs(), reason="needs unshare and a tmpfs mount")
def test_a_full_disk_mid_run_is_one_line_exit_2_and_no_partial_record(tmp_path):
    """A real ENOSPC: the run writes into a 400 KB tmpfs (in a user and mount namespace of
    its own) that a 300 KB file fills before the trials' 20 KB lines do."""
    script = tmp_path / "run_toy.py"
    script.write_text(
        f"import sys\nsys.path.insert(0, {str(TESTS_DIR)!r})\n"
        "from statrl_drake import experiments\n"
        'experiments.register("toy", "_toy_experiment")\nfrom statrl_drake.cli import main\n'
        "sys.exit(main(sys.argv[1:]))\n"
    )
    (tmp_path / "mnt").mkdir()
    log = tmp_path / "log"
    log.mkdir()
    shell = _FULL_DISK.format(mnt=tmp_path / "mnt", python=sys.executable, script=script, log=log)
    done = subprocess.run(
        [_UNSHARE, "-rm", "sh", "-c", shell], capture_output=True, text=True, timeout=300
    )
    assert "first=2" in done.stdout, done.stdout + done.stderr
    err = (log / "err1").read_text().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("statrl: error: cannot write to "), err
    assert "No space left on device" in err[0] and "rerun to resume" in err[0]
    data = (log / "trials.jsonl").read_bytes()
    assert data.endswith(b"\n")
    kept = [json.loads(line) for line in data.splitlines()]
    assert 1 <= len(kept) < 8  # some trials were recorded, whole, before the disk filled
    assert "second=0" in done.stdout, done.stdout + done.stderr
    resumed = [json.loads(line) for line in (log / "resumed.jsonl").read_bytes().splitlines()]
    assert resumed[: len(kept)] == kept and sorted(r["index"] for r in resumed) == list(range(8))


def test_a_short_write_then_enospc_leaves_no_partial_record(toy, tmp_path, monkeypatch, capsys):
    """ENOSPC simulated as the kernel gives it: the third record's write is cut short, the
    next write fails; the part written is cut off again."""
    real_open = open

    class FillingUp(pyio.FileIO):
        writes = 0

        def write(self, data):
            FillingUp.writes += 1
            if FillingUp.writes == 3:
                return super().write(bytes(data)[: len(data) // 2])
            if FillingUp.writes > 3:
                raise OSError(errno.ENOSPC, "No space left on device")
            return super().write(data)

    def fake_open(path, mode="r", *args, **kwargs):
        if pathlib.Path(path).name == runner.TRIALS_FILE and mode == "ab":
            return FillingUp(path, "ab")
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr(runner, "open", fake_open, raising=False)
    out = tmp_path / "run"
    assert main(["run", "toy", "--out", str(out), "--no-progress"]) == 2
    line = _one_error_line(capsys)
    assert "trials.jsonl: No space left on device; trial 2 is not recorded" in line
    data = (out / runner.TRIALS_FILE).read_bytes()
    assert data.endswith(b"\n") and len(data.splitlines()) == 2
    monkeypatch.setattr(runner, "open", real_open, raising=False)
    assert main(["run", "toy", "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
    assert sorted(runner.read_trials(out / runner.TRIALS_FILE)) == list(range(6))


# ------------------------------------------------------------ the user's files
def test_an_out_dir_with_the_users_config_and_summary_is_refused_even_with_fresh(
    toy, tmp_path, capsys
):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "config.json").write_text('{"mine": 1}')
    (out / "summary.json").write_text('{"my": "notes"}')
    for extra in ([], ["--fresh"]):
        assert main(["run", "toy", "--quick", "--out", str(out), "--no-progress", *extra]) == 2
        assert "config.json was not written by statrl" in _one_error_line(capsys)
    (out / "config.json").unlink()
    assert main(["run", "toy", "--quick", "--out", str(out), "--no-progress", "--fresh"]) == 2
    assert "summary.json was not written by statrl" in _one_error_line(capsys)
    assert (out / "summary.json").read_text() == '{"my": "notes"}'
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_a_directory_that_is_not_a_run_is_refused_unless_fresh_which_keeps_its_files(
    toy, tmp_path, capsys
):
    out = tmp_path / "photos"
    (out / ".staging-photos").mkdir(parents=True)
    (out / ".staging-photos" / "a.jpg").write_text("jpeg")
    (out / "notes.txt").write_text("mine")
    argv = ["run", "toy", "--quick", "--out", str(out), "--no-progress"]
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert "is not a run directory and holds files statrl did not write" in line
    assert ".staging-photos, notes.txt" in line
    assert sorted(p.name for p in out.iterdir()) == [".staging-photos", "notes.txt"]
    assert main([*argv, "--fresh"]) == 0
    assert (out / ".staging-photos" / "a.jpg").read_text() == "jpeg"
    assert (out / "notes.txt").read_text() == "mine"
    assert main(argv) == 0  # now a run: it resumes, and leaves the user's files alone
    assert (out / ".staging-photos" / "a.jpg").exists() and (out / "notes.txt").exists()


def test_a_trials_file_that_is_not_the_runners_is_never_removed(toy, tmp_path, capsys):
    out = tmp_path / "d"
    out.mkdir()
    (out / runner.TRIALS_FILE).write_text("my own log\n")
    argv = ["run", "toy", "--quick", "--out", str(out), "--no-progress", "--fresh"]
    assert main(argv) == 2
    assert "trials.jsonl was not written by statrl" in _one_error_line(capsys)
    assert (out / runner.TRIALS_FILE).read_text() == "my own log\n"


def test_an_empty_out_is_refused(toy, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "toy", "--quick", "--out", "", "--no-progress"]) == 2
    assert "expected a directory, got an empty path" in capsys.readouterr().err
    with pytest.raises(runner.OutputDirError, match="out_dir is empty"):
        runner.run_experiment(toy, out_dir="", quick=True, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_fresh_into_another_experiments_run_removes_its_figures(toy, tmp_path):
    out = tmp_path / "run"
    runner.run_experiment("fig1_8", quick=True, out_dir=out, progress=False)
    assert (out / "fig1_8.png").exists()
    assert main(["run", "toy", "--quick", "--out", str(out), "--no-progress", "--fresh"]) == 0
    assert not (out / "fig1_8.png").exists() and (out / "toy.png").exists()
    assert json.loads((out / runner.CONFIG_FILE).read_text())["outputs"] == ["seeds.txt", "toy.png"]


def test_the_outputs_list_is_data_too(toy, tmp_path):
    """--fresh removes only regular files inside the run directory, whatever the list says."""
    out = tmp_path / "run"
    runner.run_experiment(toy, out_dir=out, quick=True, progress=False)
    outside = tmp_path / "precious.txt"
    outside.write_text("keep")
    (out / "sub").mkdir()
    listed = ["../precious.txt", str(outside), "sub", "trials.jsonl", "toy.png", 3, None]
    _edit_json(out / runner.CONFIG_FILE, lambda c: dict(c, outputs=listed))
    runner.run_experiment(toy, out_dir=out, quick=True, progress=False, fresh=True)
    assert outside.read_text() == "keep" and (out / "sub").is_dir()
    assert (out / "toy.png").exists()  # removed, then written again


# ------------------------------------------------------------ memory of repeated runs
def test_repeated_recordings_of_an_env_build_no_new_diagram(tmp_path):
    """Before: every meshcat.record of a multibody env made a new recorder env, whose
    diagram holds a Python system (the policy) and is never freed by pydrake: a --quick
    fig9_6 run (its artifact is a recording) repeated in one process grew ~1.3 MB a run."""
    import gc

    from pydrake.multibody.plant import MultibodyPlant

    from statrl_drake.drake.meshcat import record
    from statrl_drake.drake.tasks import make_env
    from statrl_drake.policies import UniformPolicy

    env = make_env("acrobot")
    policy = UniformPolicy(env.n_actions)

    def plants() -> int:
        gc.collect()
        return sum(isinstance(o, MultibodyPlant) for o in gc.get_objects())

    first = record(env, policy, tmp_path / "0.html", seed=0, horizon=5).read_bytes()
    before = plants()
    for k in range(1, 4):
        again = record(env, policy, tmp_path / f"{k}.html", seed=0, horizon=5).read_bytes()
        assert again == first  # the same episode, recorded by the same recorder
    assert plants() == before


@pytest.mark.parametrize("stamp", [{"a": 1}, [1, 2], None, 3, "x" * 500])
def test_a_summary_whose_meta_is_of_another_type_is_shown_with_a_warning(toy_run, capsys, stamp):
    """Found by the slow fuzz test: a ``config_hash`` that is a dict was a TypeError
    (unhashable) in the check that the summary is this run's."""
    _edit_json(
        toy_run / runner.SUMMARY_FILE, lambda s: dict(s, meta=dict(s["meta"], config_hash=stamp))
    )
    assert main(["show", str(toy_run)]) == 0
    (warning,) = capsys.readouterr().err.strip().splitlines()
    assert warning.startswith("statrl: warning: ") and "the summary is not this run's" in warning
    assert len(warning) < 400
