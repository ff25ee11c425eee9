"""What `s2r train` runs, from its composed config: the env, the runner, the loop (`transfer/apps/train.py`).

    env = build_env(cfg, graph, seed)      # LocomotionEnv under cfg's task, DR, terrain, residual, set=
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
from policies.heldout_check import HeldoutCheck
from policies.training import (
    TrainBudget,
    WalkCheck,
    make_runner,
    off_policy,
    train,
    train_cfg,
    update_threads,
)
from robots.graph import load_robot
from transfer.config_nodes import parameter_set, terrain_spec, to_dict
from transfer.dr import build_dr
from transfer.env import LocomotionEnv
from transfer.scale import RobotScale
from transfer.sim import pinned, read_set

log = logging.getLogger(__name__)


def walk_task(cfg: DictConfig, graph):
    """The configured task, sized for the robot (`WalkTask.scaled`)."""
    return hydra.utils.instantiate(cfg.task).scaled(RobotScale.of(graph))


def walk_check(cfg: DictConfig, graph, **kwargs) -> WalkCheck:
    """The nominal walking check of the config (under its `set=`), sized for the robot (`WalkCheck.scaled`)."""
    return WalkCheck(cfg.eval_episodes, cfg.eval_duration_s, tuple(cfg.walk_command), cfg.walk_success_rate,
                     params=parameter_set(cfg), **kwargs).scaled(RobotScale.of(graph))


def build_env(cfg: DictConfig, graph, seed: int) -> LocomotionEnv:
    """The training env of cfg; `set=` is pinned after the DR's draws in every environment (`transfer.sim.pinned`)."""
    task = walk_task(cfg, graph)
    dr = build_dr(cfg.dr, scale=RobotScale.of(graph))
    terrain = terrain_spec(cfg)
    boards = None
    boards_term = dr.terrain()
    if boards_term is not None:
        boards = boards_term.sample_boards(cfg.num_envs, np.random.default_rng(seed))
    elif terrain is not None:
        boards = terrain
    pset = parameter_set(cfg)
    return LocomotionEnv(graph, task, cfg.num_envs, dr=dr, terrain=boards, seed=seed,
                         nthread=cfg.nthread, history_len=cfg.history_len, step_hooks=_residual(cfg),
                         final_obs=off_policy(train_cfg(cfg)), reset_hooks=(pinned(pset),) if pset else ())


def _residual(cfg: DictConfig) -> tuple:
    """The gated torque of `residual=PATH` (MuJoCo + Δ) as a step hook; none without it."""
    if cfg.get("residual") is None:
        return ()
    from transfer.residual.hook import residual_hook

    return (residual_hook(cfg.residual),)


def train_run(cfg: DictConfig, out: Path, heldout_target=None) -> dict:
    """Train as configured (a composed `train` config) into out; the results dict.

    heldout_target (a `transfer.targets.Target`, composed by the app from `heldout_target`)
    is checked every `heldout_every` chunks (`policies.heldout_check`).
    """
    if cfg.get("adapt") is not None:
        from policies.adapt_train import train_adaptive

        return train_adaptive(cfg, out)
    seed = cfg.seed
    torch.manual_seed(seed)
    torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    env = build_env(cfg, graph, seed)
    task_cfg = to_dict(cfg.task)
    runner = make_runner(env, train_cfg(cfg), out, graph.name, cfg.dr_name, task_cfg)
    update_threads(runner, cfg.get("torch_update_threads"))
    if cfg.resume:
        ckpt = latest_checkpoint(out)
        load_checkpoint(runner, ckpt)
        log.info(f"resumed from {ckpt.name} at iteration {completed_iterations(runner)}")
    budget = TrainBudget(cfg.max_iterations, cfg.time_budget_s, cfg.eval_every, cfg.max_diverged_fraction)
    heldout = None
    if heldout_target is not None:
        heldout_target.check_robot(graph.name)
        heldout = HeldoutCheck(heldout_target, cfg.heldout_every, cfg.heldout_episodes)
    result = train(runner, env, graph, env.task, out, budget, walk_check(cfg, graph), seed, heldout)
    return {"robot": graph.name, "dr": cfg.dr_name, "set": read_set(env.sim, parameter_set(cfg)), **result}

