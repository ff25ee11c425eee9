"""`s2r bench train`: raw physics, env collection with the policy, PPO update; time to walk.

    s2r bench train robot=littledog                 # num_envs=512, dr=none, flat ground
    s2r bench train time_to_walk=false              # throughput only (about a minute)

Side by side in one run, on the same compiled model, number of environments and
substeps: (1) env collection with the policy in the loop (rsl_rl's `alg.act` +
`LocomotionEnv.step`: rewards, resets, observations), the set-points it writes recorded;
(2) raw `Batch.step` of the same physics: a bare Batch with the env's per-environment
models (`Sim.raw_twin`), from the collection's start state, replaying those set-points;
(3) the PPO update time of one iteration, with its `compute_returns` (where the
rollout's critic values are computed, `policies.batched_values`). Then (4) trains from scratch until the
nominal walking criterion holds (≥ 7.2 cm/s for 20 s without falling in ≥ 90 % of
nominal episodes) or `time_budget_s` runs out. Prints everything and the ratio
collection ÷ raw (what the env and the policy add to the physics); for context also
raw stepping of the standing robot at constant controls (`raw_standing_*`), which the
walking physics costs more than. The ratio is the median over `repeats` of each
collection's throughput over its own replay's, measured right after it; the replay runs
twice on two twins, in swapped order every repeat, and `control_ratio` (the second twin's
over the first's, 1 on a perfect bench) says how far the bench itself strays. results.json:
`ratio`, `ratio_repeats`, `control_ratio`, `time_to_walk_s` and the rest.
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
from policies.training import TrainBudget, make_runner, quiet, train, train_cfg, update_threads
from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set, to_dict
from transfer.sim import read_set

log = logging.getLogger(__name__)


def _standing(env, steps: int) -> float:
    """Env steps/s of a bare Batch of the nominal model, standing at constant controls."""
    sim = env.sim
    raw = Batch(sim.model, sim.num_envs, sim.batch.nthread)
    raw.reset(keyframe=np.full(sim.num_envs, sim.key))
    raw.step(nstep=sim.decimation)
    start = time.perf_counter()
    for _ in range(steps):
        raw.step(nstep=sim.decimation)
    return sim.num_envs * steps / (time.perf_counter() - start)


def _collect(runner, env, steps: int) -> tuple[float, tuple[Batch, Batch], list[np.ndarray]]:
    """(env steps/s of collection, two raw twins at its start, the set-points of each step)."""
    sim = env.sim
    twin, ctrls = (sim.raw_twin(), sim.raw_twin()), []
    hooks = sim.step_hooks
    sim.step_hooks = (*hooks, lambda s, rng: ctrls.append(s.ctrl.copy()))  # controls as written, before the physics
    obs = env.get_observations()
    try:
        start = time.perf_counter()
        with torch.inference_mode():
            for _ in range(steps):
                obs, *_ = env.step(runner.alg.act(obs))
        elapsed = time.perf_counter() - start
    finally:
        sim.step_hooks = hooks
    return env.num_envs * steps / elapsed, twin, ctrls


def _replay(twin: Batch, ctrls: list[np.ndarray], nstep: int) -> float:
    """Env steps/s of raw Batch.step replaying the recorded set-points."""
    ctrl = twin.bind("ctrl")
    start = time.perf_counter()
    for c in ctrls:
        ctrl[:] = c
        twin.step(nstep=nstep)
    return twin.nsim * len(ctrls) / (time.perf_counter() - start)


@hydra_app("bench_train")
def main(cfg: DictConfig, out: Path) -> dict:
    seed = cfg.seed
    torch.manual_seed(seed)
    torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    env = build_env(cfg, graph, seed)
    tcfg = train_cfg(cfg)
    runner = make_runner(env, tcfg, out, graph.name, cfg.dr_name, to_dict(cfg.task))
    update_threads(runner, cfg.get("torch_update_threads"))
    steps = int(tcfg["num_steps_per_env"])
    raw_sps, control_sps, col_sps, stand_sps = [], [], [], []
    _collect(runner, env, steps)  # warm up
    for k in range(cfg.repeats):  # alternate, so all see the same machine load
        sps, (twin, control), ctrls = _collect(runner, env, steps)
        col_sps.append(sps)
        # the replay and its A/A control (a second twin, the same set-points) swap places every repeat
        replayed = {name: _replay(batch, ctrls, env.sim.decimation)
                    for name, batch in ([("raw", twin), ("control", control)][:: 1 if k % 2 == 0 else -1])}
        raw_sps.append(replayed["raw"])
        control_sps.append(replayed["control"])
        stand_sps.append(_standing(env, steps))
    raw, collect, standing = (float(np.median(v)) for v in (raw_sps, col_sps, stand_sps))
    # each repeat's collection over the replay of its own set-points, right after it: the
    # machine's speed drifts between repeats, less within one
    paired = np.array(col_sps) / np.array(raw_sps)
    ratio = float(np.median(paired))
    floor = float(np.median(np.array(control_sps) / np.array(raw_sps)))
    # one full iteration's rollout, then time the update alone
    with quiet(out), torch.inference_mode():
        obs = env.get_observations()
        for _ in range(steps):
            actions = runner.alg.act(obs)
            obs, rew, dones, extras = env.step(actions)
            runner.alg.process_env_step(obs, rew, dones, extras)
    t = time.perf_counter()
    with torch.inference_mode():
        runner.alg.compute_returns(obs)  # the rollout's values are computed here (policies.batched_values)
    runner.alg.update()
    update_s = time.perf_counter() - t
    n, sub = env.num_envs, env.sim.decimation
    print(f"{graph.name}, {n} envs, {env.sim.batch.nthread} threads, {sub} substeps, "
          f"{steps} steps per env per iteration:")
    print(f"  raw Batch.step            {raw:9.0f} env steps/s ({raw * sub:9.0f} physics steps/s), "
          f"the collection's physics replayed")
    print(f"  collection (env + policy) {collect:9.0f} env steps/s   ratio collection/raw = {ratio:.3f} "
          f"(median of {len(paired)} paired repeats, {paired.min():.3f}-{paired.max():.3f})")
    print(f"  control: the same replay on a second twin, control/raw = {floor:.3f}, the bench's own floor")
    print(f"  (raw Batch.step standing at constant controls: {standing:.0f} env steps/s; "
          f"collection/that = {collect / standing:.3f})")
    print(f"  PPO update (with returns) {update_s:9.3f} s per iteration ({n * steps} samples); "
          f"collection {n * steps / collect:.3f} s")
    results = {"robot": graph.name, "num_envs": n, "raw_env_steps_per_s": raw, "raw_physics_steps_per_s": raw * sub,
               "collection_env_steps_per_s": collect, "ratio": ratio,
               "ratio_repeats": paired.tolist(), "control_ratio": floor, "ppo_update_s": update_s,
               "raw_standing_env_steps_per_s": standing, "collection_over_raw_standing": collect / standing,
               "collection_s_per_iteration": n * steps / collect, "time_to_walk_s": None,
               "set": read_set(env.sim, parameter_set(cfg))}
    if cfg.time_to_walk:
        fresh = make_runner(build_env(cfg, graph, seed), tcfg, out, graph.name, cfg.dr_name,
                            to_dict(cfg.task))
        update_threads(fresh, cfg.get("torch_update_threads"))
        budget = TrainBudget(cfg.max_iterations, cfg.time_budget_s, cfg.eval_every, cfg.max_diverged_fraction)
        result = train(fresh, fresh.env, graph, fresh.env.task, out, budget, walk_check(cfg, graph, stop_when_walking=True),
                       seed)
        results.update(time_to_walk_s=result["time_to_walk_s"], walk_history=result["history"])
        ttw = result["time_to_walk_s"]
        print("  time to walk: " + (f"{ttw:.0f} s" if ttw is not None else f"not within {cfg.time_budget_s:g} s"))
    return results
