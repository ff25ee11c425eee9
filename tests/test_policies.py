"""The rsl_rl VecEnv, training, resume after a kill, and the ONNX export round trip."""

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from robots.graph import load_robot
from transfer.dr import build_dr
from transfer.env import LocomotionEnv
from transfer.tasks.walk import WalkTask

MASS_DR = {"trunk_mass": {"_target_": "transfer.dr.ParamTerm", "param": "body/trunk/mass",
                          "low": 0.8, "high": 1.2, "mode": "scale"}}
TINY = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5",
        "nthread=1", "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]"]


@pytest.fixture(scope="module")
def env():
    return LocomotionEnv(load_robot("littledog"), WalkTask(episode_s=0.3), 8, dr=build_dr(MASS_DR),
                         seed=0, nthread=1, history_len=3)


def test_observation_groups_and_privileged_params_read_back_from_the_batch(env):
    obs = env.get_observations()
    nu = env.num_actions
    width = 8 + 3 * nu + 2  # + gait phase (sin, cos) of the trot prior
    assert obs["policy"].shape == (8, width)
    assert obs["history"].shape == (8, 3 * width)
    true = env.sim.read("body/trunk/mass")[:, 0, 0] / env.sim.nominal("body/trunk/mass")[0, 0] - 1.0
    assert np.allclose(env.params_obs[:, 0], true)
    assert np.ptp(true) > 0.01  # environments really differ
    critic = obs["critic"].numpy()
    assert np.allclose(critic[:, obs["policy"].shape[1] + 3], true, atol=1e-6)


def test_time_outs_are_reported_and_envs_reset_themselves(env):
    steps = env.max_episode_length
    for _ in range(steps):
        _, rew, dones, extras = env.step(torch.zeros(8, env.num_actions))
    assert dones.all() and extras["time_outs"].all()
    assert (env.episode_length_buf == 0).all()
    assert "/episode/fall_rate" in extras["log"]
    assert torch.isfinite(rew).all()


def test_heading_commands_steer_towards_the_heading_within_the_yaw_rate_limits():
    task = WalkTask(heading_gain=1.0, command_heading_rad=(-0.5, 0.5), command_yaw_rad_s=(-0.3, 0.3))
    cmd = np.array([[0.1, 0.0], [0.1, 0.0], [0.05, 3.0]])
    out = task.policy_command(cmd, np.array([0.1, -1.0, -3.0]))  # -3 -> 3: 0.28 rad the short way
    assert out[:, 0] == pytest.approx(cmd[:, 0])
    assert out[:, 1] == pytest.approx([-0.1, 0.3, -0.2832], abs=1e-3)
    drawn = task.sample_commands(np.random.default_rng(0), 100)[:, 1]
    assert drawn.min() >= -0.5 and drawn.max() <= 0.5
    assert WalkTask().policy_command(cmd, np.zeros(3)) is cmd  # yaw-rate commands pass through


def test_set_dr_restarts_the_envs_on_new_boards():
    from transfer.terrain import TerrainSpec

    e = LocomotionEnv(load_robot("littledog"), WalkTask(episode_s=0.3), 4, dr=build_dr(MASS_DR), seed=0, nthread=1)
    for _ in range(5):
        e.step(torch.zeros(4, e.num_actions))
    assert e.env_steps == 20
    boards = [TerrainSpec("slope", 4.0, s, (4.0, 2.0)) for s in range(4)]
    e.set_dr(build_dr(MASS_DR), terrain=boards)
    assert e.has_terrain and (e.episode_length_buf == 0).all()
    obs, rew, _, _ = e.step(torch.zeros(4, e.num_actions))
    assert torch.isfinite(rew).all() and obs["critic"].shape[0] == 4


def _train(tmp_path: Path, *extra: str, wait: bool = True):
    cmd = [sys.executable, "-m", "transfer.cli", "train", *TINY, f"run_dir={tmp_path}", *extra]
    if wait:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.mark.slow
def test_killed_training_resumes_from_its_last_checkpoint(tmp_path):
    proc = _train(tmp_path, "max_iterations=1000", "eval_every=1000", "policy.save_interval=1", wait=False)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(tmp_path.glob("model_*.pt"))) < 3:
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # the kill may land inside torch.save: that file is incomplete and resume skips it
    done = sorted(int(p.stem.split("_")[1]) for p in tmp_path.glob("model_*.pt") if zipfile.is_zipfile(p))
    assert len(done) >= 2, "training made no checkpoints before the kill"
    res = _train(tmp_path, "resume=true", "max_iterations=2", "eval_every=2")
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"resumed from model_{done[-1]}.pt at iteration {done[-1] + 1}" in res.stdout
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["iterations"] == done[-1] + 3
    assert (tmp_path / f"model_{done[-1] + 2}.pt").is_file()


@pytest.mark.slow
def test_training_writes_results_and_the_onnx_export_matches_torch(tmp_path):
    ort = pytest.importorskip("onnxruntime")
    res = _train(tmp_path, "max_iterations=2", "eval_every=2")
    assert res.returncode == 0, res.stderr[-2000:]
    results = json.loads((tmp_path / "results.json").read_text())
    for key in ("wall_time_s", "env_steps", "success_rate", "speed_cm_s", "time_to_walk_s"):
        assert key in results
    assert results["env_steps"] == 2 * 16 * 8
    from policies.controller import load_actor
    from policies.export import export

    meta = export(tmp_path, tmp_path / "export")
    actor, _ = load_actor(tmp_path)
    obs = torch.randn(5, meta["obs_dim"])
    from tensordict import TensorDict

    with torch.inference_mode():
        want = actor(TensorDict({"policy": obs}, batch_size=[5])).numpy()
    sess = ort.InferenceSession(str(tmp_path / "export" / "policy.onnx"))
    got = sess.run(["actions"], {"obs": obs.numpy()})[0]
    assert np.allclose(got, want, atol=1e-5)
    jit = torch.jit.load(str(tmp_path / "export" / "policy.pt"))
    assert np.allclose(jit(obs).detach().numpy(), want, atol=1e-6)
    assert meta["joint_order"][0] == "FL_hip_abd" and meta["control_rate_hz"] == 100.0


def test_latest_checkpoint_skips_a_file_cut_off_while_saving(tmp_path):
    from policies.controller import latest_checkpoint

    for it in (4, 9):
        torch.save({"it": it}, tmp_path / f"model_{it}.pt")
    whole = (tmp_path / "model_9.pt").read_bytes()
    (tmp_path / "model_12.pt").write_bytes(whole[: len(whole) // 2])  # killed mid-write
    assert latest_checkpoint(tmp_path).name == "model_9.pt"


def test_final_observations_are_those_before_the_reset():
    e = LocomotionEnv(load_robot("littledog"), WalkTask(episode_s=0.05), 4, seed=0, nthread=1, final_obs=True)
    for _ in range(e.max_episode_length - 1):
        _, _, dones, extras = e.step(torch.zeros(4, e.num_actions))
        assert not dones.any() and "final_obs" not in extras
    before = e.sim.qpos.copy()
    obs, _, dones, extras = e.step(torch.zeros(4, e.num_actions))
    assert dones.all()
    final = extras["final_obs"]["policy"].numpy()
    assert not np.allclose(final, obs["policy"].numpy())  # the returned obs are of the reset envs
    assert not np.allclose(before, e.sim.qpos)


@pytest.mark.slow
def test_sac_trains_through_rsl_rls_off_policy_runner(tmp_path):
    res = _train(tmp_path, "policy=sac", "max_iterations=3", "eval_every=3",
                 "policy.algorithm.num_warmup_transitions=32", "policy.algorithm.batch_size=64",
                 "policy.algorithm.num_updates=2")
    assert res.returncode == 0, res.stderr[-2000:]
    info = json.loads((tmp_path / "policy.json").read_text())
    assert info["algorithm"] == "SAC"
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["iterations"] == 3 and results["env_steps"] == 3 * 16 * 8
    from tensordict import TensorDict

    from policies.controller import load_actor

    actor, _ = load_actor(tmp_path)
    with torch.inference_mode():
        a = actor(TensorDict({"policy": 10 * torch.randn(64, info["obs_dims"]["policy"])}, batch_size=[64]))
    assert a.abs().max() <= 1.0  # the squashed Gaussian's deterministic action


class _RunsCode:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.mark.slow
def test_resume_refuses_a_checkpoint_whose_pickle_runs_code(tmp_path):
    marker = tmp_path / "pwned"
    torch.save({"actor_state_dict": _RunsCode(marker), "iter": 5}, tmp_path / "model_5.pt")
    res = _train(tmp_path, "resume=true", "max_iterations=1", "eval_every=1")
    assert res.returncode == 1
    assert not marker.exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "model_5.pt: refused to load" in lines[0], res.stderr[-2000:]
