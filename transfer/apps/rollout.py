"""`s2r rollout`: record a controller, policy or excitation on a robot under a target, to MCAP.

    s2r rollout robot=littledog controller=excite target=littledog_b episodes=5 out=target.mcap
    s2r rollout robot=littledog controller=excite controller.base=fixed target=littledog_actuators member=dcmotor
    s2r rollout robot=littledog controller=trot target=littledog_payload noise.qpos_std=0.002

Each target member (or only `member=<name>`) runs as one Sim of `episodes` environments,
as `s2r eval` runs it: the member's board, Params and actuator overrides, and a seeded
initial-state perturbation per episode (Sim seed `seed·1000 + member index`). Every
control step is logged (transfer.logs) for `duration_s` (default: the target's):
time, qpos, qvel, the commanded ctrl, actuator_force, sensordata and foot contacts.

Contacts come from a touch sensor per foot that the recording adds to the robot (a site
1.2× the foot geom, `<foot>_touch`): `contacts` is touch > 0 and `sensordata` holds the
normal forces [N], after any sensors of the model. Sensors do not change the dynamics.
`actuator_force` and `sensordata` of row t are those of state t under command t (a
forward pass before each step, as sysid's recorder does), so one row belongs together.
`controller.base=fixed` records with the trunk welded in the air (transfer.excitation).
`floor=flat` records the member's robot (Params, actuators) on the flat floor instead of
its board: the world `s2r sysid` replays its windows in.

Each episode's metadata holds the Params of the member in force, read back from the sim
(`sim.read(address)`) so that identification can report the truth, and `recording` holds
the rest: member, env, sim seed, noise, the controller config, actuator overrides,
terrain. `noise.qpos_std` / `noise.qvel_std` add Gaussian noise to the logged qpos/qvel
only (the controller sees the true state); orientations are turned by a rotation vector of
that std per axis (`transfer.spatial.noisy_qpos`). An episode
whose simulation diverges ends with its last good row (a warning says so).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import hydra
import mujoco
import numpy as np
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, did_you_mean
from robots.graph import BodyGraph
from transfer.apps.common import hydra_app
from transfer.excitation import EditedGraph, fixed_base
from transfer.logs import FREE_SUFFIXES, LogWriter
from transfer.rollouts import EpisodeMeta
from transfer.sim import Sim
from transfer.spatial import noisy_qpos
from transfer.targets import Member, Target, perturb_initial_state

log = logging.getLogger(__name__)
FLOORS = ("member", "flat")

TOUCH_SITE_SCALE = 1.2
_FREE, _BALL = mujoco.mjtJoint.mjJNT_FREE.value, mujoco.mjtJoint.mjJNT_BALL.value


@hydra_app("rollout")
def main(cfg: DictConfig, out: Path) -> dict:
    from robots.graph import load_robot

    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target)
    target.check_robot(graph.name)
    members = _members(target, cfg.member)
    path = Path(cfg.out) if cfg.out else out / "rollouts.mcap"
    duration = float(cfg.duration_s if cfg.duration_s is not None else target.duration_s)
    episodes, seed = int(cfg.episodes), int(cfg.seed)
    noise = {"qpos_std": float(cfg.noise.qpos_std), "qvel_std": float(cfg.noise.qvel_std)}
    base = cfg.controller.get("base", "standing")
    floor = str(cfg.get("floor", "member"))
    if floor not in FLOORS:
        raise UserError(f"floor={floor}: unknown; floor=member (the member's board) or floor=flat (the flat floor)")
    start, rows = time.perf_counter(), 0
    with LogWriter(path, float_dtype=np.dtype(cfg.log.float_dtype), flush_every_s=float(cfg.log.flush_every_s),
                   view_hz=float(cfg.log.view_hz), overwrite=bool(cfg.overwrite)) as writer:
        for n, (k, member) in enumerate(members):
            variant = with_touch_sensors(member.robot_variant(graph))
            if base == "fixed":
                variant = fixed_base(variant)
            terrain = None if floor == "flat" else member.terrain
            sim = Sim(variant, episodes, terrain=terrain, nthread=cfg.nthread, seed=seed * 1000 + k,
                      reset_hooks=[perturb_initial_state(target.perturbation)])
            if member.values:
                sim.apply(member.pset)
            controller = _instantiate(cfg.controller, graph=variant, model=sim.model)
            recording = {"member": member.name, "sim_seed": seed * 1000 + k, "noise": noise, "base": base,
                         "controller": OmegaConf.to_container(cfg.controller, resolve=True),
                         "actuators": member.actuators, "perturbation": dataclasses.asdict(target.perturbation),
                         "terrain": None if terrain is None else dataclasses.asdict(terrain)}
            ids = [writer.begin_episode(_meta(sim, variant, member, target, controller, seed, e),
                                        {**recording, "env": e}, columns(sim.model)) for e in range(episodes)]
            rows += record(sim, controller, int(round(duration / sim.dt)), writer, ids, noise,
                           np.random.default_rng([seed, k, 1]))
            log.info("[%d/%d] %s: %d episodes x %.1f s (%.1f s)", n + 1, len(members), member.name, episodes,
                     duration, time.perf_counter() - start)
    size = path.stat().st_size
    print(f"{graph.name} {_name(controller)} under {target.name}: {len(members) * episodes} episodes "
          f"({len(members)} members x {episodes}) of {duration:g} s, {rows} steps -> {path} ({size / 1e6:.2f} MB)")
    return {"robot": graph.name, "target": target.name, "members": [m.name for _, m in members],
            "episodes": len(members) * episodes, "duration_s": duration, "steps": rows, "out": str(path),
            "bytes": size, "seconds": time.perf_counter() - start}


def record(sim: Sim, controller, steps: int, writer: LogWriter, ids: list[int], noise: dict,
           rng: np.random.Generator) -> int:
    """Reset sim, run steps control steps, log every row to writer; returns rows logged.

    Rows are gathered for all environments into blocks of the writer's block size, so
    the writer gets one call per episode per block (what a kill can lose is unchanged).
    """
    sim.reset()
    model = sim.model
    force = sim.batch.bind("actuator_force")
    sensors = sim.batch.bind("sensordata") if model.nsensordata else None
    touch = np.array([model.sensor(f"{f}_touch").adr[0] for f in sim.graph.meta.feet], dtype=int)
    quats = [slice(a, a + 4) for a, t in _joint_qpos(model) if t in (_FREE, _BALL)]
    block = writer.rows_per_block(sim.dt)
    buf: dict[str, np.ndarray] = {}
    alive = np.ones(sim.num_envs, bool)
    rows, filled = 0, 0

    def flush(envs) -> None:
        for e in envs:
            writer.append(ids[e], {k: v[:filled, e] for k, v in buf.items()})

    for k in range(steps):
        ctrl = np.asarray(controller(sim.time, sim.qpos, sim.qvel), dtype=float)
        # torques and sensors of (state t, command t), not of the last substep: one row belongs
        # together (a forward pass leaves the trajectory bit-identical, delays included)
        sim.ctrl[:] = ctrl
        sim.batch.forward()
        qpos = noisy_qpos(sim.qpos, quats, noise["qpos_std"], rng) if noise["qpos_std"] else sim.qpos
        qvel = sim.qvel + rng.normal(0.0, noise["qvel_std"], sim.qvel.shape) if noise["qvel_std"] else sim.qvel
        row = {"time": sim.time, "qpos": qpos, "qvel": qvel, "ctrl": ctrl, "actuator_force": force}
        if sensors is not None:
            row["sensordata"] = sensors
            row["contacts"] = sensors[:, touch] > 0
        for name, v in row.items():
            if name not in buf:
                buf[name] = np.zeros((block, *v.shape), v.dtype)
            buf[name][filled] = v
        filled += 1
        rows += int(alive.sum())
        sim.step(ctrl)
        ended = np.flatnonzero(sim.diverged & alive)
        for e in ended:
            log.warning("episode %d diverged at t=%.3f s: its log ends there", ids[e], float(sim.time[e]))
        flush(ended)
        alive[ended] = False
        if filled == block or k == steps - 1:
            flush(np.flatnonzero(alive))
            filled = 0
    for i in ids:
        writer.end_episode(i)
    return rows


def with_touch_sensors(graph: BodyGraph) -> BodyGraph:
    """graph with a touch sensor `<foot>_touch` on a site 1.2x each foot geom."""

    def add(spec: mujoco.MjSpec, g: BodyGraph) -> None:
        for foot in g.meta.feet:
            geom = spec.geom(foot)
            site = geom.parent.add_site(name=f"{foot}_touch", type=mujoco.mjtGeom(geom.type),
                                        size=geom.size * TOUCH_SITE_SCALE, pos=geom.pos, quat=geom.quat)
            if not np.isnan(geom.fromto[0]):
                site.fromto = geom.fromto
            spec.add_sensor(name=f"{foot}_touch", type=mujoco.mjtSensor.mjSENS_TOUCH,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name)

    return EditedGraph(graph, [add]) if graph.meta.feet else graph


def columns(model: mujoco.MjModel) -> dict[str, list[str]]:
    """Column names of every logged signal, from the model (see docs/log_schema.md)."""
    qpos: list[str] = []
    qvel: list[str] = []
    for j in range(model.njnt):
        name, kind = model.joint(j).name, model.jnt_type[j]
        if kind == _FREE:
            qpos += [name + s for s in FREE_SUFFIXES]
            qvel += [name + s for s in (".vx", ".vy", ".vz", ".wx", ".wy", ".wz")]
        elif kind == _BALL:
            qpos += [name + s for s in FREE_SUFFIXES[3:]]
            qvel += [name + s for s in (".wx", ".wy", ".wz")]
        else:
            qpos.append(name)
            qvel.append(name)
    acts = [model.actuator(i).name for i in range(model.nu)]
    sensors = []
    for i in range(model.nsensor):
        s = model.sensor(i)
        sensors += [s.name] if s.dim[0] == 1 else [f"{s.name}[{d}]" for d in range(s.dim[0])]
    feet = [model.sensor(i).name.removesuffix("_touch") for i in range(model.nsensor)
            if model.sensor(i).name.endswith("_touch")]
    return {"time": ["time"], "qpos": qpos, "qvel": qvel, "ctrl": acts, "actuator_force": acts,
            "sensordata": sensors, "contacts": feet}


def _meta(sim: Sim, graph: BodyGraph, member: Member, target: Target, controller, seed: int, env: int) -> EpisodeMeta:
    model = sim.model
    ids = np.array([env])
    # the environment's own timestep: a member (or set=) may override option/timestep
    timestep = float(sim.read("option/timestep", ids).ravel()[0])
    return EpisodeMeta(
        robot=graph.name, controller=_name(controller), seed=seed,
        params={address: sim.read(address, ids)[0].ravel().tolist() for address in member.values},
        target=f"{target.name}/{member.name}",
        joint_names=tuple(model.joint(j).name for j in range(model.njnt)),
        actuator_names=tuple(model.actuator(i).name for i in range(model.nu)),
        feet=tuple(graph.meta.feet), timestep_s=timestep, control_dt_s=timestep * sim.decimation, source="sim",
    )


def _members(target: Target, name: str | None) -> list[tuple[int, Member]]:
    members = list(enumerate(target.members))
    if name is None:
        return members
    names = [m.name for m in target.members]
    if str(name) not in names:
        raise UserError(f"member={name}: no such member of target {target.name}{did_you_mean(str(name), names)}; "
                        f"members: {', '.join(names)}")
    return [members[names.index(str(name))]]


def _joint_qpos(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """(qpos address of the rotation, joint type) per joint; free joints rotate at adr + 3."""
    return [(int(model.jnt_qposadr[j]) + (3 if model.jnt_type[j] == _FREE else 0), int(model.jnt_type[j]))
            for j in range(model.njnt)]


def _instantiate(cfg: DictConfig, **kwargs):
    """hydra.utils.instantiate, with a UserError of the target's own kept one line."""
    from hydra.errors import InstantiationException

    try:
        return hydra.utils.instantiate(cfg, **kwargs)
    except InstantiationException as err:
        if isinstance(err.__cause__, UserError):
            raise err.__cause__ from None
        raise


def _name(controller) -> str:
    """A controller's name in logs: its `label`, else its class name without 'Controller'."""
    label = getattr(controller, "label", None)
    return label if isinstance(label, str) else type(controller).__name__.removesuffix("Controller").lower()
