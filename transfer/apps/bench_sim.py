"""`s2r bench sim`: raw `Batch.step` throughput vs the framework's env step, side by side.

    s2r bench sim robot=littledog num_envs=512

Both run on the same compiled model with the same substeps per control step. Raw: a
`mujoco.batch.Batch` stepped with constant controls. Framework: `transfer.sim.Sim` with
a different ParameterSet in every environment (masses, gains, damping, friction; `set=`
applied over them, so it wins), new
set-points written each step and observations read back (joint positions and
velocities, base height and orientation, as a policy would see them). Trials alternate
raw and framework so both see the same machine load; the median of `repeats` is kept.
Prints env steps/s and physics steps/s of both and their ratio (framework / raw).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from mujoco.batch import Batch
from omegaconf import DictConfig

from robots.graph import load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set
from transfer.sim import Sim, read_set

log = logging.getLogger(__name__)

RANDOMIZED = {
    "body/.*/mass": (0.8, 1.2),
    "actuator/.*/kp": (0.8, 1.2),
    "joint/.*/damping": (0.5, 2.0),
    "terrain/friction": (0.6, 1.2),
}


def _time_raw(batch: Batch, ctrl: np.ndarray, steps: int, nstep: int) -> float:
    batch.bind("ctrl")[:] = ctrl
    start = time.perf_counter()
    for _ in range(steps):
        batch.step(nstep=nstep)
    return time.perf_counter() - start


def _time_framework(sim: Sim, targets: np.ndarray, steps: int) -> float:
    base = sim.model.body(sim.graph.meta.base_body or sim.graph.bodies[0].name).id
    xpos, xquat = sim.batch.bind("xpos"), sim.batch.bind("xquat")
    start = time.perf_counter()
    for k in range(steps):
        sim.step(targets[k % len(targets)])
        obs = np.concatenate([sim.qpos, sim.qvel, xpos[:, base, 2:], xquat[:, base]], axis=1)
    elapsed = time.perf_counter() - start
    assert np.isfinite(obs).all()
    return elapsed


@hydra_app("bench_sim")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    n, steps = cfg.num_envs, cfg.steps
    rng = np.random.default_rng(cfg.seed)
    sim = Sim(graph, num_envs=n, nthread=cfg.nthread, seed=cfg.seed)
    for address, (lo, hi) in RANDOMIZED.items():
        if any(address.startswith(k) for k in ("terrain",)) or _resolves(sim, address):
            p = sim.param(address)
            scale = rng.uniform(lo, hi, size=(n, len(p.names), 1))
            sim.write(address, p.nominal(sim.model)[None] * scale)
    sim.set_const(np.arange(n))
    pset = parameter_set(cfg)
    if pset:
        sim.apply(pset)
    sim.reset()
    nominal = sim.batch.bind("ctrl").copy()
    targets = nominal[None] + 0.05 * rng.standard_normal((16, n, sim.model.nu))
    raw = Batch(sim.model, n, sim.batch.nthread)
    raw.reset(keyframe=np.full(n, sim.key))
    nstep = sim.decimation
    _time_raw(raw, nominal, 5, nstep), _time_framework(sim, targets, 5)  # warm up
    t_raw, t_fw = [], []
    for _ in range(cfg.repeats):
        t_raw.append(_time_raw(raw, nominal, steps, nstep))
        t_fw.append(_time_framework(sim, targets, steps))
    raw_sps = n * steps / float(np.median(t_raw))
    fw_sps = n * steps / float(np.median(t_fw))
    ratio = fw_sps / raw_sps
    results = {
        "robot": graph.name,
        "num_envs": n,
        "nthread": sim.batch.nthread,
        "substeps": nstep,
        "raw_env_steps_per_s": raw_sps,
        "raw_physics_steps_per_s": raw_sps * nstep,
        "framework_env_steps_per_s": fw_sps,
        "framework_physics_steps_per_s": fw_sps * nstep,
        "ratio": ratio,
        "set": read_set(sim, pset),
    }
    print(f"{graph.name}, {n} envs, {sim.batch.nthread} threads, {nstep} substeps per env step:")
    print(f"  raw Batch.step   {raw_sps:10.0f} env steps/s  ({raw_sps * nstep:10.0f} physics steps/s)")
    print(f"  framework Sim    {fw_sps:10.0f} env steps/s  ({fw_sps * nstep:10.0f} physics steps/s)")
    print(f"  ratio framework/raw = {ratio:.3f}")
    return results


def _resolves(sim: Sim, address: str) -> bool:
    from robots.errors import UserError

    try:
        sim.param(address)
        return True
    except UserError:
        return False
