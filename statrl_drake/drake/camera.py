"""A camera that estimates the acrobot's end-effector height (book §6.3's perception).

The book assumes the link lengths are unknown, so the reward's height ``y`` is read from an
image. :class:`AcrobotCamera` builds that measurement in Drake and OpenCV:

1. **Rendering.** A Drake :class:`~pydrake.systems.sensors.RgbdSensor` with the VTK render
   engine (headless) looks along the bar (world ``+y``) at the plane the arm swings in,
   from ``distance`` metres, its optical axis at the bar's height. The plant's posed
   geometry comes from ``systems/acrobot.yaml`` (the URDF's visuals: blue and green links,
   grey joints, the red end effector).
2. **Sensor noise.** Gaussian noise of standard deviation ``pixel_noise`` (0-255 scale) on
   every channel of every pixel; with probability ``glare_prob`` per frame a red glare blob
   (a reflection of random size and place) is painted in, the mis-detection a colour
   detector is prone to.
3. **Detection.** The image is converted to HSV and thresholded on red (both ends of the
   hue circle, high saturation), cleaned by a morphological opening; the largest contour's
   centroid is the end effector. If nothing is found (the sphere hidden behind a joint
   disc, or lost in noise) the previous frame's estimate is kept (the first frame of an
   episode falls back to the bar's height).
4. **Height.** The pinhole model turns the centroid's pixel row into a height in the
   arm's plane: ``y = z_cam - (v - c_y) * distance / f_y`` — camera geometry only, no
   link lengths.

The reward is :func:`~statrl_drake.drake.rewards.acrobot_height_reward` of the estimated
height. If Drake's VTK renderer cannot start (no usable OpenGL on the machine),
constructing the camera raises :class:`CameraUnavailableError`; nothing else in the
package depends on this module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from statrl_drake.drake.rewards import acrobot_end_effector_height, acrobot_height_reward

__all__ = ["AcrobotCamera", "CameraUnavailableError", "Detection", "contact_sheet"]


class CameraUnavailableError(RuntimeError):
    """Drake's VTK renderer (or the camera diagram around it) could not start here."""


@dataclass(frozen=True)
class Detection:
    """Estimates for a batch of frames: ``height`` [m], pixel ``row``/``col`` of the
    detected centroid (NaN where nothing was detected), ``found`` and ``glare`` masks."""

    height: np.ndarray
    row: np.ndarray
    col: np.ndarray
    found: np.ndarray
    glare: np.ndarray


class AcrobotCamera:
    """Render the acrobot, detect its end effector, and estimate its height (§6.3).

    The camera's settings are the scenario's ``camera`` section
    (:class:`~statrl_drake.drake.scenario.CameraSpec`; its defaults where the scenario has
    none); an argument given here overrides the section's value.

    Parameters
    ----------
    width, height:
        Image size in pixels.
    fov_y:
        Vertical field of view [rad]; the default covers the arm's reach (0.55-1.85 m)
        with margin at ``distance = 2``.
    distance:
        Camera to the plane of motion [m].
    pixel_noise:
        Standard deviation of the per-pixel Gaussian sensor noise (0-255 scale).
    glare_prob:
        Probability per frame of a red glare blob.
    scenario:
        The acrobot scenario (name or :class:`~statrl_drake.drake.scenario.Scenario`).
    """

    def __init__(
        self,
        width: int | None = None,
        height: int | None = None,
        fov_y: float | None = None,
        distance: float | None = None,
        pixel_noise: float | None = None,
        glare_prob: float | None = None,
        scenario="acrobot",
    ) -> None:
        from statrl_drake.drake.scenario import CameraSpec, load_scenario

        s = load_scenario(scenario) if isinstance(scenario, str) else scenario
        spec = s.camera if s.camera is not None else CameraSpec()
        given = {"width": width, "height": height, "fov_y": fov_y, "distance": distance,
                 "pixel_noise": pixel_noise, "glare_prob": glare_prob}  # fmt: skip
        values = {k: getattr(spec, k) if v is None else v for k, v in given.items()}
        width, height = values["width"], values["height"]
        fov_y, distance = values["fov_y"], values["distance"]
        pixel_noise, glare_prob = values["pixel_noise"], values["glare_prob"]
        if width < 16 or height < 16:
            raise ValueError(f"image must be at least 16 x 16 pixels, got {width} x {height}")
        if not (0.0 < fov_y < np.pi):
            raise ValueError(f"fov_y must be in (0, pi), got {fov_y}")
        if not (distance > 0.2):
            raise ValueError(f"distance must be > 0.2 m, got {distance}")
        if not (pixel_noise >= 0 and np.isfinite(pixel_noise)):
            raise ValueError(f"pixel_noise must be finite and >= 0, got {pixel_noise}")
        if not 0.0 <= glare_prob <= 1.0:
            raise ValueError(f"glare_prob must be in [0, 1], got {glare_prob}")
        self.width, self.height = int(width), int(height)
        self.fov_y, self.distance = float(fov_y), float(distance)
        self.pixel_noise, self.glare_prob = float(pixel_noise), float(glare_prob)
        self._build(s)

    # ------------------------------------------------------------------ diagram
    def _build(self, scenario) -> None:
        from pydrake.geometry import (
            ClippingRange,
            ColorRenderCamera,
            DepthRange,
            DepthRenderCamera,
            MakeRenderEngineVtk,
            RenderCameraCore,
            RenderEngineVtkParams,
        )
        from pydrake.math import RigidTransform, RotationMatrix
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.sensors import CameraInfo, RgbdSensor

        from statrl_drake.drake.plant import add_plant

        s = scenario
        params = dict(s.reward.params)
        self.bar_height = float(params.get("bar_height", 1.2))
        self._link1 = float(params.get("link1", 0.3))
        self._link2 = float(params.get("link2", 0.35))
        builder = DiagramBuilder()
        handle = add_plant(builder, s)
        try:
            handle.scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
        except Exception as err:  # pydrake raises RuntimeError; be explicit in the message
            raise CameraUnavailableError(
                f"Drake's VTK renderer could not start ({err}); the camera reward needs "
                "headless OpenGL (EGL or OSMesa) on this machine"
            ) from err
        info = CameraInfo(self.width, self.height, self.fov_y)
        core = RenderCameraCore("vtk", info, ClippingRange(0.1, 10.0), RigidTransform())
        # Camera frame: z along world +y (the bar), x along world +x, y (image down) along -z.
        rotation = RotationMatrix(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]))
        pose = RigidTransform(rotation, [0.0, -self.distance, self.bar_height])
        sensor = builder.AddSystem(
            RgbdSensor(
                handle.scene_graph.world_frame_id(),
                pose,
                ColorRenderCamera(core, False),
                DepthRenderCamera(core, DepthRange(0.11, 9.9)),
            )
        )
        builder.Connect(
            handle.scene_graph.get_query_output_port(), sensor.query_object_input_port()
        )
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant = handle.plant
        self._plant_context = handle.plant.GetMyMutableContextFromRoot(self._context)
        self._sensor = sensor
        self._sensor_context = sensor.GetMyContextFromRoot(self._context)
        self._q_index = [handle.position_index["shoulder"], handle.position_index["elbow"]]
        self._n_state = handle.n_state
        self._n_q = handle.n_positions
        self.focal_y, self.center_y = info.focal_y(), info.center_y()
        self.focal_x, self.center_x = info.focal_x(), info.center_x()
        try:
            self.render(np.zeros(self._n_state))
        except Exception as err:
            raise CameraUnavailableError(
                f"Drake's VTK renderer could not render a frame ({err}); the camera reward "
                "needs headless OpenGL (EGL or OSMesa) on this machine"
            ) from err

    # ----------------------------------------------------------------- pipeline
    def render(self, plant_state: np.ndarray) -> np.ndarray:
        """The noise-free ``(height, width, 3)`` uint8 RGB image of one plant state."""
        x = np.asarray(plant_state, dtype=float)
        self._plant.SetPositions(self._plant_context, x[: self._n_q])
        image = self._sensor.color_image_output_port().Eval(self._sensor_context)
        return np.array(image.data[:, :, :3], dtype=np.uint8)

    def corrupt(self, image: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, bool]:
        """Sensor noise and, with probability ``glare_prob``, a red glare blob."""
        import cv2

        out = image.astype(np.float32)
        if self.pixel_noise > 0:
            out += rng.normal(0.0, self.pixel_noise, size=out.shape).astype(np.float32)
        out = np.clip(out, 0, 255).astype(np.uint8)
        glare = bool(rng.random() < self.glare_prob)
        if glare:
            center = (int(rng.integers(0, self.width)), int(rng.integers(0, self.height)))
            radius = int(rng.integers(3, max(4, self.height // 12)))
            cv2.circle(out, center, radius, (235, 40, 30), thickness=-1)
        return out, glare

    def detect(self, image: np.ndarray) -> tuple[float, float] | None:
        """``(row, col)`` of the largest red blob's centroid, or ``None`` if there is none."""
        import cv2

        hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
        mask = cv2.inRange(hsv, (0, 110, 70), (10, 255, 255)) | cv2.inRange(
            hsv, (170, 110, 70), (180, 255, 255)
        )
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        best, best_area = None, 0.0
        for contour in contours:
            m = cv2.moments(contour)
            if m["m00"] > best_area:
                best, best_area = m, m["m00"]
        if best is None:
            return None
        return best["m01"] / best["m00"], best["m10"] / best["m00"]

    def row_to_height(self, row: np.ndarray) -> np.ndarray:
        """Pinhole back-projection of an image row onto the plane of motion."""
        return self.bar_height - (np.asarray(row, dtype=float) - self.center_y) * (
            self.distance / self.focal_y
        )

    def true_height(self, plant_states: np.ndarray) -> np.ndarray:
        """The end-effector height of plant states ``(..., 4)`` from the joint angles."""
        x = np.asarray(plant_states, dtype=float)
        return acrobot_end_effector_height(
            x[..., self._q_index[0]], x[..., self._q_index[1]], self.bar_height,
            self._link1, self._link2,
        )  # fmt: skip

    def measure(self, plant_states: np.ndarray, rng: np.random.Generator | None) -> Detection:
        """Estimate the height of every state of ``(N, T, nx)`` (or ``(T, nx)``) episodes.

        ``rng=None`` measures the noise-free images (no sensor noise, no glare). Frames are
        processed in time order per episode because a lost detection holds the last one.
        """
        x = np.asarray(plant_states, dtype=float)
        squeeze = x.ndim == 2
        if squeeze:
            x = x[None]
        if x.ndim != 3 or x.shape[-1] != self._n_state:
            raise ValueError(
                f"plant_states has shape {np.shape(plant_states)}, expected (N, T, "
                f"{self._n_state}) or (T, {self._n_state})"
            )
        n, t = x.shape[:2]
        rows, cols = np.full((n, t), np.nan), np.full((n, t), np.nan)
        heights = np.empty((n, t))
        glare = np.zeros((n, t), dtype=bool)
        for i in range(n):
            last = self.bar_height
            for k in range(t):
                image = self.render(x[i, k])
                if rng is not None:
                    image, glare[i, k] = self.corrupt(image, rng)
                found = self.detect(image)
                if found is not None:
                    rows[i, k], cols[i, k] = found
                    last = float(self.row_to_height(found[0]))
                heights[i, k] = last
        out = Detection(heights, rows, cols, np.isfinite(rows), glare)
        if squeeze:
            out = Detection(*(a[0] for a in (out.height, out.row, out.col, out.found, out.glare)))
        return out

    def rewards(self, plant_states: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
        """§6.3's reward of the camera-estimated height of each state."""
        return acrobot_height_reward(self.measure(plant_states, rng).height)

    def project(self, plant_states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel ``(row, col)`` of the true end-effector centre (for overlays)."""
        x = np.asarray(plant_states, dtype=float)
        q1, q2 = x[..., self._q_index[0]], x[..., self._q_index[1]]
        # Positive theta turns about +y, which swings the hanging arm towards -x.
        px = -(self._link1 * np.sin(q1) + self._link2 * np.sin(q1 + q2))
        pz = self.true_height(x)
        col = self.center_x + px * self.focal_x / self.distance
        row = self.center_y - (pz - self.bar_height) * self.focal_y / self.distance
        return row, col


def contact_sheet(
    camera: AcrobotCamera,
    plant_states: np.ndarray,
    path,
    rng: np.random.Generator | None,
    columns: int = 6,
    scale: int = 2,
) -> None:
    """A PNG grid of the frames of ``plant_states (F, nx)`` as the detector saw them.

    Each tile shows the (noisy) image, the detected centroid (yellow circle), the true
    centre (cyan cross) and the estimated and true heights.
    """
    import cv2

    x = np.asarray(plant_states, dtype=float)
    true_row, true_col = camera.project(x)
    true_y = camera.true_height(x)
    tiles = []
    last = camera.bar_height
    for k in range(x.shape[0]):
        image = camera.render(x[k])
        glare = False
        if rng is not None:
            image, glare = camera.corrupt(image, rng)
        found = camera.detect(image)
        tile = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        tile = cv2.cvtColor(tile, cv2.COLOR_RGB2BGR)
        if found is not None:
            last = float(camera.row_to_height(found[0]))
            cv2.circle(tile, (int(found[1] * scale), int(found[0] * scale)), 7 * scale // 2,
                       (0, 255, 255), 2)  # fmt: skip
        cv2.drawMarker(tile, (int(true_col[k] * scale), int(true_row[k] * scale)), (255, 255, 0),
                       cv2.MARKER_CROSS, 6 * scale, 1)  # fmt: skip
        text = f"{k}: est {last:.2f} true {true_y[k]:.2f}{' glare' if glare else ''}"
        text += "" if found is not None else " lost"
        cv2.putText(tile, text, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1)
        tiles.append(tile)
    while len(tiles) % columns:
        tiles.append(np.full_like(tiles[0], 255))
    rows = [np.hstack(tiles[i : i + columns]) for i in range(0, len(tiles), columns)]
    cv2.imwrite(str(path), np.vstack(rows))
