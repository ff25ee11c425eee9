"""`s2r play`: a baseline, a log and a trained policy watched as videos; `controller=policy run=DIR`.

Offscreen rendering (EGL) is checked once: where it is unavailable the pixel parts skip
with the reason, and the replay and controller parts still run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robots.errors import UserError
from robots.graph import load_robot

TINY_TRAIN = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5", "nthread=1",
              "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]",
              "max_iterations=1", "eval_every=1"]
SMALL = ["width=160", "height=120", "shadows=false", "nthread=1"]


def s2r(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots"), "MUJOCO_GL": "egl"}
    env.pop("DISPLAY", None)
    env.pop("WAYLAND_DISPLAY", None)
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=180)


@pytest.fixture(scope="module")
def offscreen(tmp_path_factory) -> str | None:
    """Why offscreen rendering fails here, asked in a process that sets MUJOCO_GL=egl first (None: it works)."""
    probe = subprocess.run([sys.executable, "-c", "import os; os.environ.setdefault('MUJOCO_GL', 'egl'); "
                            "from transfer.render import offscreen_unavailable as u; print(u() or '')"],
                           capture_output=True, text=True, timeout=60, cwd=Path(__file__).resolve().parents[1])
    return probe.stdout.strip() or None


def needs_pixels(offscreen: str | None, run: subprocess.CompletedProcess) -> None:
    """Skip where rendering is unavailable, after checking that play said so in one line."""
    if offscreen is None:
        assert run.returncode == 0, run.stderr[-2000:]
        return
    assert run.returncode == 1 and run.stderr.count("\n") == 1 and "MUJOCO_GL" in run.stderr, run.stderr
    pytest.skip(f"offscreen rendering unavailable here: {offscreen}")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("train")
    r = s2r("train", "robot=littledog", *TINY_TRAIN, f"run_dir={root / 'run'}", cwd=root)
    assert r.returncode == 0, r.stderr[-2000:]
    return root / "run"


@pytest.fixture(scope="module")
def steps_log(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("log")
    r = s2r("rollout", "robot=littledog", "controller=trot", "target=littledog_b", "member=steps_6.4", "episodes=1",
            "duration_s=0.5", "nthread=1", "log.view_hz=0", f"out={root / 'steps.mcap'}",
            f"hydra.run.dir={root / 'rollout'}", cwd=root)
    assert r.returncode == 0, r.stderr[-2000:]
    return root / "steps.mcap"


def test_frames_sample_the_motion_at_fps_whatever_the_control_rate():
    from transfer.render import frame_rows

    t = 3.0 + np.arange(100) * 0.01  # 1 s at 100 Hz, starting at 3 s
    rows = frame_rows(t, 30)
    assert len(rows) == 30 and rows[0] == 0
    assert np.abs(t[rows] - (3.0 + np.arange(30) / 30)).max() <= 0.005  # the nearest sample to each frame time
    assert np.array_equal(frame_rows(t, 500), np.arange(100))  # above the rate: every sample, once


def test_play_of_a_baseline_writes_an_mp4_and_a_gif_of_the_expected_frames(tmp_path, offscreen):
    import imageio.v2 as imageio

    r = s2r("play", "robot=littledog", "controller=trot", "terrain=rough", "duration_s=1", "fps=20", "gif=true",
            *SMALL, "out=trot.mp4", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    needs_pixels(offscreen, r)
    res = json.loads((tmp_path / "run" / "results.json").read_text())
    assert res["frames"] == 20 and res["out"] == "trot.mp4" and res["gif"] == "trot.gif"
    assert res["board"] == "rough" and res["controller"] == "trot" and res["speed_cm_s"] > 0
    assert res["render_fps"] > 0 and res["duration_s"] == pytest.approx(1.0)
    video = imageio.get_reader(tmp_path / "trot.mp4")
    assert video.count_frames() == 20 and video.get_data(0).shape == (120, 160, 3)
    gif = imageio.mimread(tmp_path / "trot.gif")
    assert len(gif) == res["gif_frames"] == 10  # every 2nd frame: at most gif_fps=15
    assert "20 frames of 1.00 s at 20 fps" in r.stdout


def test_play_of_a_log_replays_its_qpos_on_its_board_frame_by_frame(steps_log):
    from transfer.logs import read_log
    from transfer.render import frame_rows, play_log
    from transfer.replay import log_world
    from transfer.sim import Sim

    contents = read_log(steps_log)
    episode, info = contents.episodes[0], contents.info[0]
    variant, terrain = log_world(load_robot(episode.meta.robot), info.recording)
    assert terrain is not None and (terrain.kind, terrain.height_cm, terrain.seed) == ("steps", 6.4, 1020)
    sim = Sim(variant, 1, terrain=terrain, nthread=1)
    shown: list[np.ndarray] = []
    rows = play_log(sim, episode, 25, lambda model, data: shown.append(data.qpos.copy()))
    assert np.array_equal(rows, frame_rows(episode.signals["time"], 25)) and len(rows) == 13
    assert np.array_equal(np.array(shown), episode.signals["qpos"][rows].astype(float))
    with pytest.raises(UserError, match="another robot or base"):
        play_log(Sim(load_robot("hopper"), 1, nthread=1), episode, 25, lambda model, data: None)


REFERENCE = """
import os, sys; os.environ['MUJOCO_GL'] = 'egl'
import imageio.v2 as imageio
from robots.graph import load_robot
from transfer.logs import read_log
from transfer.render import VideoWriter, base_body
from transfer.replay import log_world
from transfer.replay import set_logged_state
from transfer.sim import Sim
log = read_log(sys.argv[1]); ep, info = log.episodes[0], log.info[0]
variant, terrain = log_world(load_robot(ep.meta.robot), info.recording)
sim = Sim(variant, 1, terrain=terrain, nthread=1)
for k, (name, dz) in enumerate([('first.gif', 0.0), ('lifted.gif', 0.1)]):
    q = ep.signals['qpos'][:1].astype(float).copy(); q[0, 2] += dz
    set_logged_state(sim, q, ep.signals['qvel'][:1], ep.signals['time'][:1])
    with VideoWriter(sim.model, None, 10, base_body(variant), 160, 120, gif=name, shadows=False) as w:
        w(*sim.data(0))
"""


def test_play_of_a_log_writes_a_gif_whose_first_frame_is_the_logged_pose(tmp_path, steps_log, offscreen):
    import imageio.v2 as imageio

    r = s2r("play", f"log={steps_log}", "fps=10", *SMALL, "out=log.gif", f"hydra.run.dir={tmp_path / 'run'}",
            cwd=tmp_path)
    needs_pixels(offscreen, r)
    res = json.loads((tmp_path / "run" / "results.json").read_text())
    assert res["kind"] == "log" and res["board"] == "steps" and res["out"] is None and res["gif"] == "log.gif"
    frames = np.array(imageio.mimread(tmp_path / "log.gif"), float)[..., :3]
    assert len(frames) == res["frames"] == 5
    ref = subprocess.run([sys.executable, "-c", REFERENCE, str(steps_log)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=60, env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    assert ref.returncode == 0, ref.stderr[-2000:]
    first, lifted = (np.array(imageio.mimread(tmp_path / n), float)[0, ..., :3] for n in ("first.gif", "lifted.gif"))
    assert np.abs(frames[0] - first).mean() < 1.0 < np.abs(frames[0] - lifted).mean()


@pytest.mark.slow
def test_controller_policy_runs_a_trained_run_in_s2r_run_and_play(tmp_path, tiny_run, offscreen):
    r = s2r("run", "robot=littledog", "controller=policy", f"run={tiny_run}", "duration_s=0.5", "video=false",
            "nthread=1", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads((tmp_path / "run" / "results.json").read_text())
    assert res["controller"] == "policy" and res["falls"] == 0 and np.isfinite(res["speed_cm_s"])
    r = s2r("play", f"run={tiny_run}", "robot=littledog", "target=littledog_b", "member=steps_6.4", "duration_s=0.5",
            "fps=10", *SMALL, "out=walk.mp4", f"hydra.run.dir={tmp_path / 'play'}", cwd=tmp_path)
    needs_pixels(offscreen, r)
    res = json.loads((tmp_path / "play" / "results.json").read_text())
    assert (res["kind"], res["member"], res["board"], res["frames"]) == ("policy", "steps_6.4", "steps", 5)
    assert res["command_speed_cm_s"] == 10.0 and (tmp_path / "walk.mp4").stat().st_size > 0


def test_controller_policy_is_the_runs_deployed_policy_and_a_bad_run_is_one_line(tmp_path, tiny_run):
    from policies.deploy import from_run, policy
    from transfer.sim import Sim
    from transfer.targets import Target

    graph = load_robot("littledog")
    sim = Sim(graph, 2, nthread=1)
    mine = policy(graph, sim.model, str(tiny_run), 10.0)
    theirs = from_run(tiny_run, Target.from_config({"name": "t"})).make_controller(graph, sim.model)
    assert np.array_equal(mine(sim.time, sim.qpos, sim.qvel), theirs(sim.time, sim.qpos, sim.qvel))
    (tmp_path / "empty").mkdir()
    for run, message in [(None, "needs run=DIR"), (tmp_path / "missing", "no such directory"),
                         (tmp_path / "empty", "no policy.json")]:
        with pytest.raises(UserError, match=message):
            policy(graph, sim.model, run)
    r = s2r("run", "controller=policy", f"run={tmp_path / 'missing'}", "duration_s=0.1", "video=false",
            f"hydra.run.dir={tmp_path / 'out'}", cwd=tmp_path)
    assert r.returncode == 1 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("s2r: error: run=") and "no such directory" in r.stderr


def test_viewer_shows_each_frame_at_wall_clock_speed_and_stops_when_closed(monkeypatch):
    import mujoco.viewer

    from transfer.apps.play import _use_viewer
    from transfer.render import Viewer, ViewerClosed, base_body, play_controller
    from transfer.sim import Sim

    class Handle:  # mujoco.viewer's passive handle, without a window
        def __init__(self, model, data):
            self.data, self.cam, self.synced, self.open = data, mujoco.MjvCamera(), [], True

        def is_running(self):
            return self.open

        def lock(self):
            import contextlib

            return contextlib.nullcontext()

        def sync(self):
            self.synced.append(self.data.qpos.copy())
            self.open = len(self.synced) < 4

    monkeypatch.setattr(mujoco.viewer, "launch_passive", Handle)
    graph = load_robot("hopper")
    sim = Sim(graph, 1, nthread=1)
    viewer = Viewer(sim.model, base_body(graph))
    assert viewer.handle.cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING
    seen: list[np.ndarray] = []

    def sink(model, data):
        viewer(model, data)
        seen.append(data.qpos.copy())

    with pytest.raises(ViewerClosed):
        play_controller(sim, lambda t, q, v: np.zeros((1, sim.model.nu)), 1.0, 50, sink)
    assert len(viewer.handle.synced) == 4 and np.array_equal(np.array(viewer.handle.synced), np.array(seen))
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("DISPLAY", ":0")
    assert _use_viewer("auto", None) and not _use_viewer("auto", "walk.mp4")
    monkeypatch.delenv("DISPLAY")
    assert not _use_viewer("auto", None)
    with pytest.raises(UserError, match="needs a display"):
        _use_viewer(True, None)
