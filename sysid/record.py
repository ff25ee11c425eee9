"""Episodes recorded from a Sim in memory: what sysid fits, without a log file.

    sim = Sim(graph, 1, nthread=1)
    sim.apply(ParameterSet.from_dict({"body/trunk/mass": 2.3, "actuator/.*/delay": 0.012}))
    exc = ExcitationController(graph, sim.model, amplitude_rad=0.1)   # transfer.excitation
    ep = record(sim, exc, duration_s=20.0, noise=SensorNoise(qpos=1e-3, qvel=2e-2),
                rng=np.random.default_rng(0), truth=["body/trunk/mass", "actuator/.*/delay"])

The rows are those of `transfer.rollouts` and of `s2r rollout` (transfer/apps/rollout.py,
which writes them to MCAP instead): row t holds the state at time[t] and ctrl[t],
applied from time[t] to time[t+1]; `actuator_force[t]` is the torque at that instant
(state t, command t: a forward pass before the step, which leaves the trajectory
bit-identical), so (q, v, a, tau) of one row belong together. White Gaussian sensor
noise is added to the logged qpos and qvel only (orientations turned by a rotation vector
of the same std per axis, `transfer.spatial.noisy_qpos`);
the controller and the simulation see the true state. `meta.params` holds the values in
force of every address in `truth`, read back from the simulation.

`substeps=1` logs every physics step, with the controller called every step (the rate
the torque regressor's accelerations want); by default a row is a control step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from transfer.episodes import Controller
from transfer.rollouts import Episode, EpisodeMeta
from transfer.sim import Sim
from transfer.spatial import noisy_qpos

_FREE = mujoco.mjtJoint.mjJNT_FREE.value


@dataclass(frozen=True)
class SensorNoise:
    """White Gaussian noise std on the logged state: qpos [rad or m], qvel [rad/s or m/s]."""

    qpos: float = 0.0
    qvel: float = 0.0


def record(
    sim: Sim,
    controller: Controller,
    duration_s: float,
    noise: SensorNoise = SensorNoise(),
    rng: np.random.Generator | None = None,
    truth: Sequence[str] = (),
    substeps: int | None = None,
) -> Episode:
    """Reset sim and log environment 0 under controller for duration_s (module docstring)."""
    rng = np.random.default_rng(0) if rng is None else rng
    model = sim.model
    sim.reset()
    force = sim.batch.bind("actuator_force")
    env = np.zeros(1, dtype=np.int64)
    substeps = sim.decimation if substeps is None else int(substeps)
    row_dt = substeps * float(model.opt.timestep)
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("time", "qpos", "qvel", "ctrl", "actuator_force")}
    for _ in range(int(round(duration_s / row_dt)) + 1):
        u = np.asarray(controller(sim.time[:1], sim.qpos[:1], sim.qvel[:1]), dtype=float)[0]
        sim.ctrl[0] = u
        sim.batch.forward(env)
        for key, value in (("time", sim.time[0]), ("qpos", sim.qpos[0]), ("qvel", sim.qvel[0]),
                           ("ctrl", u), ("actuator_force", force[0])):
            rows[key].append(np.array(value, dtype=float))
        if substeps == sim.decimation:
            sim.step()
        else:
            sim.batch.step(nstep=substeps)
    signals = {k: np.stack(v) for k, v in rows.items()}
    signals["qpos"] = _noisy_qpos(model, signals["qpos"], noise.qpos, rng)
    signals["qvel"] = signals["qvel"] + noise.qvel * rng.standard_normal(signals["qvel"].shape)
    meta = EpisodeMeta(
        robot=sim.graph.name,
        controller=str(getattr(controller, "label", type(controller).__name__)),
        params={a: sim.read(a)[0].ravel().tolist() for a in truth},
        joint_names=tuple(model.joint(j).name for j in range(model.njnt)),
        actuator_names=tuple(model.actuator(i).name for i in range(model.nu)),
        feet=tuple(sim.graph.meta.feet),
        timestep_s=float(model.opt.timestep),
        control_dt_s=row_dt,
        source="sim",
    )
    return Episode(meta=meta, signals=signals)


def _noisy_qpos(model: mujoco.MjModel, qpos: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    quats = [slice(int(model.jnt_qposadr[j]) + 3, int(model.jnt_qposadr[j]) + 7) for j in np.flatnonzero(model.jnt_type == _FREE)]
    return noisy_qpos(qpos, quats, std, rng)
