"""`s2r bench train`: raw physics, env collection with the policy, PPO update; time to walk.

    s2r bench train robot=littledog                 # num_envs=512, dr=none, flat ground
    s2r bench train time_to_walk=false              # throughput only (about a minute)

Side by side in one run, on the same compiled model, number of environments and
substeps: (1) raw `Batch.step` physics throughput; (2) env collection with the policy
in the loop (rsl_rl's `alg.act` + `LocomotionEnv.step`: rewards, resets, observations);
(3) the PPO update time of one iteration. Then (4) trains from scratch until the
nominal walking criterion holds (≥ 7.2 cm/s for 20 s without falling in ≥ 90 % of
nominal episodes) or `time_budget_s` runs out. Prints everything and the ratio
collection ÷ raw; results.json: `ratio`, `time_to_walk_s` and the rest.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import torch
from mujoco.batch import Batch
from omegaconf import DictConfig

from policies.train_job import build_env, walk_check
from policies.training import TrainBudget, make_runner, quiet, train, train_cfg
from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set, to_dict
from transfer.sim import read_set

log = logging.getLogger(__name__)


def _raw(env, steps: int) -> float:
    sim = env.sim
    raw = Batch(sim.model, sim.num_envs, sim.batch.nthread)
    raw.reset(keyframe=np.full(sim.num_envs, sim.key))
    raw.step(nstep=sim.decimation)
    start = time.perf_counter()
    for _ in range(steps):
        raw.step(nstep=sim.decimation)
    return sim.num_envs * steps / (time.perf_counter() - start)


def _collect(runner, env, steps: int) -> float:
    obs = env.get_observations()
    start = time.perf_counter()
    with torch.inference_mode():
        for _ in range(steps):
            obs, *_ = env.step(runner.alg.act(obs))
    return env.num_envs * steps / (time.perf_counter() - start)


@hydra_app("bench_train")
def main(cfg: DictConfig, out: Path) -> dict:
    seed = cfg.seed
    torch.manual_seed(seed)
    torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    env = build_env(cfg, graph, seed)
    tcfg = train_cfg(cfg)
    runner = make_runner(env, tcfg, out, graph.name, cfg.dr_name, to_dict(cfg.task))
    steps = int(tcfg["num_steps_per_env"])
    raw_sps, col_sps = [], []
    for _ in range(cfg.repeats):  # alternate, so both see the same machine load
        raw_sps.append(_raw(env, steps))
        col_sps.append(_collect(runner, env, steps))
    raw, collect = float(np.median(raw_sps)), float(np.median(col_sps))
    # one full iteration's rollout, then time the update alone
    with quiet(out), torch.inference_mode():
        obs = env.get_observations()
        for _ in range(steps):
            actions = runner.alg.act(obs)
            obs, rew, dones, extras = env.step(actions)
            runner.alg.process_env_step(obs, rew, dones, extras)
        runner.alg.compute_returns(obs)
    t = time.perf_counter()
    runner.alg.update()
    update_s = time.perf_counter() - t
    n, sub = env.num_envs, env.sim.decimation
    print(f"{graph.name}, {n} envs, {env.sim.batch.nthread} threads, {sub} substeps, "
          f"{steps} steps per env per iteration:")
    print(f"  raw Batch.step            {raw:9.0f} env steps/s ({raw * sub:9.0f} physics steps/s)")
    print(f"  collection (env + policy) {collect:9.0f} env steps/s   ratio collection/raw = {collect / raw:.3f}")
    print(f"  PPO update                {update_s:9.3f} s per iteration ({n * steps} samples); "
          f"collection {n * steps / collect:.3f} s")
    results = {"robot": graph.name, "num_envs": n, "raw_env_steps_per_s": raw, "raw_physics_steps_per_s": raw * sub,
               "collection_env_steps_per_s": collect, "ratio": collect / raw, "ppo_update_s": update_s,
               "collection_s_per_iteration": n * steps / collect, "time_to_walk_s": None,
               "set": read_set(env.sim, parameter_set(cfg))}
    if cfg.time_to_walk:
        fresh = make_runner(build_env(cfg, graph, seed), tcfg, out, graph.name, cfg.dr_name,
                            to_dict(cfg.task))
        budget = TrainBudget(cfg.max_iterations, cfg.time_budget_s, cfg.eval_every, cfg.max_diverged_fraction)
        result = train(fresh, fresh.env, graph, fresh.env.task, out, budget, walk_check(cfg, graph, stop_when_walking=True),
                       seed)
        results.update(time_to_walk_s=result["time_to_walk_s"], walk_history=result["history"])
        ttw = result["time_to_walk_s"]
        print("  time to walk: " + (f"{ttw:.0f} s" if ttw is not None else f"not within {cfg.time_budget_s:g} s"))
    return results
