"""What `s2r train` runs, from its composed config: the env, the runner, the loop (`transfer/apps/train.py`).

    env = build_env(cfg, graph, seed)      # LocomotionEnv under cfg's task, DR, terrain, residual
    results = train_run(cfg, out)          # PPO or SAC (cfg.policy), or RMA (cfg.adapt)
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
import numpy as np
import torch
from omegaconf import DictConfig

from policies.checkpoints import completed_iterations, load_checkpoint
from policies.controller import latest_checkpoint
from policies.training import (
    TrainBudget,
    WalkCheck,
    make_runner,
    off_policy,
    train,
    train_cfg,
)
from robots.graph import load_robot
from transfer.config_nodes import terrain_spec, to_dict
from transfer.dr import build_dr
from transfer.env import LocomotionEnv
from transfer.scale import RobotScale

log = logging.getLogger(__name__)


def walk_task(cfg: DictConfig, graph):
    """The configured task, sized for the robot (`WalkTask.scaled`)."""
    return hydra.utils.instantiate(cfg.task).scaled(RobotScale.of(graph))


def walk_check(cfg: DictConfig, graph, **kwargs) -> WalkCheck:
    """The nominal walking check of the config, sized for the robot (`WalkCheck.scaled`)."""
    return WalkCheck(int(cfg.eval_episodes), float(cfg.eval_duration_s), tuple(cfg.walk_command),
                     float(cfg.walk_success_rate), **kwargs).scaled(RobotScale.of(graph))


def build_env(cfg: DictConfig, graph, seed: int) -> LocomotionEnv:
    task = walk_task(cfg, graph)
    dr = build_dr(cfg.dr, scale=RobotScale.of(graph))
    terrain = terrain_spec(cfg)
    boards = None
    boards_term = dr.terrain()
    if boards_term is not None:
        boards = boards_term.sample_boards(int(cfg.num_envs), np.random.default_rng(seed))
    elif terrain is not None:
        boards = terrain
    return LocomotionEnv(graph, task, int(cfg.num_envs), dr=dr, terrain=boards, seed=seed,
                         nthread=cfg.nthread, history_len=int(cfg.history_len), step_hooks=_residual(cfg),
                         final_obs=off_policy(train_cfg(cfg)))


def _residual(cfg: DictConfig) -> tuple:
    """The gated torque of `residual=PATH` (MuJoCo + Δ) as a step hook; none without it."""
    if cfg.get("residual") is None:
        return ()
    from transfer.residual.hook import residual_hook

    return (residual_hook(cfg.residual),)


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
        log.info(f"resumed from {ckpt.name} at iteration {completed_iterations(runner)}")
    budget = TrainBudget(int(cfg.max_iterations), float(cfg.time_budget_s), int(cfg.eval_every),
                         float(cfg.max_diverged_fraction))
    result = train(runner, env, graph, env.task, out, budget, walk_check(cfg, graph), seed)
    return {"robot": graph.name, "dr": cfg.dr_name, **result}

