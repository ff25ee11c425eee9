"""Watching environment 0 of a Sim: frames from a controller or a log, into a video or the viewer.

    with VideoWriter(sim.model, "walk.mp4", fps=30, track_body=base) as video:   # + gif="walk.gif"
        ep = play_controller(sim, controller, duration_s=10.0, fps=30, sink=video)
    rows = play_log(sim, episode, fps=30, sink=video)      # a logged episode, row by row
    render_video(sim, controller, 5.0, Path("video.mp4"))   # s2r run's video: False where GL is missing

A frame sink (`FrameSink`) is called with environment 0's (model, data), forwarded, once
per frame; `VideoWriter` renders it offscreen (mujoco.Renderer: EGL where MUJOCO_GL=egl,
as the `s2r` command sets it, or OSMesa) with a camera that tracks the robot's base body,
`Viewer` shows it in MuJoCo's passive viewer at wall-clock speed.

Frames are sampled at `fps` from the control steps (or log rows): frame i shows the
sample nearest to t0 + i/fps (`frame_rows`), so a video lasts as long as the motion did
whatever the control rate; at most one frame per sample (an fps above the control rate
gives the control rate). A controller is watched through `transfer.episodes.run_episode`,
the state before each sampled step; a log through `transfer.replay.set_logged_state`, the
one replay of a logged state: each frame is the logged qpos and qvel of its row, set into
the model, nothing simulated. A logged world is its robot with the base and board it
was recorded on (`transfer.replay.log_world`); Params and actuator overrides do not change a pose and are
not applied.

Memory: the mp4 streams to ffmpeg frame by frame; a GIF holds its frames until it is
written (at most `gif_fps` of them per second: 320x240 is 230 kB per frame).
Failure: `RenderUnavailable` (a UserError) where no offscreen GL context can be made.
"""

from __future__ import annotations

import copy
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeAlias

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import BodyGraph
from transfer.episodes import EpisodeLog, run_episode
from transfer.replay import set_logged_state
from transfer.rollouts import Episode

log = logging.getLogger(__name__)

FrameSink: TypeAlias = Callable[[mujoco.MjModel, mujoco.MjData], None]
"""(model, data) of environment 0 at a frame, forwarded -> None."""


class RenderUnavailable(UserError):
    """No offscreen OpenGL context on this machine (MUJOCO_GL unset, or no EGL/OSMesa)."""


class ViewerClosed(Exception):
    """The user closed the viewer window before the playback ended."""


@dataclass(frozen=True)
class Camera:
    """A camera tracking the base body: distance [m], elevation and azimuth [deg] around it."""

    distance_m: float = 1.2
    elevation_deg: float = -20.0
    azimuth_deg: float = 120.0

    def configure(self, cam: Any, body_id: int) -> None:
        """Set an MjvCamera (or the viewer's camera) to track body_id from this view."""
        cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        cam.trackbodyid = body_id
        cam.distance, cam.elevation, cam.azimuth = self.distance_m, self.elevation_deg, self.azimuth_deg


def base_body(graph: BodyGraph) -> str:
    """The body a camera tracks: the robot's base (robot.yaml `base_body`, else its first body)."""
    return graph.meta.base_body or graph.bodies[0].name


def frame_rows(time_s: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples nearest to t0 + i/fps for i = 0, 1, ... up to the last sample, each once."""
    t = np.asarray(time_s, float)
    if not len(t):
        return np.zeros(0, int)
    wanted = t[0] + np.arange(int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    after = np.minimum(np.searchsorted(t, wanted), len(t) - 1)  # the first sample at or after each frame time
    before = np.maximum(after - 1, 0)
    return np.unique(np.where(np.abs(t[before] - wanted) <= np.abs(t[after] - wanted), before, after))


def play_controller(sim, controller, duration_s: float, fps: float, sink: FrameSink) -> EpisodeLog:
    """Run controller on sim from reset (run_episode), sinking environment 0 at each frame; its EpisodeLog."""
    steps = int(round(duration_s / sim.dt))
    rows = set(frame_rows(np.arange(steps) * sim.dt, fps).tolist())

    def frame(k: int) -> None:
        if k in rows:
            sink(*sim.data(0))

    return run_episode(sim, controller, duration_s, before_step=frame)


def play_log(sim, episode: Episode, fps: float, sink: FrameSink, duration_s: float | None = None) -> np.ndarray:
    """Set each frame's logged row into environment 0 (transfer.replay) and sink it; the rows played.

    Raises:
        UserError: the log's qpos does not fit the model (another robot or base).
    """
    sig = episode.signals
    t = np.asarray(sig["time"], float)
    qpos, qvel = np.asarray(sig["qpos"], float), np.asarray(sig["qvel"], float)
    if qpos.shape[1] != sim.model.nq or qvel.shape[1] != sim.model.nv:
        raise UserError(f"the log's qpos/qvel have {qpos.shape[1]}/{qvel.shape[1]} columns, the model of "
                        f"{episode.meta.robot} {sim.model.nq}/{sim.model.nv}: a log of another robot or base")
    if duration_s is not None:
        t = t[t - t[0] <= duration_s + 1e-9]
    rows = frame_rows(t, fps)
    for r in rows:
        set_logged_state(sim, qpos[r : r + 1], qvel[r : r + 1], t[r : r + 1])
        sink(*sim.data(0))
    return rows


def offscreen_unavailable(width: int = 64, height: int = 48) -> str | None:
    """Why offscreen rendering fails here (None where it works)."""
    try:
        mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), height, width).close()
    except Exception as err:  # GL errors come in many types
        return str(err).splitlines()[0] if str(err) else type(err).__name__
    return None


SLOW_FRAME_S = 0.04
"""A frame with shadows slower than this to render turns them off (shadows=None): 25 frames/s."""


class VideoWriter:
    """A FrameSink that renders each frame and writes an mp4 and/or a GIF; `frames` counts them.

    Odd sizes are rounded up to even ones in the mp4 (H.264). The GIF takes every k-th
    frame, k the least that keeps it at or below gif_fps, and loops. shadows=None renders
    them where a frame with them takes at most SLOW_FRAME_S (a GPU), not where it takes
    longer (Mesa's llvmpipe: 0.3 s a 640x480 frame with shadows, 0.06 s without).
    """

    def __init__(self, model: mujoco.MjModel, path: str | Path | None, fps: float, track_body: str,
                 width: int = 640, height: int = 480, camera: Camera | None = None, gif: str | Path | None = None,
                 gif_fps: float = 15.0, shadows: bool | None = None):
        import imageio.v2 as imageio

        if path is None and gif is None:
            raise ValueError("VideoWriter needs an mp4 path, a gif path or both")
        model = copy.copy(model)  # the framebuffer must hold the image; the caller's model stays as it was
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), int(width))
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), int(height))
        try:
            self.renderer = mujoco.Renderer(model, int(height), int(width))
        except Exception as err:
            raise RenderUnavailable(f"no offscreen rendering here ({str(err).splitlines()[0]}); set MUJOCO_GL=egl "
                                    "(GPU) or MUJOCO_GL=osmesa (software), or play where a display is") from None
        self.cam = mujoco.MjvCamera()
        (camera or Camera()).configure(self.cam, model.body(track_body).id)
        self.shadows = self._shadows_fast(model) if shadows is None else bool(shadows)
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        self.fps, self.frames, self.gif_frames = float(fps), 0, 0
        self.path, self.gif = (None if path is None else Path(path)), (None if gif is None else Path(gif))
        self._mp4 = None if self.path is None else imageio.get_writer(self.path, fps=self.fps, macro_block_size=2)
        self._gif_every = max(1, math.ceil(self.fps / gif_fps - 1e-9))
        self._gif_buffer: list[Any] = []

    def _shadows_fast(self, model: mujoco.MjModel) -> bool:
        """Whether a frame with shadows renders within SLOW_FRAME_S (not so on a software GL such as llvmpipe)."""
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        self.renderer.update_scene(data, self.cam)
        self.renderer.render()  # the first frame allocates the buffers and the shadow map
        start = time.perf_counter()
        self.renderer.render()
        took = time.perf_counter() - start
        if took > SLOW_FRAME_S:
            log.info("shadows off: a frame with shadows took %.0f ms to render here (software OpenGL?); "
                     "shadows=true keeps them", 1000 * took)
        return took <= SLOW_FRAME_S

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.renderer.update_scene(data, self.cam)
        image = self.renderer.render()
        if self._mp4 is not None:
            self._mp4.append_data(image)
        if self.gif is not None and self.frames % self._gif_every == 0:
            self._gif_buffer.append(image.copy())
        self.frames += 1

    def close(self) -> None:
        import imageio.v2 as imageio

        if self._mp4 is not None:
            self._mp4.close()
            self._mp4 = None
        if self.gif is not None and self._gif_buffer:
            imageio.mimsave(self.gif, self._gif_buffer, duration=1000.0 * self._gif_every / self.fps, loop=0)
            self.gif_frames = len(self._gif_buffer)
            self._gif_buffer = []
        self.renderer.close()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Viewer:
    """A FrameSink showing each frame in MuJoCo's passive viewer at wall-clock speed (needs a display).

    Raises ViewerClosed from the frame after the user closed the window.
    """

    def __init__(self, model: mujoco.MjModel, track_body: str, camera: Camera | None = None):
        import mujoco.viewer

        self.model, self.data = model, mujoco.MjData(model)
        self.handle = mujoco.viewer.launch_passive(model, self.data)
        (camera or Camera()).configure(self.handle.cam, model.body(track_body).id)
        self.frames = 0
        self._start: tuple[float, float] | None = None  # (wall clock, sim time) of the first frame

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self.handle.is_running():
            raise ViewerClosed
        with self.handle.lock():
            self.data.qpos[:], self.data.qvel[:], self.data.time = data.qpos, data.qvel, data.time
            mujoco.mj_forward(self.model, self.data)
        if self._start is None:
            self._start = (time.perf_counter(), float(data.time))
        wall, t0 = self._start
        time.sleep(max(0.0, (float(data.time) - t0) - (time.perf_counter() - wall)))
        self.handle.sync()
        self.frames += 1

    def wait_closed(self) -> None:
        """Hold the last frame until the user closes the window."""
        while self.handle.is_running():
            time.sleep(0.05)
        self.handle.close()


def render_video(sim, controller, duration_s: float, path: Path, fps: int = 30) -> bool:
    """Re-run environment 0 from reset and write a 320x240 mp4; False (logged) if rendering fails."""
    try:
        video = VideoWriter(sim.model, path, fps, base_body(sim.graph), width=320, height=240)
    except RenderUnavailable as err:  # no GL context on this machine: skip, say why
        log.info("no video: %s", err)
        return False
    with video:
        play_controller(sim, controller, duration_s, fps, video)
    log.info("video in %s", path)
    return True
