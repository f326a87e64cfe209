"""statrl_drake.io on damaged and foreign files: one-line ModelFileError naming the file."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from _helpers import check_every_flipped_byte

from statrl_drake import io
from statrl_drake.density import LSCDE
from statrl_drake.features import ConstantFeature, FeatureConcat, GaussianKernel, StateActionCopy
from statrl_drake.io import ModelFileError
from statrl_drake.policies import GaussianPrior, GibbsPolicy


def _policy() -> GibbsPolicy:
    kernels = FeatureConcat([GaussianKernel([[0.0], [1.0]], 0.5), ConstantFeature()])
    return GibbsPolicy(StateActionCopy(kernels, 2), np.arange(6.0) / 6, tau=0.5)


def _arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as archive:
        return {key: archive[key] for key in archive.files}


def _meta(arrays) -> dict:
    return json.loads(str(arrays["metadata"]))


def _rewrite(path, arrays, meta=None):
    if meta is not None:
        arrays = {**arrays, "metadata": np.array(json.dumps(meta))}
    np.savez(path, **arrays)


def _refused(path, match, expected=None):
    with pytest.raises(ModelFileError, match=match) as info:
        io.load(path, expected)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    return message


@pytest.fixture
def saved(tmp_path):
    path = tmp_path / "policy.npz"
    io.save(_policy(), path)
    return path


def test_every_flipped_byte_loads_the_same_policy_or_raises_model_file_error(saved, tmp_path):
    original = _policy()
    states = np.linspace(-1, 2, 7)[:, None]

    def check_loaded(loaded, offset):
        assert isinstance(loaded, GibbsPolicy), f"byte {offset} changed the class"
        np.testing.assert_array_equal(loaded.probabilities(states), original.probabilities(states))

    damaged = tmp_path / "damaged.npz"
    check_every_flipped_byte(saved, damaged, io.load, ModelFileError, check_loaded, one_line=True)


def test_a_plain_npy_file_and_garbage_are_refused(tmp_path):
    npy = tmp_path / "theta.npy"
    np.save(npy, np.zeros(3))
    _refused(npy, "not an .npz archive")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    _refused(garbage, "not a readable")


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        io.load(tmp_path / "nothing.npz")


def test_missing_or_broken_metadata_is_refused(saved):
    arrays = _arrays(saved)
    _rewrite(saved, {k: v for k, v in arrays.items() if k != "metadata"})
    _refused(saved, "lacks the array 'metadata'")
    _rewrite(saved, {**arrays, "metadata": np.array("{not json")})
    _refused(saved, "not valid JSON")
    _rewrite(saved, {**arrays, "metadata": np.array([1.0, 2.0])})
    _refused(saved, "must be a JSON string")
    _rewrite(saved, arrays, {**_meta(arrays), "format": "other"})
    _refused(saved, "not that of a statrl_drake.io archive")


def test_another_format_version_is_refused(saved):
    arrays = _arrays(saved)
    _rewrite(saved, arrays, {**_meta(arrays), "format_version": 2})
    _refused(saved, "format version 2, expected 1")


def test_an_unknown_class_is_refused_without_importing_anything(saved):
    arrays = _arrays(saved)
    _rewrite(saved, arrays, {**_meta(arrays), "class": "os.system"})
    _refused(saved, "unknown class 'os.system'")
    meta = _meta(arrays)
    meta["state"]["features"]["$class"] = "Pickle"
    _rewrite(saved, arrays, meta)
    _refused(saved, "unknown class 'Pickle'")


def test_a_file_of_another_class_is_refused_by_class_load(saved):
    message = _refused(saved, "holds a GibbsPolicy, expected a GaussianPrior", GaussianPrior)
    assert "GaussianPrior" in message
    with pytest.raises(ModelFileError, match="expected a LSCDE"):
        LSCDE.load(saved)


def test_a_missing_array_or_state_key_is_refused(saved):
    arrays = _arrays(saved)
    theta_key = _meta(arrays)["state"]["theta"]["$array"]
    _rewrite(saved, {k: v for k, v in arrays.items() if k != theta_key})
    _refused(saved, f"lacks its array '{theta_key}'")
    meta = _meta(arrays)
    del meta["state"]["tau"]
    _rewrite(saved, arrays, meta)
    _refused(saved, "invalid GibbsPolicy: tau is missing")


def test_wrong_shapes_and_non_finite_values_are_refused(saved):
    arrays = _arrays(saved)
    theta_key = _meta(arrays)["state"]["theta"]["$array"]
    _rewrite(saved, {**arrays, theta_key: np.zeros(5)})
    _refused(saved, "invalid GibbsPolicy: theta has 5 entries, expected 6")
    _rewrite(saved, {**arrays, theta_key: np.array([0, 1, 2, np.nan, 4, 5.0])})
    _refused(saved, "invalid GibbsPolicy: theta contains NaN or inf")
    _rewrite(saved, {**arrays, theta_key: np.array(["a"] * 6)})
    _refused(saved, "dtype <U1, expected numbers")
    meta = _meta(arrays)
    meta["state"]["tau"] = -1.0
    _rewrite(saved, arrays, meta)
    _refused(saved, "invalid GibbsPolicy: tau must be positive")


def test_a_fitted_model_with_inconsistent_arrays_is_refused(tmp_path):
    rng = np.random.default_rng(0)
    X, Y = rng.normal(size=(50, 2)), rng.normal(size=(50, 1))
    path = tmp_path / "lscde.npz"
    LSCDE(n_centers=10, sigma=1.0, lam=0.1).fit(X, Y).save(path)
    arrays = _arrays(path)
    fitted = _meta(arrays)["state"]["fitted"]
    key = fitted["centers_y_"]["$array"]
    _rewrite(path, {**arrays, key: np.zeros((9, 1))})
    _refused(path, r"invalid LSCDE: centers_y_ has shape \(9, 1\), expected \(10, n\)")
    key = fitted["x_scale_"]["$array"]
    _rewrite(path, {**arrays, key: np.array([1.0, np.inf])})
    _refused(path, "invalid LSCDE: x_scale_ contains NaN or inf")
    key = fitted["alpha_"]["$array"]
    _rewrite(path, {**arrays, key: np.zeros(10)})
    _refused(path, "alpha_ must be non-negative with at least one positive entry")


def test_a_nested_object_error_names_the_inner_class(saved):
    arrays = _arrays(saved)
    meta = _meta(arrays)
    kernel = meta["state"]["features"]["state"]["state_features"]["state"]["parts"][0]
    kernel["state"]["sigma"] = 0.0
    _rewrite(saved, arrays, meta)
    _refused(saved, "invalid GaussianKernel: sigma must be a positive finite number, got 0.0")


def test_save_refuses_what_it_cannot_write(tmp_path):
    path = tmp_path / "x.npz"
    kernel = GaussianKernel([[0.0, 0.0]], 1.0, transform=lambda s: np.hstack([s, s]))
    with pytest.raises(TypeError, match="transform"):
        io.save(GibbsPolicy(StateActionCopy(kernel, 2)), path)
    with pytest.raises(TypeError, match="a dict cannot be saved"):
        io.save({"theta": np.zeros(3)}, path)
    assert not path.exists()


def test_the_archive_holds_no_pickled_objects(saved):
    with zipfile.ZipFile(saved) as archive:
        names = archive.namelist()
    assert "metadata.npy" in names
    for array in _arrays(saved).values():  # np.load with allow_pickle=False read them all
        assert array.dtype.kind in "biufU"
