"""The camera path of §6.3: Drake's VTK render, OpenCV detection, height estimate."""

from __future__ import annotations

import numpy as np
import pytest

camera_module = pytest.importorskip("statrl_drake.drake.camera")


@pytest.fixture(scope="module")
def camera():
    try:
        return camera_module.AcrobotCamera()
    except camera_module.CameraUnavailableError as err:  # a machine without headless GL
        pytest.skip(str(err))


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-np.pi, np.pi, (n, 2)), np.zeros((n, 2))])


def test_noise_free_height_matches_the_true_one(camera):
    states = random_states(60)
    found = camera.measure(states, None)
    err = found.height - camera.true_height(states)
    # A pixel is distance / focal_y = 1.2 cm at the plane; the centroid of a partly hidden
    # 8-pixel sphere can move by about one pixel.
    assert found.found.mean() >= 0.95
    assert np.abs(err[found.found]).max() < 0.03


def test_detection_is_where_the_end_effector_projects(camera):
    states = random_states(30, seed=1)
    found = camera.measure(states, None)
    row, col = camera.project(states)
    ok = found.found
    assert np.abs(found.col[ok] - col[ok]).max() < 3.0
    assert np.abs(found.row[ok] - row[ok]).max() < 3.0


def test_noise_gives_outliers_and_is_deterministic_per_seed(camera):
    states = random_states(120, seed=2)
    a = camera.measure(states, np.random.default_rng(5))
    b = camera.measure(states, np.random.default_rng(5))
    np.testing.assert_array_equal(a.height, b.height)
    err = np.abs(a.height - camera.true_height(states))
    assert np.median(err) < 0.03  # most frames are still right
    assert a.glare.any()
    rewards = camera.rewards(states, np.random.default_rng(5))
    assert rewards.shape == (120,) and np.all(np.isfinite(rewards))


def test_bad_arguments(camera):
    with pytest.raises(ValueError, match="glare_prob"):
        camera_module.AcrobotCamera(glare_prob=1.5)
    with pytest.raises(ValueError, match="plant_states has shape"):
        camera.measure(np.zeros((3, 5)), None)


def test_renderer_failure_is_a_clear_error(monkeypatch):
    import pydrake.geometry

    def broken(_params):
        raise RuntimeError("no display")

    monkeypatch.setattr(pydrake.geometry, "MakeRenderEngineVtk", broken)
    with pytest.raises(camera_module.CameraUnavailableError, match="VTK renderer"):
        camera_module.AcrobotCamera()


def test_contact_sheet(camera, tmp_path):
    import cv2

    path = tmp_path / "sheet.png"
    camera_module.contact_sheet(camera, random_states(8), path, np.random.default_rng(0), 4)
    image = cv2.imread(str(path))
    assert image.shape == (2 * 2 * camera.height, 4 * 2 * camera.width, 3)
