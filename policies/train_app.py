"""`s2r train`: PPO (rsl_rl's OnPolicyRunner, used as is) on the batched simulator.

    s2r train robot=littledog task=walk dr=littledog                 # time_budget_s=900
    s2r train run_dir=outputs/train/a resume=true                    # continue a run
    s2r train dr=none terrain=flat max_iterations=300
    s2r train dr=littledog residual=outputs/residual_fit/x/residual.pt     # MuJoCo + gated Δ
    s2r train dr=littledog adapt=rma                                 # teacher + student (policies/adapt_train.py)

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

import logging
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig

from policies.controller import latest_checkpoint
from policies.training import (
    TrainBudget,
    WalkCheck,
    completed_iterations,
    load_checkpoint,
    make_runner,
    off_policy,
    train,
    train_cfg,
)
from robots.graph import load_robot
from transfer.apps.common import hydra_app, terrain_spec, to_dict
from transfer.dr import build_dr
from transfer.env import LocomotionEnv

log = logging.getLogger(__name__)


def build_env(cfg: DictConfig, graph, seed: int) -> LocomotionEnv:
    task = hydra.utils.instantiate(cfg.task)
    dr = build_dr(cfg.dr)
    terrain = terrain_spec(cfg)
    boards = None
    boards_term = dr.terrain()
    if boards_term is not None:
        boards = boards_term.sample_boards(int(cfg.num_envs), np.random.default_rng(seed))
    elif terrain is not None:
        boards = terrain
    return LocomotionEnv(graph, task, int(cfg.num_envs), dr=dr, terrain=boards, seed=seed,
                         nthread=cfg.nthread, history_len=int(cfg.history_len), residual=cfg.get("residual"),
                         final_obs=off_policy(train_cfg(cfg)))


def train_run(cfg: DictConfig, out: Path) -> dict:
    """Train as configured (a composed `train` config) into out; the results dict."""
    if cfg.get("adapt") is not None:
        from policies.adapt_train import train_adaptive

        return train_adaptive(cfg, out)
    seed = int(cfg.seed)
    torch.manual_seed(seed)
    torch.set_num_threads(int(cfg.torch_threads))
    graph = load_robot(cfg.robot.name)
    env = build_env(cfg, graph, seed)
    task_cfg = to_dict(cfg.task)
    runner = make_runner(env, train_cfg(cfg), out, graph.name, cfg.dr_name, task_cfg)
    if cfg.resume:
        ckpt = latest_checkpoint(out)
        load_checkpoint(runner, ckpt)
        print(f"resumed from {ckpt.name} at iteration {completed_iterations(runner)}")
    budget = TrainBudget(int(cfg.max_iterations), float(cfg.time_budget_s), int(cfg.eval_every),
                         float(cfg.max_diverged_fraction))
    walk = WalkCheck(int(cfg.eval_episodes), float(cfg.eval_duration_s), tuple(cfg.walk_command),
                     float(cfg.walk_success_rate))
    result = train(runner, env, graph, hydra.utils.instantiate(cfg.task), out, budget, walk, seed)
    return {"robot": graph.name, "dr": cfg.dr_name, **result}


main = hydra_app("train")(train_run)
