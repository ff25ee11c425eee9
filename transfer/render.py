"""Offscreen video of environment 0, where MuJoCo can render (EGL/OSMesa); else skipped."""

from __future__ import annotations

import logging
from pathlib import Path

import mujoco
import numpy as np

from transfer.episodes import run_episode

log = logging.getLogger(__name__)


def render_video(sim, controller, duration_s: float, path: Path, fps: int = 30) -> bool:
    """Re-run environment 0 from reset and write an mp4; False (logged) if rendering fails."""
    try:
        import imageio.v2 as imageio

        renderer = mujoco.Renderer(sim.model, 240, 320)
    except Exception as err:  # no GL context on this machine: skip, say why
        log.info("no video: offscreen rendering unavailable (%s)", str(err).splitlines()[0])
        return False
    every = max(1, int(round(1.0 / (fps * sim.dt))))
    frames: list = []
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = 1
    cam.distance, cam.elevation, cam.azimuth = 1.2, -20.0, 120.0

    def frame(k: int) -> None:
        if k % every == 0:
            _, data = sim.data(0)
            renderer.update_scene(data, cam)
            frames.append(np.asarray(renderer.render()))

    run_episode(sim, controller, duration_s, after_step=frame)
    imageio.mimsave(path, frames, fps=fps)
    log.info("video in %s", path)
    return True
