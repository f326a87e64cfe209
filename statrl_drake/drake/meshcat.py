"""Record one episode with Drake's Meshcat and save it as a self-contained HTML file.

:func:`record` is the one recorder of every registered task. It opens a Meshcat server
bound to ``localhost`` only, runs one episode, and records it: for MultibodyPlant tasks the
episode is a :class:`~statrl_drake.drake.registry.Replay` (the plant states or positions of
its frames: logged at ``frame_period`` by the rollout engine, or given by a
:class:`~statrl_drake.drake.registry.RobotTask`'s ``replay``, e.g. the Khepera's poses),
replayed through a :class:`~pydrake.geometry.MeshcatVisualizer` recording of the
scenario's plant (:func:`save_replay`; a task whose
``recording_scroll_joint`` names an unbounded slider, the cart-pole's track, is drawn with
that joint at 0 and tick marks scrolling under it by its travel, so that the robot stays in
view: the cart travels hundreds of metres in an episode); the mountain car,
which has no geometry, is drawn directly (the hill ``sin(3x)`` as a polyline, the car as a
box, one keyframe per control step). It then writes ``Meshcat.StaticHtml()`` — the
page with its JavaScript inlined, which replays the animation offline — and closes the
server again (no port is left open, nothing is kept globally).

Drake's StaticHtml loads no script from the network. Its bundled viewer does contain one
CDN address (``cdn.jsdelivr.net/.../webxr-input-profiles``) that it would fetch only when a
WebXR (VR headset) session is started; :func:`external_script_urls` reports script sources
and module imports, which is what the tests check.
"""

from __future__ import annotations

import gc
import math
import os
import re
import weakref
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from statrl_drake.drake.env import DrakeEnv
from statrl_drake.drake.plant import add_plant
from statrl_drake.drake.registry import Replay, RobotTask
from statrl_drake.rollout import FunctionSampler

__all__ = ["record", "save_replay", "external_script_urls", "embedded_commands"]

_SCRIPT_SRC = re.compile(r"<script[^>]*\bsrc\s*=\s*[\"']([^\"']+)[\"']", re.IGNORECASE)
_MODULE_IMPORT = re.compile(r"\bimport\s*(?:[^'\"()]*?\bfrom\s*)?[\"'](https?://[^\"']+)[\"']")
_LINK_HREF = re.compile(r"<link[^>]*\bhref\s*=\s*[\"'](https?://[^\"']+)[\"']", re.IGNORECASE)


def external_script_urls(html: str) -> list[str]:
    """Remote addresses a page would load code or styles from at open time.

    ``<script src=...>`` (any), ES-module ``import ... from "http..."``, and stylesheet
    ``<link href="http...">``. Relative or ``data:`` sources are not remote and not listed.
    """
    found = [u for u in _SCRIPT_SRC.findall(html) if not u.startswith("data:")]
    found += _MODULE_IMPORT.findall(html)
    found += _LINK_HREF.findall(html)
    return found


_EMBEDDED = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)")


def embedded_commands(html: str) -> list[bytes]:
    """The msgpack viewer commands a StaticHtml page replays (its ``data:`` payloads).

    A recorded episode shows up as a command containing ``b"set_animation"``.
    """
    import base64

    return [base64.b64decode(blob) for blob in _EMBEDDED.findall(html)]


def record(
    env: DrakeEnv | RobotTask,
    policy,
    path: str | os.PathLike,
    seed: int = 0,
    *,
    horizon: int | None = None,
    params: np.ndarray | None = None,
    frame_period: float = 1.0 / 30.0,
) -> Path:
    """Simulate one episode of ``env`` under ``policy`` and save it as a Meshcat HTML page.

    Parameters
    ----------
    env:
        A :class:`DrakeEnv` (its scenario is used; the env itself is not modified) or a
        registered :class:`~statrl_drake.drake.registry.RobotTask` (its ``replay``).
    policy:
        The policy to run (its current ``params``, or ``params`` if given).
    path:
        Output ``.html`` file.
    seed:
        Seed of the episode (``np.random.default_rng(seed)`` draws its seed as in
        :meth:`DrakeEnv.rollout`, so the recorded episode is that rollout's episode 0).
    horizon:
        Control steps; the scenario's horizon by default.
    params:
        Policy parameters to record with (default: ``policy.params``).
    frame_period:
        Seconds between animation frames (MultibodyPlant tasks).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    if isinstance(env, RobotTask):
        return save_replay(env.replay(policy, seed, horizon, params, frame_period), path)
    sampler = None if params is None else FunctionSampler(lambda rng: np.asarray(params))
    if env.scenario.plant.kind == "multibody":
        replay = _engine_replay(env, policy, seed, horizon, sampler, frame_period)
        return save_replay(replay, path)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    try:
        html = _record_mountain_car(env, policy, meshcat, seed, horizon, sampler)
    finally:
        # The server thread and its port live as long as the Meshcat object.
        del meshcat
        gc.collect()
    out.write_text(html)
    return out


def save_replay(replay: Replay, path: str | os.PathLike) -> Path:
    """Replay an episode's frames through a MeshcatVisualizer recording of its scenario's
    plant and write the page (``Meshcat.StaticHtml()``) to ``path``."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    try:
        html = _replay_html(replay, meshcat)
    finally:
        # The server thread and its port live as long as the Meshcat object; the diagram
        # that referenced it was local to _replay_html.
        del meshcat
        gc.collect()
    out.write_text(html)
    return out


def _replay_html(replay: Replay, meshcat) -> str:
    # A diagram of C++ systems only (plant, scene graph, MeshcatVisualizer): a diagram with
    # Python systems is never freed by pydrake, and would keep the Meshcat server (and its
    # port) alive.
    builder = DiagramBuilder()
    handle = add_plant(builder, replay.scenario)
    params = MeshcatVisualizerParams(publish_period=replay.publish_period)
    visualizer = MeshcatVisualizer.AddToBuilder(builder, handle.scene_graph, meshcat, params)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant = handle.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    states = np.asarray(replay.states, dtype=float)
    full = states.shape[1] == plant.num_positions() + plant.num_velocities()
    if not full and states.shape[1] != plant.num_positions():
        raise ValueError(
            f"replay states have {states.shape[1]} columns, expected {plant.num_positions()} "
            f"positions or {handle.n_state} plant states"
        )
    if replay.view is not None:
        replay.view(meshcat)
    visualizer.StartRecording(set_transforms_while_recording=False)
    for k, (t, x) in enumerate(zip(replay.times, states, strict=True)):
        context.SetTime(float(t))
        if full:
            plant.SetPositionsAndVelocities(plant_context, x)
        else:
            plant.SetPositions(plant_context, x)
        diagram.ForcedPublish(context)
        if replay.on_frame is not None:
            replay.on_frame(meshcat, k, float(t))
    visualizer.StopRecording()
    visualizer.PublishRecording()
    return meshcat.StaticHtml()


def _engine_replay(env, policy, seed, horizon, sampler, frame_period) -> Replay:
    """The rollout engine's episode at ``frame_period`` (in an env of the same class, so that
    a task's own reward and checks apply)."""
    recorder = _recorder(env, frame_period)
    _, info = recorder.rollout_with_info(
        policy, 1, horizon, np.random.default_rng(seed), param_sampler=sampler
    )
    times, states = info.frames[0]
    scroll = getattr(env, "recording_scroll_joint", None)  # a ScenarioTask's; else None
    if scroll is None:
        return Replay(times, states, env.scenario, frame_period)
    # An unbounded track: the cart would leave the fixed view within a second. Draw it in
    # place and scroll tick marks under it by its travel instead.
    states = np.array(states, dtype=float)
    column = env.plant_handle.position_index[scroll]
    travel = states[:, column].copy()
    states[:, column] = 0.0

    def on_frame(meshcat, k: int, t: float) -> None:
        offset = -math.fmod(float(travel[k]), _TICK_SPACING)
        meshcat.SetTransform("/track/ticks", RigidTransform([offset, 0.0, 0.0]), t)

    return Replay(times, states, env.scenario, frame_period, view=_add_track, on_frame=on_frame)


# env -> {frame period: the env recording at it}. A rollout diagram holds a Python system
# (the policy), and pydrake never frees such a diagram: a new recorder per recording kept
# ~1.3 MB for the life of the process (a --quick run repeated in one process grew by that
# much a run). One recorder per env and frame period, dropped with the env.
_RECORDERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _recorder(env, frame_period):
    """The env of ``env``'s class and scenario logging frames every ``frame_period`` s,
    made once per env and frame period."""
    try:
        recorders = _RECORDERS.setdefault(env, {})
    except TypeError:  # an env that cannot be weakly referenced: one recorder per call
        return type(env)(env.scenario, frame_period=frame_period)
    recorder = recorders.get(frame_period)
    if recorder is None or recorder.scenario is not env.scenario:
        recorder = recorders[frame_period] = type(env)(env.scenario, frame_period=frame_period)
    return recorder


_TICK_SPACING = 0.5  # metres between the track's tick marks


def _add_track(meshcat) -> None:
    """A rail along x and tick marks every :data:`_TICK_SPACING` m, under ``/track``."""
    grey = Rgba(0.35, 0.35, 0.35, 1.0)
    meshcat.SetObject("/track/rail", Box(8.0, 0.02, 0.02), grey)
    meshcat.SetTransform("/track/rail", RigidTransform([0.0, 0.0, -0.11]))
    n = int(round(4.0 / _TICK_SPACING))
    for i in range(-n, n + 1):
        path = f"/track/ticks/{i + n}"
        meshcat.SetObject(path, Box(0.03, 0.4, 0.01), grey)
        meshcat.SetTransform(path, RigidTransform([i * _TICK_SPACING, 0.0, -0.12]))


def _record_mountain_car(env, policy, meshcat, seed, horizon, sampler) -> str:
    _, info = env.rollout_with_info(
        policy, 1, horizon, np.random.default_rng(seed), param_sampler=sampler
    )
    xs = np.linspace(-1.2, 0.5, 200)
    hill = np.stack([xs, np.zeros_like(xs), np.sin(3.0 * xs)])
    meshcat.SetLine("/hill", hill, 3.0, Rgba(0.3, 0.3, 0.3, 1.0))
    meshcat.SetObject("/goal", Sphere(0.03), Rgba(0.1, 0.7, 0.2, 1.0))
    meshcat.SetTransform("/goal", RigidTransform([0.5, 0.0, math.sin(1.5) + 0.08]))
    meshcat.SetObject("/car", Box(0.12, 0.06, 0.06), Rgba(0.8, 0.2, 0.15, 1.0))
    meshcat.Set2dRenderMode(xmin=-1.4, xmax=0.7, ymin=-1.3, ymax=1.3)
    fps = 1.0 / env.control_period
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    x_index = env.plant_handle.position_index["car"]
    for t, state in zip(info.times, info.states[0], strict=True):
        x = float(state[x_index])
        slope = math.atan(3.0 * math.cos(3.0 * x))
        # Sit the box on the curve, tilted with the slope (rotation about -y raises +x).
        pose = RigidTransform(
            RotationMatrix.MakeYRotation(-slope),
            [x - 0.03 * math.sin(slope), 0.0, math.sin(3.0 * x) + 0.03 * math.cos(slope)],
        )
        meshcat.SetTransform("/car", pose, float(t))
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return meshcat.StaticHtml()
