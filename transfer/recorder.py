"""The one recorder: a controller on a Sim, every control step of every environment into a log.

    variant = with_touch_sensors(graph)                     # foot contact sensors for the log
    sim = Sim(variant, episodes, ...)
    ids = [writer.begin_episode(episode_meta(sim, variant, member, values, target, label(ctrl), seed, e),
                                recording, columns(sim.model)) for e in range(episodes)]
    rows = record(sim, ctrl, steps, writer, ids, noise, rng)

`s2r rollout`, sysid's and the residual's in-process recordings all go through `record`;
`MemoryWriter` takes the writer's place where the episodes stay in memory (tests, fits
on a fresh recording), and `record_in_memory` is the one-call form of that.
A row holds the state, the command and the torques and sensors of (state t, command t):
`batch.forward()` after writing the controls, before the step, so one row belongs
together (delays included). Sensor noise (`noise`: `qpos_std` rad or m, rotations as a
rotation vector of that std per axis, `qvel_std`) is added to the logged copy only. An
episode that diverges ends its log at that step.
When the writer `wants_models` (a LogWriter with its 3D channels on), each episode's
model (`batch.get_model`, its Params included) goes to `add_model` and every row's body
poses (the batch's xpos and xquat, true, without the sensor noise) to `append`, for
Foxglove's 3D view (transfer.log_3d).
"""

from __future__ import annotations

import logging

import mujoco
import numpy as np

from robots.graph import BodyGraph
from transfer.excitation import EditedGraph
from transfer.log_view import FREE_SUFFIXES
from transfer.logs import LogWriter
from transfer.rollouts import Episode, EpisodeMeta
from transfer.sim import Sim
from transfer.spatial import noisy_qpos

log = logging.getLogger(__name__)

TOUCH_SITE_SCALE = 1.2
_FREE, _BALL = mujoco.mjtJoint.mjJNT_FREE.value, mujoco.mjtJoint.mjJNT_BALL.value


def record(sim: Sim, controller, steps: int, writer: LogWriter | MemoryWriter, ids: list[int], noise: dict,
           rng: np.random.Generator) -> int:
    """Reset sim, run steps control steps, log every row to writer; returns rows logged.

    Rows are gathered for all environments into blocks of the writer's block size, so
    the writer gets one call per episode per block (what a kill can lose is unchanged).
    """
    sim.reset()
    model = sim.model
    force = sim.batch.bind("actuator_force")
    sensors = sim.batch.bind("sensordata") if model.nsensordata else None
    names = {model.sensor(i).name for i in range(model.nsensor)}
    touch = np.array([model.sensor(f"{f}_touch").adr[0] for f in sim.graph.meta.feet if f"{f}_touch" in names],
                     dtype=int)
    quats = [slice(a, a + 4) for a, t in _joint_qpos(model) if t in (_FREE, _BALL)]
    block = writer.rows_per_block(sim.dt)
    buf: dict[str, np.ndarray] = {}
    poses = None
    if writer.wants_models:  # after the reset: the models its hooks wrote
        for env, i in enumerate(ids):
            writer.add_model(i, sim.batch.get_model(env))
        xpos, xquat = sim.batch.bind("xpos"), sim.batch.bind("xquat")
        poses = np.zeros((block, sim.num_envs, model.nbody, 7))
    alive = np.ones(sim.num_envs, bool)
    rows, filled = 0, 0

    def flush(envs) -> None:
        for e in envs:
            writer.append(ids[e], {k: v[:filled, e] for k, v in buf.items()},
                          None if poses is None else poses[:filled, e])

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
            if touch.size:
                row["contacts"] = sensors[:, touch] > 0
        for name, v in row.items():
            if name not in buf:
                buf[name] = np.zeros((block, *v.shape), v.dtype)
            buf[name][filled] = v
        if poses is not None:
            poses[filled, ..., :3], poses[filled, ..., 3:] = xpos, xquat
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


class MemoryWriter:
    """A LogWriter's episode calls, kept in memory: `episodes()` gives them as Episodes (no 3D view)."""

    wants_models = False

    def __init__(self) -> None:
        self._metas: list[EpisodeMeta] = []
        self._rows: list[dict[str, list[np.ndarray]]] = []

    def begin_episode(self, meta: EpisodeMeta, recording=None, columns=None) -> int:
        self._metas.append(meta)
        self._rows.append({})
        return len(self._metas) - 1

    def rows_per_block(self, control_dt_s: float) -> int:
        return 1024

    def add_model(self, episode: int, model: mujoco.MjModel) -> None:
        pass

    def append(self, episode: int, signals: dict[str, np.ndarray], poses: np.ndarray | None = None) -> None:
        for name, value in signals.items():
            self._rows[episode].setdefault(name, []).append(np.array(value, dtype=float))

    def end_episode(self, episode: int) -> None:
        pass

    def episodes(self) -> list[Episode]:
        return [Episode(meta=m, signals={k: np.concatenate(v) for k, v in rows.items()})
                for m, rows in zip(self._metas, self._rows)]


def record_in_memory(sim: Sim, controller, duration_s: float, noise: dict | None = None,
                     rng: np.random.Generator | None = None, truth=(), every_physics_step: bool = False) -> list[Episode]:
    """Every environment of sim under controller for duration_s, as Episodes (truth: addresses in meta.params).

    every_physics_step: a row (and a controller call) per physics step, the rate the
    torque regressor's accelerations want; by default a row is a control step.
    """
    noise = {"qpos_std": 0.0, "qvel_std": 0.0, **(noise or {})}
    rng = np.random.default_rng(0) if rng is None else rng
    decimation = sim.decimation
    if every_physics_step:
        sim.decimation = 1
    try:
        writer = MemoryWriter()
        ids = [writer.begin_episode(episode_meta(sim, sim.graph, "", list(truth), "sim", label(controller), 0, e))
               for e in range(sim.num_envs)]
        record(sim, controller, int(round(duration_s / sim.dt)) + 1, writer, ids, noise, rng)
    finally:
        sim.decimation = decimation
    return writer.episodes()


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


def episode_meta(sim: Sim, graph: BodyGraph, member: str, values, target: str, controller: str, seed: int,
                 env: int) -> EpisodeMeta:
    """The log's metadata of environment env: the Params it ran under (`values`' addresses, read back), its rates."""
    model = sim.model
    ids = np.array([env])
    # the environment's own timestep: a member (or set=) may override option/timestep
    timestep = float(sim.read("option/timestep", ids).ravel()[0])
    return EpisodeMeta(
        robot=graph.name, controller=controller, seed=seed,
        params={address: sim.read(address, ids)[0].ravel().tolist() for address in values},
        target=f"{target}/{member}" if member else target,
        joint_names=tuple(model.joint(j).name for j in range(model.njnt)),
        actuator_names=tuple(model.actuator(i).name for i in range(model.nu)),
        feet=tuple(graph.meta.feet), timestep_s=timestep, control_dt_s=timestep * sim.decimation, source="sim",
    )


def _joint_qpos(model: mujoco.MjModel) -> list[tuple[int, int]]:
    """(qpos address of the rotation, joint type) per joint; free joints rotate at adr + 3."""
    return [(int(model.jnt_qposadr[j]) + (3 if model.jnt_type[j] == _FREE else 0), int(model.jnt_type[j]))
            for j in range(model.njnt)]


def label(controller) -> str:
    """A controller's name in logs: its `label`, else its class name without 'Controller'."""
    label = getattr(controller, "label", None)
    return label if isinstance(label, str) else type(controller).__name__.removesuffix("Controller").lower()
