"""Saved files under hostile input and interrupted writes: declared sizes and nesting are
bounded before anything is allocated or parsed, and a save killed or out of disk half way
leaves the previous file whole."""

from __future__ import annotations

import errno
import io as pyio
import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

import statrl_drake as srl
from statrl_drake import _files, io
from statrl_drake.data import Episodes, EpisodesFileError
from statrl_drake.density import LSCDE
from statrl_drake.io import ModelFileError
from statrl_drake.policies import GaussianPrior


def _episodes(seed: int = 0) -> Episodes:
    rng = np.random.default_rng(seed)
    return Episodes(rng.normal(size=(4, 6, 2)), rng.normal(size=(4, 5, 1)), rng.normal(size=(4, 5)))


def _bomb(path: pathlib.Path, shape=(10**7, 10**7)) -> pathlib.Path:
    header = pyio.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "w") as archive:
        for name in ("format_version", "actions", "rewards", "n_actions"):
            buffer = pyio.BytesIO()
            np.save(buffer, np.zeros(2) if name in ("actions", "rewards") else np.array(1))
            archive.writestr(f"{name}.npy", buffer.getvalue())
        archive.writestr("states.npy", header.getvalue())
    return path


# ------------------------------------------------------------------ declared sizes
@pytest.mark.parametrize(
    "reader, error",
    [(io.load, ModelFileError), (srl.load, ModelFileError), (Episodes.load, EpisodesFileError)],
)
def test_an_npz_declaring_a_huge_array_is_refused_before_it_is_allocated(tmp_path, reader, error):
    path = _bomb(tmp_path / "bomb.npz")
    assert path.stat().st_size < 2000
    with pytest.raises(error, match=r"declares an array of shape \(10000000, 10000000\)"):
        reader(path)


def test_an_array_one_element_longer_than_its_data_is_refused(tmp_path):
    path = tmp_path / "episodes.npz"
    _episodes().save(path)
    with zipfile.ZipFile(path) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    states = members["states.npy"]
    members["states.npy"] = states.replace(b"(4, 6, 2)", b"(4, 6, 3)")
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(EpisodesFileError, match=r"states.npy declares .*\(4, 6, 3\)"):
        Episodes.load(path)


# ------------------------------------------------------------------ nesting, numbers
def _with_metadata(path: pathlib.Path, text: str) -> pathlib.Path:
    with np.load(path) as archive:
        arrays = {key: archive[key] for key in archive.files}
    arrays["metadata"] = np.array(text)
    np.savez(path, **arrays)
    return path


@pytest.fixture
def prior(tmp_path) -> pathlib.Path:
    path = tmp_path / "prior.npz"
    io.save(GaussianPrior([0.0, 1.0], tau=0.5), path)
    return path


def _meta(path) -> dict:
    with np.load(path) as archive:
        return json.loads(str(archive["metadata"]))


def test_metadata_nested_thousands_deep_is_a_model_file_error(prior):
    text = json.dumps(_meta(prior))[:-2] + ', "extra": ' + "[" * 5000 + "]" * 5000 + "}}"
    with pytest.raises(ModelFileError, match="nested 5002 deep, deeper than the 100"):
        io.load(_with_metadata(prior, text))


def test_a_200_deep_class_chain_is_a_model_file_error(prior):
    meta = _meta(prior)
    chain = {"$class": "GaussianPrior", "state": meta["state"]}
    for _ in range(200):
        chain = {"$class": "FeatureConcat", "state": {"features": [chain]}}
    path = _with_metadata(prior, json.dumps(dict(meta, state={"x": chain})))
    with pytest.raises(ModelFileError, match="deeper than the 100 levels"):
        io.load(path)


def test_an_out_of_range_generator_state_is_a_model_file_error(tmp_path):
    x = np.random.default_rng(0).normal(size=(30, 1))
    path = tmp_path / "lscde.npz"
    LSCDE(n_centers=5, random_state=np.random.default_rng(0)).fit(x, x).save(path)
    meta = _meta(path)
    meta["state"]["params"]["random_state"]["state"]["state"]["state"] = 2**300
    with pytest.raises(ModelFileError, match="invalid PCG64 state"):
        io.load(_with_metadata(path, json.dumps(meta)))


def test_loads_json_bounds_depth_and_refuses_non_finite_numbers():
    assert _files.json_depth('{"a": [1, [2]], "b": "[[[\\"[["}') == 3
    assert _files.loads_json("[" * 100 + "]" * 100) is not None
    for text, message in [
        ("[" * 101 + "]" * 101, "nested 101 deep"),
        ('{"x": NaN}', "holds NaN"),
        ("[-Infinity]", "holds -Infinity"),
        ("[1e400]", "too large for a float"),
        (b"[\xff]", "not UTF-8"),
    ]:
        with pytest.raises(ValueError, match=message):
            _files.loads_json(text)


# ------------------------------------------------------------------ interrupted saves
_KILL_MID_WRITE = textwrap.dedent(
    """
    import os, signal, sys
    import numpy as np
    import numpy.lib.format as fmt
    from statrl_drake import io
    from statrl_drake.data import Episodes
    from statrl_drake.policies import GaussianPrior

    rng = np.random.default_rng(1)
    if sys.argv[2] == "episodes":
        obj = Episodes(rng.normal(size=(50, 11, 3)), rng.normal(size=(50, 10, 1)),
                       rng.normal(size=(50, 10)))
    else:
        obj = GaussianPrior(rng.normal(size=5000), tau=1.0)

    def killed(fp, array, *args, **kwargs):  # a SIGKILL half way through the archive
        fp.write(b"x" * 64)
        fp.flush()
        os.kill(os.getpid(), signal.SIGKILL)

    fmt.write_array = killed
    obj.save(sys.argv[1])
    """
)


@pytest.mark.parametrize("kind", ["episodes", "prior"])
def test_a_save_killed_mid_write_leaves_the_previous_file_whole(tmp_path, kind):
    path = tmp_path / "saved.npz"
    before = _episodes() if kind == "episodes" else GaussianPrior([0.0, 1.0], tau=0.5)
    before.save(path)
    good = path.read_bytes()
    process = subprocess.run(
        [sys.executable, "-c", _KILL_MID_WRITE, str(path), kind], capture_output=True
    )
    assert process.returncode == -signal.SIGKILL, process.stderr.decode()[-2000:]
    assert path.read_bytes() == good
    loaded = io.load(path)
    assert type(loaded) is type(before)


@pytest.mark.parametrize("kind", ["episodes", "prior"])
def test_a_save_that_runs_out_of_disk_leaves_the_previous_file_and_no_temporary(
    tmp_path, monkeypatch, kind
):
    """ENOSPC simulated: the archive's writes fail once 100 bytes are written."""
    path = tmp_path / "saved.npz"
    obj = _episodes() if kind == "episodes" else GaussianPrior([0.0, 1.0], tau=0.5)
    obj.save(path)
    good = path.read_bytes()
    real_fdopen = os.fdopen

    class Full(pyio.FileIO):
        written = 0

        def write(self, data):
            if self.written + len(data) > 100:
                raise OSError(errno.ENOSPC, "No space left on device")
            self.written += len(data)
            return super().write(data)

    def fdopen(fd, mode="r", *args, **kwargs):
        if "w" in mode:
            return pyio.BufferedWriter(Full(fd, "wb"))
        return real_fdopen(fd, mode, *args, **kwargs)

    monkeypatch.setattr(os, "fdopen", fdopen)
    with pytest.raises(OSError, match="No space left"):
        obj.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saved.npz"]


def test_a_save_to_a_path_without_the_suffix_still_writes_name_npz(tmp_path):
    _episodes().save(tmp_path / "batch")
    io.save(GaussianPrior([0.0], tau=1.0), str(tmp_path / "prior"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["batch.npz", "prior.npz"]
    np.testing.assert_array_equal(Episodes.load(tmp_path / "batch.npz").states, _episodes().states)


@pytest.mark.parametrize(
    "reader, error", [(io.load, ModelFileError), (Episodes.load, EpisodesFileError)]
)
def test_a_member_flagged_encrypted_is_the_readers_error(tmp_path, reader, error):
    """One flipped bit in a member's flags (found by the slow fuzz test): zipfile raised a
    bare RuntimeError ("password required for extraction")."""
    path = tmp_path / "episodes.npz"
    _episodes().save(path)
    data = bytearray(path.read_bytes())
    at = data.index(b"PK\x01\x02") + 8  # the first directory entry's general purpose flags
    data[at] |= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(error, match="encrypted"):
        reader(path)
