"""`s2r bench sim`: raw `Batch.step` throughput vs the framework's env step, side by side.

    s2r bench sim robot=littledog num_envs=512

Both simulate the same physics: the same compiled model with a different set of Params
in every environment (masses, gains, damping, friction; `set=` applied over them, so it
wins), the same substeps per control step and the same new set-points every step. Raw: a
`mujoco.batch.Batch` with the Sim's per-environment model fields (`Sim.raw_twin`), the
controls written through `bind("ctrl")`. Framework: `transfer.sim.Sim` stepping the same set-points (its hooks,
divergence check) with observations read back (joint positions and velocities, base
height and orientation, as a policy would see them). The ratio framework / raw is what
the framework adds to the physics: the median over `repeats` of each repeat's raw time over
its framework time, the arms of a repeat run back to back and in an order that rotates
every repeat (`_orders`), so that the machine's drift and the order cancel. A control arm
is a second bare Batch of the same physics (`control_ratio`: control / raw, which a perfect
bench gives as 1; how far it strays is the floor under which the ratio says nothing). For
context, a fourth arm times raw stepping of the nominal model at constant controls
(`raw_nominal_*`): what the randomized Params and moving set-points cost the physics itself
(more contact and solver work), not the framework.

    s2r bench sim scan=true                # also the height scan's share of the env step, on boards

`scan=true` builds a second Sim with a board of every class per environment (8 cm) and
times raw stepping (its twin), the framework's step, and the framework's step with the
height scan (`transfer.height_scan`) read after it, alternating; it prints the scan's
share of the env step (1 - with scan / without) and results.json gets `scan_*`.

    s2r bench sim peer=gymnasium           # needs the bench extra: pip install 'sim2real-transfer[bench]'

`peer=gymnasium` also times what a CPU user would pick instead, at `peer_num_envs`
environments: gymnasium's SyncVectorEnv and AsyncVectorEnv (one worker process per env)
of `transfer.gym_peer.MjModelEnv`, which steps like gymnasium's MujocoEnv. All three run
the same compiled model (nominal Params, `set=` written over them; no per-env
randomization, which the peers lack), keyframe, substeps and controls; the framework is a
`Sim` reading the observations above, the peers return qpos and qvel. Trials alternate
framework, sync and async; results.json gets `peer_*_env_steps_s` and
`framework_over_sync` / `framework_over_async` (framework env steps/s over the peer's).
The peers' workers fork before this process starts any physics threads.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
from mujoco.batch import Batch
from omegaconf import DictConfig

from robots.errors import UserError, did_you_mean
from robots.graph import NOMINAL_KEY, BodyGraph, load_robot
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set
from transfer.height_scan import HeightScan
from transfer.parameter_set import ParameterSet
from transfer.sim import Sim, read_set
from transfer.spatial import yaw
from transfer.terrain import KINDS, TerrainSpec, compile_world

log = logging.getLogger(__name__)

RANDOMIZED = {
    "body/.*/mass": (0.8, 1.2),
    "actuator/.*/kp": (0.8, 1.2),
    "joint/.*/damping": (0.5, 2.0),
    "terrain/friction": (0.6, 1.2),
}
PEERS = ("gymnasium",)
SCAN_BOARD_CM = 8.0
"""Obstacle height of the boards `scan=true` times the scan on [cm] (LittleDog's 8.0 cm boards)."""


def _time_raw(batch: Batch, targets: np.ndarray, steps: int, nstep: int) -> float:
    """Seconds for steps env steps of batch, writing targets[k % len] as its controls."""
    ctrl = batch.bind("ctrl")
    start = time.perf_counter()
    for k in range(steps):
        ctrl[:] = targets[k % len(targets)]
        batch.step(nstep=nstep)
    return time.perf_counter() - start


def _time_framework(sim: Sim, targets: np.ndarray, steps: int, scan: HeightScan | None = None) -> float:
    base = sim.model.body(sim.graph.meta.base_body or sim.graph.bodies[0].name).id
    xpos, xquat = sim.batch.bind("xpos"), sim.batch.bind("xquat")
    start = time.perf_counter()
    for k in range(steps):
        sim.step(targets[k % len(targets)])
        obs = np.concatenate([sim.qpos, sim.qvel, xpos[:, base, 2:], xquat[:, base]], axis=1)
        if scan is not None:
            obs = np.concatenate([obs, scan.observe(sim, xpos[:, base], yaw(xquat[:, base]))], axis=1)
    elapsed = time.perf_counter() - start
    assert np.isfinite(obs).all()
    return elapsed


@hydra_app("bench_sim")
def main(cfg: DictConfig, out: Path) -> dict:
    if cfg.peer is not None and cfg.peer not in PEERS:
        raise UserError(f"peer={cfg.peer}: no such peer; give peer=null or one of {', '.join(PEERS)}"
                        f"{did_you_mean(str(cfg.peer), PEERS)}")
    graph = load_robot(cfg.robot.name)
    pset = parameter_set(cfg)
    # before any Batch exists: AsyncVectorEnv forks its workers
    peers = _peers(cfg, graph, pset) if cfg.peer else None
    try:
        results = _raw_vs_framework(cfg, graph, pset)
        if cfg.scan:
            results |= _scan_cost(cfg, graph, pset)
        if peers is not None:
            results |= _framework_vs_peers(cfg, graph, pset, *peers)
    finally:
        for vec in peers or ():
            vec.close()
    return results


def paired(cfg: DictConfig, graph: BodyGraph, pset: ParameterSet) -> tuple[Sim, Batch, Batch, np.ndarray]:
    """(framework Sim, raw Batch with the same Params, nominal Batch, set-points (16, n, nu))."""
    n = cfg.num_envs
    rng = np.random.default_rng(cfg.seed)
    sim = Sim(graph, num_envs=n, nthread=cfg.nthread, seed=cfg.seed)
    for address, (lo, hi) in RANDOMIZED.items():
        if any(address.startswith(k) for k in ("terrain",)) or _resolves(sim, address):
            p = sim.param(address)
            sim.write(address, p.nominal(sim.model)[None] * rng.uniform(lo, hi, size=(n, len(p.names), 1)))
    sim.set_const(np.arange(n))
    if pset:
        sim.apply(pset)
    sim.reset()
    raw = sim.raw_twin()
    nominal = sim.batch.bind("ctrl").copy()
    targets = nominal[None] + 0.05 * rng.standard_normal((16, n, sim.model.nu))
    plain = Batch(sim.model, n, sim.batch.nthread)
    plain.reset(keyframe=np.full(n, sim.key))
    return sim, raw, plain, targets


def _raw_vs_framework(cfg: DictConfig, graph: BodyGraph, pset: ParameterSet) -> dict:
    n, steps = cfg.num_envs, cfg.steps
    sim, raw, plain, targets = paired(cfg, graph, pset)
    control = sim.raw_twin()  # a second bare Batch of the same physics: the A/A control
    nominal = plain.bind("ctrl").copy()
    nstep = sim.decimation
    arms = {
        "raw": lambda: _time_raw(raw, targets, steps, nstep),
        "framework": lambda: _time_framework(sim, targets, steps),
        "control": lambda: _time_raw(control, targets, steps, nstep),
        "nominal": lambda: _time_raw(plain, nominal[None], steps, nstep),
    }
    _time_raw(raw, targets, 5, nstep), _time_framework(sim, targets, 5), _time_raw(control, targets, 5, nstep)
    _time_raw(plain, nominal[None], 5, nstep)
    times: dict[str, list[float]] = {k: [] for k in arms}
    for order in _orders(list(arms), cfg.repeats):
        for name in order:
            times[name].append(arms[name]())
    sps = {k: n * steps / float(np.median(t)) for k, t in times.items()}
    raw_sps, fw_sps, plain_sps = sps["raw"], sps["framework"], sps["nominal"]
    # each repeat's arms ran back to back: the median of the per-repeat ratios pairs like with like
    ratio = float(np.median(np.divide(times["raw"], times["framework"])))
    floor = float(np.median(np.divide(times["raw"], times["control"])))
    results = {
        "robot": graph.name,
        "num_envs": n,
        "nthread": sim.batch.nthread,
        "substeps": nstep,
        "repeats": cfg.repeats,
        "raw_env_steps_per_s": raw_sps,
        "raw_physics_steps_per_s": raw_sps * nstep,
        "framework_env_steps_per_s": fw_sps,
        "framework_physics_steps_per_s": fw_sps * nstep,
        "ratio": ratio,
        "ratio_repeats": [float(r) for r in np.divide(times["raw"], times["framework"])],
        "control_env_steps_per_s": sps["control"],
        "control_ratio": floor,
        "raw_nominal_env_steps_per_s": plain_sps,
        "framework_over_raw_nominal": fw_sps / plain_sps,
        "set": read_set(sim, pset),
    }
    print(f"{graph.name}, {n} envs, {sim.batch.nthread} threads, {nstep} substeps per env step:")
    print(f"  raw Batch.step   {raw_sps:10.0f} env steps/s  ({raw_sps * nstep:10.0f} physics steps/s)")
    print(f"  framework Sim    {fw_sps:10.0f} env steps/s  ({fw_sps * nstep:10.0f} physics steps/s)")
    print(f"  ratio framework/raw = {ratio:.3f}  (median of {cfg.repeats} paired repeats, "
          f"{min(results['ratio_repeats']):.3f}-{max(results['ratio_repeats']):.3f})")
    print(f"  control: a second raw Batch of the same physics, {sps['control']:.0f} env steps/s; "
          f"control/raw = {floor:.3f}, the bench's own floor")
    print(f"  (raw Batch.step of the nominal model at constant controls: {plain_sps:.0f} env steps/s; "
          f"framework/that = {fw_sps / plain_sps:.3f}, the randomized physics' own cost)")
    return results


def _orders(arms: list[str], repeats: int) -> list[list[str]]:
    """The arms' order in each repeat: rotated by one every repeat, and reversed every other
    rotation, so that no arm always runs first, last or after the same one."""
    out = []
    for k in range(repeats):
        turn = arms[k % len(arms):] + arms[: k % len(arms)]
        out.append(turn[::-1] if (k // len(arms)) % 2 else turn)
    return out


def _scan_cost(cfg: DictConfig, graph: BodyGraph, pset: ParameterSet) -> dict:
    """The height scan's share of the env step, on boards of every class (one per environment)."""
    n, steps = cfg.num_envs, cfg.steps
    classes = [k for k in KINDS if k != "flat"]
    boards = [TerrainSpec(classes[i % len(classes)], SCAN_BOARD_CM, seed=i) for i in range(n)]
    sim = Sim(graph, num_envs=n, terrain=boards, nthread=cfg.nthread, seed=cfg.seed)
    if pset:
        sim.apply(pset)
    sim.reset()
    scan = HeightScan.of(graph, sim.model)
    raw = sim.raw_twin()
    rng = np.random.default_rng(cfg.seed)
    targets = sim.ctrl.copy()[None] + 0.05 * rng.standard_normal((16, n, sim.model.nu))
    _time_raw(raw, targets, 5, sim.decimation), _time_framework(sim, targets, 5, scan)
    t_raw, t_plain, t_scan = [], [], []
    for _ in range(cfg.repeats):
        t_raw.append(_time_raw(raw, targets, steps, sim.decimation))
        t_plain.append(_time_framework(sim, targets, steps))
        t_scan.append(_time_framework(sim, targets, steps, scan))
    raw_sps, plain_sps, scan_sps = (n * steps / float(np.median(t)) for t in (t_raw, t_plain, t_scan))
    share = 1.0 - scan_sps / plain_sps
    print(f"  on boards ({len(classes)} classes at {SCAN_BOARD_CM:g} cm), height scan of {scan.size} points "
          f"({scan.grid.nx} x {scan.grid.ny}, {100 * scan.grid.spacing_m:.3g} cm apart):")
    print(f"    raw Batch.step {raw_sps:10.0f}   framework {plain_sps:10.0f}   framework + scan {scan_sps:10.0f} env steps/s")
    print(f"    scan share of the env step = {share:.3f} (framework + scan / raw = {scan_sps / raw_sps:.3f})")
    return {"scan_points": scan.size, "scan_raw_env_steps_per_s": raw_sps, "scan_framework_env_steps_per_s": plain_sps,
            "scan_framework_with_scan_env_steps_per_s": scan_sps, "scan_share_of_env_step": share,
            "scan_ratio_with_scan_over_raw": scan_sps / raw_sps}


def _peer_model(graph: BodyGraph, pset: ParameterSet):
    """The Sim's flat-floor model with pset written, as a plain MjModel."""
    import mujoco

    model = compile_world(graph, None)
    for param, values in pset.resolved(model):
        param.write_model(model, values)
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model


def _peers(cfg: DictConfig, graph: BodyGraph, pset: ParameterSet) -> tuple:
    try:
        from transfer.gym_peer import vector_envs
    except ModuleNotFoundError as err:
        if err.name != "gymnasium":
            raise
        raise UserError(f"peer=gymnasium: {err}") from None
    model = _peer_model(graph, pset)
    log.info("starting gymnasium's vector envs of %d envs (AsyncVectorEnv: a worker process each)", cfg.peer_num_envs)
    return vector_envs(model, cfg.peer_num_envs, graph.meta.control_decimation, model.key(NOMINAL_KEY).id)


def _time_peer(vec, targets: np.ndarray, steps: int) -> float:
    start = time.perf_counter()
    for k in range(steps):
        obs = vec.step(targets[k % len(targets)])[0]
    elapsed = time.perf_counter() - start
    assert np.isfinite(obs).all()
    return elapsed


def _framework_vs_peers(cfg: DictConfig, graph: BodyGraph, pset: ParameterSet, sync, asynchronous) -> dict:
    n, steps = cfg.peer_num_envs, cfg.steps
    sim = Sim(graph, num_envs=n, nthread=cfg.nthread, seed=cfg.seed)
    if pset:
        sim.apply(pset)
    sim.reset()
    rng = np.random.default_rng(cfg.seed)
    targets = sim.ctrl.copy()[None] + 0.05 * rng.standard_normal((16, n, sim.model.nu))
    _time_framework(sim, targets, 5), _time_peer(sync, targets, 5), _time_peer(asynchronous, targets, 5)  # warm up
    times: dict[str, list[float]] = {"framework": [], "sync": [], "async": []}
    for _ in range(cfg.repeats):
        times["framework"].append(_time_framework(sim, targets, steps))
        times["sync"].append(_time_peer(sync, targets, steps))
        times["async"].append(_time_peer(asynchronous, targets, steps))
    sps = {k: n * steps / float(np.median(t)) for k, t in times.items()}
    print(f"vs gymnasium {_version()}, {n} envs, same model, substeps and controls:")
    print(f"  framework Sim              {sps['framework']:10.0f} env steps/s  ({sim.batch.nthread} threads)")
    print(f"  gymnasium SyncVectorEnv    {sps['sync']:10.0f} env steps/s  "
          f"framework/sync = {sps['framework'] / sps['sync']:.2f}")
    print(f"  gymnasium AsyncVectorEnv   {sps['async']:10.0f} env steps/s  "
          f"framework/async = {sps['framework'] / sps['async']:.2f}  ({n} worker processes)")
    return {
        "peer": cfg.peer,
        "peer_version": _version(),
        "peer_num_envs": n,
        "peer_framework_env_steps_s": sps["framework"],
        "peer_sync_env_steps_s": sps["sync"],
        "peer_async_env_steps_s": sps["async"],
        "framework_over_sync": sps["framework"] / sps["sync"],
        "framework_over_async": sps["framework"] / sps["async"],
    }


def _version() -> str:
    import gymnasium

    return gymnasium.__version__


def _resolves(sim: Sim, address: str) -> bool:
    from robots.errors import UserError

    try:
        sim.param(address)
        return True
    except UserError:
        return False
