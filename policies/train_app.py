"""`s2r train`: PPO (rsl_rl's OnPolicyRunner, used as is) on the batched simulator.

    s2r train robot=littledog task=walk dr=littledog                 # time_budget_s=900
    s2r train run_dir=outputs/train/a resume=true                    # continue a run
    s2r train dr=none terrain=flat max_iterations=300

Trains in chunks of `eval_every` iterations; after each chunk the policy is evaluated on
the nominal robot on flat ground (`eval_episodes` episodes of `eval_duration_s` at the
walking command) and a one-line progress report is printed: iteration, env steps/s,
mean reward, nominal success and speed, ETA. Stops at `max_iterations` or after
`time_budget_s`. rsl_rl's own per-iteration report goes to `rsl_rl.log`; TensorBoard
logs and checkpoints (`model_<it>.pt`) to the run directory, with `policy.json`
(what `load_actor` needs to rebuild the actor). `resume=true` loads the latest checkpoint
of `run_dir` and continues with the same iteration count.

results.json: `wall_time_s`, `env_steps`, `iterations`, `success_rate`, `speed_cm_s` (final
nominal evaluation), `time_to_walk_s` (wall time when nominal success first reached
`walk_success_rate`; null if never), and the progress history.
"""

from __future__ import annotations

import contextlib
import json
import logging
import time
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from policies.controller import PolicyController, latest_checkpoint
from policies.nominal import evaluate_nominal
from robots.graph import load_robot
from transfer.apps.common import hydra_app, terrain_spec
from transfer.dr import build_dr
from transfer.env import LocomotionEnv

log = logging.getLogger(__name__)


def build_env(cfg: DictConfig, graph, seed: int) -> LocomotionEnv:
    task = hydra.utils.instantiate(cfg.task)
    dr = build_dr(cfg.dr)
    terrain = terrain_spec(cfg)
    boards = None
    if dr.terrain() is not None:
        boards = dr.terrain().sample_boards(int(cfg.num_envs), np.random.default_rng(seed))
    elif terrain is not None:
        boards = terrain
    return LocomotionEnv(graph, task, int(cfg.num_envs), dr=dr, terrain=boards, seed=seed,
                         nthread=cfg.nthread, history_len=int(cfg.history_len))


def train_cfg(cfg: DictConfig) -> dict:
    out = OmegaConf.to_container(cfg.policy, resolve=True)
    assert isinstance(out, dict)
    out.setdefault("multi_gpu", None)
    return out


@hydra_app("train")
def main(cfg: DictConfig, out: Path) -> dict:
    from rsl_rl.runners import OnPolicyRunner

    seed = int(cfg.seed)
    torch.manual_seed(seed)
    torch.set_num_threads(int(cfg.torch_threads))
    graph = load_robot(cfg.robot.name)
    env = build_env(cfg, graph, seed)
    tcfg = train_cfg(cfg)
    with open(out / "rsl_rl.log", "a") as rsl_log, contextlib.redirect_stdout(rsl_log):
        runner = OnPolicyRunner(env, tcfg, log_dir=str(out), device="cpu")
    obs = env.get_observations()
    (out / "policy.json").write_text(json.dumps({
        "robot": graph.name, "dr": cfg.dr_name, "actor": tcfg["actor"], "obs_groups": tcfg["obs_groups"],
        "obs_dims": {k: int(v.shape[1]) for k, v in obs.items()}, "num_actions": env.num_actions,
        "task": OmegaConf.to_container(cfg.task, resolve=True),
    }, indent=2))
    if cfg.resume:
        ckpt = latest_checkpoint(out)
        runner.load(str(ckpt))
        runner.current_learning_iteration += 1
        print(f"resumed from {ckpt.name} at iteration {runner.current_learning_iteration}")
    start_it = runner.current_learning_iteration
    task = hydra.utils.instantiate(cfg.task)
    history, time_to_walk = [], None
    t0 = time.perf_counter()
    steps_per_it = tcfg["num_steps_per_env"] * env.num_envs
    while runner.current_learning_iteration - start_it < int(cfg.max_iterations):
        left = int(cfg.max_iterations) - (runner.current_learning_iteration - start_it)
        chunk = min(int(cfg.eval_every), left)
        tc = time.perf_counter()
        with open(out / "rsl_rl.log", "a") as rsl_log, contextlib.redirect_stdout(rsl_log):
            runner.learn(chunk, init_at_random_ep_len=runner.current_learning_iteration == start_it)
        runner.current_learning_iteration += 1
        chunk_s = time.perf_counter() - tc
        actor = runner.get_inference_policy()
        ev = evaluate_nominal(graph, lambda g, m, a=actor: PolicyController(g, m, a, task, tuple(cfg.walk_command)),
                              int(cfg.eval_episodes), float(cfg.eval_duration_s), seed)
        runner.alg.train_mode()
        wall = time.perf_counter() - t0
        it = runner.current_learning_iteration
        rew = float(np.mean(runner.logger.rewbuffer)) if runner.logger.rewbuffer else float("nan")
        row = {"iteration": it, "wall_time_s": wall, "env_steps": (it - start_it) * steps_per_it,
               "steps_per_s": chunk * steps_per_it / chunk_s, "mean_reward": rew, **ev}
        history.append(row)
        if time_to_walk is None and ev["success_rate"] >= float(cfg.walk_success_rate):
            time_to_walk = wall
        done_frac = max((it - start_it) / int(cfg.max_iterations), wall / float(cfg.time_budget_s))
        eta = wall / max(done_frac, 1e-9) - wall
        print(f"it {it:5d}  {row['steps_per_s']:7.0f} steps/s  reward {rew:7.2f}  nominal success "
              f"{ev['success_rate']:.0%}  speed {ev['speed_cm_s']:5.2f} cm/s  elapsed {wall:5.0f} s  ETA {eta:5.0f} s",
              flush=True)
        if wall >= float(cfg.time_budget_s):
            print(f"time budget of {cfg.time_budget_s:g} s reached")
            break
    final = history[-1] if history else {"success_rate": float("nan"), "speed_cm_s": float("nan")}
    return {
        "robot": graph.name, "dr": cfg.dr_name, "wall_time_s": time.perf_counter() - t0,
        "env_steps": int((runner.current_learning_iteration - start_it) * steps_per_it),
        "iterations": runner.current_learning_iteration, "success_rate": final["success_rate"],
        "speed_cm_s": final["speed_cm_s"], "time_to_walk_s": time_to_walk, "history": history,
    }
