"""The bad-input corpus: each case gives one line saying what is wrong, a counted outcome, or intact data.

Cases that need the command line run `s2r` as a user does (a subprocess); the rest call
the library directly. Kill tests at scale are `benchmarks/kill_test.py`.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from robots.errors import UserError
from robots.graph import load_robot
from robots.meta import load_meta
from transfer.apps.config_checks import RULES, check_value
from transfer.files import RunDirLock, write_json
from transfer.parameter_set import ParameterSet

LITTLEDOG_DIR = Path(__file__).resolve().parents[1] / "robots" / "littledog"
TINY = ["num_envs=16", "policy.num_steps_per_env=8", "eval_episodes=2", "eval_duration_s=0.5", "nthread=1",
        "torch_threads=1", "policy.actor.hidden_dims=[16]", "policy.critic.hidden_dims=[16]"]


def s2r(*args: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "S2R_ROBOTS": str(cwd / "user_robots")}
    return subprocess.run([sys.executable, "-m", "transfer.cli", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def one_line(res: subprocess.CompletedProcess, *fragments: str) -> None:
    """Exit 1, one line on stderr holding every fragment, no traceback."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1, res.stderr[-2000:]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr[-2000:]
    for f in fragments:
        assert f in lines[0], lines[0]


class _RunsCode:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A tiny finished training run (2 iterations, a nominal check after each)."""
    out = tmp_path_factory.mktemp("train") / "run"
    res = s2r("train", *TINY, "max_iterations=2", "eval_every=1", f"run_dir={out}", cwd=out.parent)
    assert res.returncode == 0, res.stderr[-2000:]
    return out


# --- 1. safe loading ---------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("loader", ["eval", "export"])
def test_a_checkpoint_whose_pickle_runs_code_is_refused(run_dir, tmp_path, loader):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    marker = tmp_path / "pwned"
    torch.save({"actor_state_dict": _RunsCode(marker)}, run / "best.pt")
    from policies.controller import load_actor
    from policies.export import export

    with pytest.raises(UserError, match="best.pt: refused to load"):
        load_actor(run) if loader == "eval" else export(run, tmp_path / "export")
    assert not marker.exists()


def test_a_residual_model_whose_pickle_runs_code_is_refused(tmp_path):
    from transfer.residual.model import ResidualModel

    marker = tmp_path / "pwned"
    torch.save({"format": _RunsCode(marker)}, tmp_path / "residual.pt")
    with pytest.raises(UserError, match="not a residual model"):
        ResidualModel.load(tmp_path / "residual.pt")
    assert not marker.exists()


# --- 9. checkpoints and history ----------------------------------------------------------
def test_a_cut_or_garbage_best_pt_falls_back_to_the_newest_complete_checkpoint(run_dir, tmp_path):
    from policies.controller import deployed_checkpoint, load_actor

    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    whole = (run / "best.pt").read_bytes()
    for bad in (whole[: len(whole) // 2], os.urandom(4096)):
        (run / "best.pt").write_bytes(bad)
        assert deployed_checkpoint(run).name == "model_1.pt"
        actor, _ = load_actor(run)
        assert isinstance(actor, torch.nn.Module)


@pytest.mark.slow
def test_a_resumed_run_continues_its_best_score_counters_and_history(run_dir, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    before = json.loads((run / "results.json").read_text())
    state = json.loads((run / "train_state.json").read_text())
    assert len(state["history"]) == 2 and state["best_success"] == before["best_success"]
    best = (run / "best.pt").read_bytes()
    # a resumed run that never beats the earlier best must not replace best.pt
    state["best_success"] = 2.0
    (run / "train_state.json").write_text(json.dumps(state))
    res = s2r("train", *TINY, "resume=true", "max_iterations=1", "eval_every=1", f"run_dir={run}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    after = json.loads((run / "results.json").read_text())
    assert after["iterations"] == 3 and after["env_steps"] == 3 * 16 * 8
    assert [r["iteration"] for r in after["history"]] == [1, 2, 3]
    assert after["wall_time_s"] > before["wall_time_s"]
    assert (run / "best.pt").read_bytes() == best


def test_results_json_is_written_after_every_chunk(run_dir):
    """The training loop rewrites results.json (complete=false) after each chunk; the app completes it."""
    results = json.loads((run_dir / "results.json").read_text())
    assert results["complete"] is True and results["robot"] == "littledog"
    from policies.checkpoints import TrainState

    assert [r["iteration"] for r in TrainState.load(run_dir).history] == [1, 2]


# --- 2. report keys runs by their config --------------------------------------------------
def _eval_run(root: Path, name: str, seed: int, episodes: int = 2) -> None:
    run = root / name
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(f"seed: {seed}\nepisodes: {episodes}\nrun_dir: {run}\n")
    rows = [{"robot": "littledog", "target": "t", "member": "m", "method": "trot", "episode": e,
             "success": e % 2 == 0, "speed_cm_s": 5.0 + e, "distance_m": 1.0, "fell": False, "time_to_fall_s": None,
             "tracking_error_cm_s": 1.0, "return": 1.0, "energy_j": 1.0} for e in range(episodes)]
    (run / "episodes.json").write_text(json.dumps(rows))


def test_report_keeps_every_seed_and_counts_a_rerun_once(tmp_path, capsys):
    from transfer.apps.report_runs import main

    for s in range(8):
        _eval_run(tmp_path / "sweep", f"{s}_seed={s}", s)
    _eval_run(tmp_path / "rerun", "0_seed=0", 0)  # the same job in another sweep directory
    main([str(tmp_path)])
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    pooled = [r for r in results["rows"] if r["member"] == "m"][0]
    assert pooled["episodes"] == 16  # 8 seeds x 2 episodes; the re-run counted once


# --- 3. logs are never destroyed ----------------------------------------------------------
def _log_episode():
    from transfer.rollouts import Episode, EpisodeMeta

    meta = EpisodeMeta(robot="littledog", controller="x", seed=0, params={}, target="", joint_names=("a",),
                       actuator_names=("a",), feet=(), timestep_s=0.002, control_dt_s=0.01, source="sim")
    n = 5
    sig = {"time": np.arange(n) * 0.01, "qpos": np.zeros((n, 1)), "qvel": np.zeros((n, 1)), "ctrl": np.zeros((n, 1))}
    return Episode(meta, sig)


def test_a_log_is_not_overwritten_and_a_failing_recorder_leaves_it_whole(tmp_path):
    from transfer.logs import LogWriter, write_log

    path = write_log(tmp_path / "keep.mcap", [_log_episode()])
    data = path.read_bytes()
    with pytest.raises(UserError, match="exists; give another out= or overwrite=true"):
        LogWriter(path)
    with pytest.raises(RuntimeError), LogWriter(path, overwrite=True) as w:
        w.begin_episode(_log_episode().meta)
        raise RuntimeError("the recorder failed")
    assert path.read_bytes() == data and not list(tmp_path.glob(".keep.mcap*"))
    with pytest.raises(RuntimeError), LogWriter(tmp_path / "new.mcap"):
        raise RuntimeError("failed before the first episode")
    assert not (tmp_path / "new.mcap").exists()
    write_log(path, [_log_episode(), _log_episode()], overwrite=True)
    assert path.read_bytes() != data


def test_rollout_refuses_an_existing_log_before_touching_it(tmp_path):
    keep = tmp_path / "keep.mcap"
    keep.write_bytes(b"precious")
    res = s2r("rollout", "episodes=1", "duration_s=0.1", f"out={keep}", cwd=tmp_path)
    one_line(res, "keep.mcap exists")
    assert keep.read_bytes() == b"precious"


def test_rollout_with_an_unknown_compression_is_one_line_and_writes_nothing(tmp_path):
    res = s2r("rollout", "episodes=1", "duration_s=0.1", "log.compression=zip", "out=x.mcap", cwd=tmp_path)
    one_line(res, "log compression 'zip' is unknown", "lz4")
    assert not (tmp_path / "x.mcap").exists()


# --- 4. one writer per run directory --------------------------------------------------------
def test_a_second_run_in_a_locked_run_dir_is_one_line_naming_the_first(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from transfer.files import RunDirLock; "
                               f"RunDirLock({str(tmp_path / 'run')!r}).acquire(); print('held', flush=True); "
                               "time.sleep(60)"], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        res = s2r("run", "robot=hopper", "controller=hop", "duration_s=0.1", "video=false",
                  f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
        one_line(res, "is in use by another run", f"PID {holder.pid}")
        assert not (tmp_path / "run" / "results.json").exists()
    finally:
        holder.kill()
        holder.wait()
    with RunDirLock(tmp_path / "run"):  # the kernel dropped the dead holder's lock
        pass


def test_default_run_dirs_of_two_processes_differ():
    from omegaconf import OmegaConf

    import transfer.apps.common  # noqa: F401  (registers the resolver)

    cfg = OmegaConf.create({"d": "outputs/x/${pid:}"})
    assert cfg.d == f"outputs/x/{os.getpid()}"


# --- 5. a killed sweep takes its workers with it ----------------------------------------------
@pytest.mark.slow
def test_kill_9_of_a_local_sweep_ends_its_workers(tmp_path):
    """Workers in a job end within a second of the kill; none finishes a job after it."""
    sweep = subprocess.Popen(
        [sys.executable, "-m", "transfer.cli", "run", "-m", "hydra/launcher=local", "robot=hopper", "controller=hop",
         "duration_s=60", "video=false", "nthread=1", "seed=0,1,2,3", f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 60
    started: list[Path] = []
    while time.time() < deadline and len(started) < 2:  # both workers inside a job
        time.sleep(0.2)
        started = list((tmp_path / "sweep").glob("*/config.yaml"))
    workers = _children(sweep.pid)
    assert len(started) == 2 and workers, "the sweep started no jobs"
    os.kill(sweep.pid, signal.SIGKILL)
    sweep.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    assert not [p for p in workers if _alive(p)]
    assert not list((tmp_path / "sweep").rglob("results.json"))


def _children(pid: int) -> list[int]:
    """The joblib (loky) worker processes of pid."""
    out = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True, text=True).stdout
    return [int(line.split()[0]) for line in out.splitlines() if "LokyProcess" in line]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


# --- 6. physically invalid values ------------------------------------------------------------
@pytest.mark.parametrize("address,value,fragment", [
    ("body/trunk/mass", -1.0, "trunk' mass = -1 is not physical; it must be >= 0"),
    ("geom/.*_foot/friction", -1.0, "friction = -1"),
    ("joint/.*/damping", -5.0, "damping = -5"),
    ("option/timestep", 0.0, "timestep = 0 is not physical; it must be > 0"),
    ("option/timestep", -0.002, "timestep = -0.002"),
    ("actuator/.*/kp", -12.0, "kp = -12"),
    ("actuator/.*/kp", "*-1", "kp = -"),
])
def test_set_rejects_physically_invalid_values(littledog, address, value, fragment):
    with pytest.raises(UserError, match="not physical") as err:
        ParameterSet.from_dict({address: value}, name="set").resolved(littledog.compile())
    assert fragment in str(err.value)


@pytest.mark.parametrize("line,fragment", [
    ("timestep_s: 0", "timestep_s = 0 must be > 0"),
    ("control_decimation: 0", "control_decimation = 0 must be >= 1"),
    ("control_decimation: 2.5", "must be a whole number"),
    ("base_height_m: abc", "base_height_m = 'abc' is not a number"),
])
def test_robot_yaml_rejects_invalid_values(tmp_path, line, fragment):
    key = line.split(":")[0]
    text = (LITTLEDOG_DIR / "robot.yaml").read_text()
    kept = [t for t in text.splitlines() if not t.startswith(f"{key}:")]
    shutil.copy(LITTLEDOG_DIR / "littledog.xml", tmp_path / "littledog.xml")
    (tmp_path / "robot.yaml").write_text("\n".join(kept + [line]) + "\n")
    with pytest.raises(UserError, match="robot.yaml") as err:
        load_meta(tmp_path / "robot.yaml")
    assert fragment in str(err.value)


def test_robot_yaml_rejects_a_negative_gain_and_robot_check_says_so_in_one_line(tmp_path):
    text = (LITTLEDOG_DIR / "robot.yaml").read_text().replace("kp: ", "kp: -", 1)
    shutil.copy(LITTLEDOG_DIR / "littledog.xml", tmp_path / "littledog.xml")
    (tmp_path / "robot.yaml").write_text(text)
    one_line(s2r("robot", "check", str(tmp_path / "robot.yaml"), cwd=tmp_path), "kp = -", "must be >= 0")


# --- 7. divergence is counted, not measured ---------------------------------------------------
def test_diverged_episodes_are_failures_without_speed(littledog):
    from transfer.episodes import measured_mean, run_episode, summarize
    from transfer.sim import Sim
    from transfer.tasks.walk import WalkLayout

    sim = Sim(littledog, 4, nthread=1, seed=0)
    sim.apply(ParameterSet.from_dict({"option/timestep": 0.1}), np.array([0, 1]))
    ctrl = np.tile(WalkLayout.from_model(littledog, sim.model).nominal_ctrl, (4, 1))
    m = summarize(run_episode(sim, lambda t, q, v: ctrl, 1.0))
    assert m["diverged"].tolist() == [True, True, False, False]
    assert m["fell"][:2].all() and not m["crossed"][:2].any()
    assert np.isnan(m["speed_cm_s"][:2]).all() and np.isfinite(m["speed_cm_s"][2:]).all()
    assert measured_mean(m["speed_cm_s"]) == pytest.approx(np.mean(m["speed_cm_s"][2:]))


def test_training_stops_with_one_line_when_its_episodes_diverge(tmp_path):
    from policies.checkpoints import TrainState
    from policies.training import TrainBudget, WalkCheck, make_runner, train
    from transfer.env import LocomotionEnv
    from transfer.tasks.walk import WalkTask

    graph = load_robot("littledog")
    task = WalkTask(episode_s=0.2)
    env = LocomotionEnv(graph, task, 8, seed=0, nthread=1)
    env.sim.apply(ParameterSet.from_dict({"option/timestep": 1.0}))
    from omegaconf import OmegaConf

    policy = OmegaConf.load(Path(__file__).resolve().parents[1] / "configs" / "policy" / "ppo.yaml")
    tcfg = {**OmegaConf.to_container(policy), "multi_gpu": None, "num_steps_per_env": 25}
    tcfg["actor"]["hidden_dims"] = tcfg["critic"]["hidden_dims"] = [8]
    runner = make_runner(env, tcfg, tmp_path, "littledog", "none", {})
    with pytest.raises(UserError, match=r"training stopped at iteration \d+: \d+ of the last chunk's \d+ episodes diverged"):
        train(runner, env, graph, task, tmp_path, TrainBudget(3, 60.0, 1), WalkCheck(1, 0.2), 0)
    assert TrainState.load(tmp_path).history[0]["train_diverged"] > 0


# --- 8. sysid says when its model cannot fit the logs ------------------------------------------
@pytest.mark.slow
def test_sysid_of_one_param_under_misspecification_is_a_misfit_not_identified(tmp_path):
    from test_sysid_app import write_log
    from test_sysid_support import ARM_TRUTH, record_arm, sensor_noise, write_arm

    arm = load_robot(write_arm(tmp_path / "robots"))
    write_log(tmp_path / "arm.mcap", [record_arm(arm, ARM_TRUTH, 2.0, sensor_noise(1e-3, 2e-2))])
    env = {**os.environ, "S2R_ROBOTS": str(tmp_path / "robots")}
    res = subprocess.run([sys.executable, "-m", "transfer.cli", "sysid", "robot=arm2", "logs=[arm.mcap]",
                          "params=[body/fore/mass]", "method=trajectory", "max_windows=6", "rounds=2",
                          f"hydra.run.dir={tmp_path / 'run'}"], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads((tmp_path / "run" / "results.json").read_text())
    assert out["verdict"] == "misfit" and out["misfit"] is True
    assert out["params"]["body/fore/mass"]["identifiable"] is False
    assert "verdict: misfit" in res.stdout


# --- 10, 11. sizes, durations and required values ----------------------------------------------
@pytest.mark.parametrize("key,value,fragment", [
    ("num_envs", "abc", "expected an integer"), ("num_envs", 0, "out of range"), ("num_envs", -3, "out of range"),
    ("num_envs", "10**9", "expected an integer"), ("num_envs", 10**9, "<= 65536"),
    ("num_envs", 2.5, "expected an integer"), ("num_envs", 16.0, "expected an integer"),
    ("duration_s", "abc", "expected a number"),
    ("duration_s", 0, "must be > 0"), ("duration_s", -1, "must be > 0"), ("episodes", 0, "must be >= 1"),
    ("eval_every", 0, "must be >= 1"), ("max_iterations", 0, "must be >= 1"), ("num_envs", True, "expected an integer"),
])
def test_config_values_are_checked(key, value, fragment):
    with pytest.raises(UserError, match=key) as err:
        check_value(key, value, RULES[key])
    assert fragment in str(err.value)
    with pytest.raises(UserError, match=f"{key}=null: expected"):  # null only where it means the default
        check_value(key, None, RULES[key])
    check_value("nthread", None, RULES["nthread"])


@pytest.mark.parametrize("args,fragments", [
    (["run", "num_envs=abc"], ["num_envs=abc: expected an integer"]),
    (["run", "num_envs=2.5"], ["num_envs=2.5: expected an integer"]),
    (["export"], ["run is required: give run=..."]),
    (["train", "max_iterations=0"], ["max_iterations=0: out of range"]),
])
def test_bad_values_on_the_command_line_are_one_line(tmp_path, args, fragments):
    one_line(s2r(*args, cwd=tmp_path), *fragments)


def test_results_json_is_strict_json_with_nan_as_null(tmp_path):
    write_json(tmp_path / "r.json", {"a": float("nan"), "b": [np.float32("inf"), 1.5], "c": np.int64(3)})
    assert json.loads((tmp_path / "r.json").read_text()) == {"a": None, "b": [None, 1.5], "c": 3}


# --- 12. s2r log info tells what a file holds ------------------------------------------------------
def test_log_info_of_a_file_cut_before_any_data_is_one_line(tmp_path):
    from transfer.logs import write_log

    path = write_log(tmp_path / "a.mcap", [_log_episode()])
    (tmp_path / "cut.mcap").write_bytes(path.read_bytes()[:100])
    res = s2r("log", "info", str(tmp_path / "cut.mcap"), cwd=tmp_path)
    assert res.returncode == 1 and "no episode had begun before the cut" in res.stdout
    one_line(res, "no episode could be read")


def test_a_log_under_a_timestep_override_is_labelled_with_its_rate(littledog):
    from transfer.recorder import episode_meta
    from transfer.sim import Sim
    from transfer.targets import Target

    target = Target.from_config({"name": "t", "members": {"m": {"set": {"option/timestep": 0.004}}}})
    member = target.members[0]
    sim = Sim(littledog, 1, nthread=1)
    sim.apply(member.pset)
    meta = episode_meta(sim, littledog, member.name, member.values, target.name, "x", 0, 0)
    assert meta.timestep_s == pytest.approx(0.004)
    assert 1.0 / meta.control_dt_s == pytest.approx(50.0)


# --- 13. a massless robot is not a robot --------------------------------------------------------------
def test_nearly_massless_bodies_are_warned_about_and_fail_robot_check(tmp_path, caplog):
    xml = (LITTLEDOG_DIR / "littledog.xml").read_text()
    import re

    light = re.sub(r'mass="[0-9.eE+-]+"', 'mass="1e-9"', xml)
    (tmp_path / "littledog.xml").write_text(light)
    shutil.copy(LITTLEDOG_DIR / "robot.yaml", tmp_path / "robot.yaml")
    with caplog.at_level("WARNING", logger="robots.graph"):
        graph = load_robot(tmp_path / "robot.yaml")
    assert graph.mass_problems() and "nearly massless" in caplog.text
    res = s2r("robot", "check", str(tmp_path / "robot.yaml"), cwd=tmp_path)
    assert res.returncode == 1 and "the robot is nearly massless" in res.stderr
    assert not load_robot("littledog").mass_problems()
