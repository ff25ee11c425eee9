"""`s2r play`: watch a trained policy, a baseline controller or a recorded log, in the viewer or as a video.

    s2r play run=outputs/train/A robot=littledog target=littledog_b member=steps_6.4 out=walk.mp4
    s2r play log=target.mcap out=log.mp4                   # a rollout log, on its robot and board
    s2r play robot=littledog controller=trot terrain=rough out=trot.mp4
    s2r play controller=trot width=320 height=240 fps=15 duration_s=4 out=trot.gif   # a GIF for a README
    s2r play run=outputs/train/A                           # MuJoCo's viewer, where a display exists

What: `run=DIR` (the same as `controller=policy run=DIR`) a training run's deployed policy
(`policies.deploy.policy`: best.pt, else the newest checkpoint; a sweep's run of this
robot); `log=FILE` episode `episode` of an `s2r rollout` log, each frame its logged qpos
set into the model (`transfer.render.play_log`, through `transfer.replay`), on the robot,
base and board it was recorded on, whatever `robot=` says; else the `controller` group.
Where: `target=NAME member=M` runs on a held-out member as `s2r eval` runs it: the
member's board, Params and actuator overrides compiled into the model
(`transfer.evaluate.member_model`), the target's initial-state perturbation (Sim seed
`seed·1000 + member index`, as `s2r rollout`) and, for a policy, its command speed.
Without a target: the `terrain` group. `set=` applies on top of either.
How: `viewer=auto` opens MuJoCo's passive viewer where a display exists (DISPLAY or
WAYLAND_DISPLAY) and no `out=` is given, at wall-clock speed, and holds the last frame
until the window is closed; otherwise it renders offscreen (`MUJOCO_GL=egl`, which `s2r`
sets) a camera tracking the base into `out` (default `<run dir>/play.mp4`): an mp4, or a
GIF only where out ends in `.gif`, and a GIF beside the mp4 with `gif=true`. Frames
sample the motion at `fps` (`transfer.render.frame_rows`); renders of more than 2 s
print a progress line. No offscreen GL and no display is one line naming MUJOCO_GL.

Prints one line and writes `results.json`: `out`, `gif`, `frames`, `fps`, `duration_s`,
the robot's `speed_cm_s`, `distance_m` and `fell` (`transfer.episodes.summarize`), and
the render's `wall_s`, `render_fps` and `realtime_factor`.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from policies.deploy import POLICY_TARGET
from robots.errors import UserError, did_you_mean
from robots.graph import load_robot
from transfer import render
from transfer.apps.common import hydra_app
from transfer.config_nodes import instantiate, parameter_set, terrain_spec
from transfer.episodes import EpisodeLog, feet_xy, foot_geoms, measured_mean, summarize, support_ground
from transfer.replay import log_world
from transfer.sim import Sim
from transfer.targets import Target, perturb_initial_state

log = logging.getLogger(__name__)
VIDEO_SUFFIXES = (".mp4", ".mkv", ".webm", ".mov", ".avi")
DEFAULT_DURATION_S = 10.0


@dataclass
class Scene:
    """What to play: a one-environment Sim, how to drive it, and what it is called."""

    sim: Sim
    kind: str  # policy | controller | log
    label: str  # the controller's name, or the log's
    where: str  # board, or target/member
    duration_s: float | None
    episode: Any = None  # the log's transfer.rollouts.Episode
    controller: Any = None
    info: dict | None = None


@hydra_app("play")
def main(cfg: DictConfig, out: Path) -> dict:
    if cfg.log and cfg.run:
        raise UserError("give log=FILE (replay a log) or run=DIR (watch a policy), not both")
    scene = _log_scene(cfg) if cfg.log else _controller_scene(cfg)
    sim = scene.sim
    rate = 1.0 / (scene.episode.meta.control_dt_s if scene.kind == "log" else sim.dt)
    fps = float(cfg.fps)
    if fps > rate:
        log.warning("fps=%g is above the control rate: %g frames per second", fps, rate)
        fps = rate
    viewer = _use_viewer(cfg.viewer, cfg.out)
    video, gif = (None, None) if viewer else _outputs(cfg.out, bool(cfg.gif), out)
    camera = render.Camera(float(cfg.camera.distance_m), float(cfg.camera.elevation_deg), float(cfg.camera.azimuth_deg))
    base = render.base_body(sim.graph)
    sink: render.Viewer | render.VideoWriter
    if viewer:
        sink = render.Viewer(sim.model, base, camera)
    else:
        shadows = None if cfg.shadows == "auto" else bool(cfg.shadows)
        sink = render.VideoWriter(sim.model, video, fps, base, int(cfg.width), int(cfg.height), camera, gif,
                                  float(cfg.gif_fps), shadows)
    times = _frame_times(scene, fps)
    progress = Progress(len(times))
    track = Track(base)

    def frame(model, data) -> None:
        sink(model, data)
        track(model, data)
        progress()

    start = time.perf_counter()
    closed = False
    try:
        if scene.kind == "log":
            render.play_log(sim, scene.episode, fps, frame, scene.duration_s)
            ep = track.episode_log(sim)
        else:
            ep = render.play_controller(sim, scene.controller, float(scene.duration_s or 0), fps, frame)
    except render.ViewerClosed:
        closed, ep = True, track.episode_log(sim)
    finally:
        if isinstance(sink, render.VideoWriter):
            sink.close()
    wall = time.perf_counter() - start
    progress.done_line()
    if isinstance(sink, render.Viewer) and not closed:
        sink.wait_closed()
    m = summarize(ep) if len(ep.time_s) > 1 else None
    frames = track.frames
    shown = frames / fps
    results = {
        "kind": scene.kind, "robot": sim.graph.name, "controller": scene.label, "where": scene.where,
        **(scene.info or {}),
        "viewer": viewer, "out": None if video is None else str(video), "gif": None if gif is None else str(gif),
        "frames": frames, "gif_frames": getattr(sink, "gif_frames", 0), "fps": fps, "duration_s": shown,
        "width": int(cfg.width), "height": int(cfg.height), "shadows": getattr(sink, "shadows", None),
        "speed_cm_s": None if m is None else measured_mean(m["speed_cm_s"]),
        "distance_m": None if m is None else measured_mean(m["distance_m"]),
        "fell": None if m is None else bool(m["fell"][0]),
        "wall_s": wall, "render_fps": frames / wall if wall > 0 else None,
        "realtime_factor": shown / wall if wall > 0 else None,
    }
    dest = "the viewer" if viewer else " + ".join(str(p) for p in (video, gif) if p is not None)
    speed = "" if m is None else (f"; speed {results['speed_cm_s']:.2f} cm/s, "
                                  + ("fell" if results["fell"] else "no fall"))
    print(f"{sim.graph.name} {scene.label} on {scene.where}: {frames} frames of {shown:.2f} s at {fps:g} fps "
          f"-> {dest} ({results['render_fps'] or 0:.0f} frames/s, {results['realtime_factor'] or 0:.1f}x real time)"
          f"{speed}" + (" (viewer closed early)" if closed else ""))
    return results


def _controller_scene(cfg: DictConfig) -> Scene:
    graph = load_robot(cfg.robot.name)
    target = None if cfg.get("target") is None else Target.from_config(cfg.target)
    if target is None and cfg.member is not None:
        raise UserError(f"member={cfg.member} needs target=NAME: the held-out target it belongs to")
    if target is not None:
        from transfer.evaluate import member_model

        target.check_robot(graph.name)
        k, member = _member(target, cfg.member)
        variant = member.robot_variant(graph)
        sim = Sim(variant, 1, terrain=[member.terrain], models=[member_model(variant, member)], nthread=cfg.nthread,
                  seed=int(cfg.seed) * 1000 + k, reset_hooks=[perturb_initial_state(target.perturbation)])
        where, duration = f"{target.name}/{member.name}", target.duration_s
        info = {"target": target.name, "member": member.name, "board": member.board, "height_cm": member.height_cm}
    else:
        variant = graph
        terrain = terrain_spec(cfg)
        sim = Sim(graph, 1, terrain=terrain, nthread=cfg.nthread, seed=int(cfg.seed))
        where = "flat" if terrain is None else f"{terrain.kind}/{terrain.height_cm:g}cm/seed{terrain.seed}"
        duration, info = DEFAULT_DURATION_S, {"board": "flat" if terrain is None else terrain.kind}
    pset = parameter_set(cfg)
    if pset:
        sim.apply(pset)
    if cfg.run or cfg.controller.get("_target_") == POLICY_TARGET:
        import torch

        from policies.deploy import policy

        torch.set_num_threads(int(cfg.torch_threads))
        speed = target.command_speed_cm_s if target is not None else float(cfg.controller.get("command_speed_cm_s", 10.0))
        controller = policy(variant, sim.model, cfg.run, speed)
        kind, label, info = "policy", "policy", {**info, "run": str(cfg.run), "command_speed_cm_s": speed}
    else:
        controller = instantiate(cfg.controller, graph=variant, model=sim.model)
        kind, label = "controller", cfg.controller._target_.rsplit(".", 1)[-1].removesuffix("Controller").lower()
    duration = float(cfg.duration_s) if cfg.duration_s is not None else duration
    return Scene(sim, kind, label, where, duration, controller=controller, info=info)


def _log_scene(cfg: DictConfig) -> Scene:
    from transfer.logs import read_log

    path = Path(str(cfg.log))
    contents = read_log(path)
    n = len(contents.episodes)
    k = int(cfg.episode)
    if not 0 <= k < n:
        raise UserError(f"episode={k}: {path} has {n} episode{'s' if n != 1 else ''}"
                        + (f" (episode=0 .. {n - 1})" if n else ""))
    episode, info = contents.episodes[k], contents.info[k]
    graph = load_robot(episode.meta.robot)
    if str(cfg.robot.name) != graph.name:
        log.info("playing the log's robot %s (robot=%s is not used with log=)", graph.name, cfg.robot.name)
    variant, terrain = log_world(graph, info.recording)
    sim = Sim(variant, 1, terrain=terrain, nthread=cfg.nthread)
    pset = parameter_set(cfg)
    if pset:
        sim.apply(pset)
    where = "flat" if terrain is None else f"{terrain.kind}/{terrain.height_cm:g}cm/seed{terrain.seed}"
    if episode.meta.target:
        where = f"{episode.meta.target} ({where})"
    label = episode.meta.controller or "log"
    duration = None if cfg.duration_s is None else float(cfg.duration_s)
    return Scene(sim, "log", label, where, duration, episode=episode,
                 info={"log": str(path), "episode": k, "board": "flat" if terrain is None else terrain.kind})


def _member(target: Target, name) -> tuple[int, Any]:
    names = [m.name for m in target.members]
    if name is None:
        log.info("member=null: playing %s, the first member of %s (members: %s)", names[0], target.name,
                 ", ".join(names))
        return 0, target.members[0]
    if str(name) not in names:
        raise UserError(f"member={name}: no such member of target {target.name}{did_you_mean(str(name), names)}; "
                        f"members: {', '.join(names)}")
    k = names.index(str(name))
    return k, target.members[k]


def _frame_times(scene: Scene, fps: float) -> np.ndarray:
    """The times of the frames the playback will show (for the progress line and the duration)."""
    if scene.kind == "log":
        t = np.asarray(scene.episode.signals["time"], float)
        if scene.duration_s is not None:
            t = t[t - t[0] <= scene.duration_s + 1e-9]
    else:
        t = np.arange(int(round(float(scene.duration_s or 0) / scene.sim.dt))) * scene.sim.dt
    return t[render.frame_rows(t, fps)]


def _use_viewer(setting, out) -> bool:
    display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if setting == "auto":
        return display and out is None
    if not isinstance(setting, bool):
        raise UserError(f"viewer={setting}: choose viewer=auto, viewer=true or viewer=false")
    if setting and not display:
        raise UserError("viewer=true needs a display (DISPLAY or WAYLAND_DISPLAY is unset); "
                        "viewer=auto or out=FILE writes a video instead")
    if setting and out is not None:
        raise UserError(f"viewer=true shows the viewer and writes no file; drop out={out} or set viewer=false")
    return setting


def _outputs(out, gif: bool, run_dir: Path) -> tuple[Path | None, Path | None]:
    """(mp4 path or None, gif path or None) of out= and gif=."""
    path = Path(str(out)) if out is not None else run_dir / "play.mp4"
    suffix = path.suffix.lower()
    if suffix not in (*VIDEO_SUFFIXES, ".gif"):
        raise UserError(f"out={path}: a video ends in {', '.join(VIDEO_SUFFIXES)} or .gif")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".gif":
        return None, path
    return path, (path.with_suffix(".gif") if gif else None)


class Track:
    """A FrameSink recording the base's position, up-axis and feet at each frame (a log's speed and falls)."""

    def __init__(self, body: str):
        self.body, self.frames = body, 0
        self.time: list[float] = []
        self.pos: list[np.ndarray] = []
        self.up: list[float] = []
        self.geom_xpos: list[np.ndarray] = []  # (ngeom, 3) per frame, for the feet's ground

    def __call__(self, model, data) -> None:
        b = data.body(self.body)
        self.time.append(float(data.time))
        self.pos.append(b.xpos.copy())
        self.up.append(float(b.xmat[8]))
        self.geom_xpos.append(data.geom_xpos.copy())
        self.frames += 1

    def episode_log(self, sim) -> EpisodeLog:
        """The frames as environment 0's EpisodeLog on sim's board (its ground under the feet)."""
        n = len(self.time)
        pos = np.array(self.pos).reshape(n, 1, 3)
        xy = feet_xy(foot_geoms(sim), np.array(self.geom_xpos).reshape(n, 1, -1, 3), pos[..., :2])
        # ground_height reads every environment's board: environment 0's, the one played, is column 0
        ground = support_ground(sim, np.repeat(xy, sim.num_envs, axis=1))[:, :1]
        return EpisodeLog(np.array(self.time), pos, np.array(self.up).reshape(n, 1), np.zeros((n, 1)),
                          sim.graph.meta.fall_height, np.zeros((n, 1), bool), ground)


class Progress:
    """A progress line on stderr for renders longer than every_s: frames done, rate, time left."""

    def __init__(self, total: int, every_s: float = 2.0):
        self.total, self.every_s, self.done = total, every_s, 0
        self.start = self.last = time.perf_counter()
        self.shown = False
        self.tty = sys.stderr.isatty()

    def __call__(self) -> None:
        self.done += 1
        now = time.perf_counter()
        if now - self.last >= self.every_s:
            self.last, self.shown = now, True
            self._line(now)

    def done_line(self) -> None:
        if self.shown:
            self._line(time.perf_counter())
            if self.tty:
                print(file=sys.stderr)

    def _line(self, now: float) -> None:
        rate = self.done / max(now - self.start, 1e-9)
        left = max(self.total - self.done, 0) / rate if rate else 0.0
        text = f"play: {self.done}/{self.total} frames, {rate:.0f} frames/s, {left:.0f} s left"
        print(("\r" + text) if self.tty else text, end="" if self.tty else "\n", file=sys.stderr, flush=True)
