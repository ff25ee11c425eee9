"""Excitation: multisine servo set-points, and Episodes recorded from a Sim in memory.

    sim = Sim(graph, 1, nthread=1)
    sim.apply(ParameterSet.from_dict({"body/trunk/mass": 2.3, "actuator/.*/delay": 0.012}))
    ep = record(sim, Multisine(amplitude_rad=0.15, seed=0), duration_s=20.0,
                noise=SensorNoise(qpos=1e-3, qvel=2e-2), rng=np.random.default_rng(0),
                truth=["body/trunk/mass", "actuator/.*/delay"])

A multisine (a sum of sines of incommensurate frequencies, random phases per actuator)
excites every joint over a band of frequencies at once, which is what makes inertia,
damping, gains and delay separable. Set-points stay within `amplitude_rad` of the
nominal pose (and the actuators' ctrl ranges), so a standing robot keeps standing.

`record` steps environment 0 of a Sim and writes the rows of `transfer.rollouts`:
row t holds the state at time[t] and ctrl[t], applied from time[t] to time[t+1];
`actuator_force[t]` is the torque at that instant (state t, command t), computed with a
forward pass before the step, so (q, v, a, tau) of one row belong together. Sensor
noise, white and Gaussian, is added to qpos and qvel after the fact (free-joint
quaternions renormalized), never to what the simulation sees. `meta.params` holds the
values in force of every address in `truth`, read back from the simulation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from transfer.rollouts import Episode, EpisodeMeta
from transfer.sim import Sim

_FREE = mujoco.mjtJoint.mjJNT_FREE.value

# (time [s], nominal set-points (nu,), ctrl range (nu, 2) or None) -> set-points (nu,)
SetpointFn = Callable[[float, np.ndarray, np.ndarray | None], np.ndarray]


@dataclass(frozen=True)
class Multisine:
    """Set-points nominal + sum_k (amplitude / K) sin(2 pi f_k t + phase) per actuator."""

    amplitude_rad: float = 0.15
    """Peak deviation from the nominal set-point [rad]."""
    freqs_hz: tuple[float, ...] = (0.31, 0.73, 1.37, 2.11, 3.17, 4.63)
    """Frequencies [Hz], incommensurate so that no two joints move in lock-step."""
    seed: int = 0
    """Seeds the phases, one per actuator and frequency."""

    def __call__(self, time_s: float, nominal: np.ndarray, ctrl_range: np.ndarray | None) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0, 2 * np.pi, (len(nominal), len(self.freqs_hz)))
        f = np.asarray(self.freqs_hz)
        u = nominal + self.amplitude_rad / len(f) * np.sin(2 * np.pi * f * time_s + phase).sum(axis=1)
        if ctrl_range is not None:
            u = np.clip(u, ctrl_range[:, 0], ctrl_range[:, 1])
        return u


@dataclass(frozen=True)
class SensorNoise:
    """White Gaussian noise on the logged state: qpos [rad or m] and qvel [rad/s or m/s]."""

    qpos: float = 0.0
    qvel: float = 0.0


def record(
    sim: Sim,
    setpoints: SetpointFn,
    duration_s: float,
    noise: SensorNoise = SensorNoise(),
    rng: np.random.Generator | None = None,
    truth: Sequence[str] = (),
    controller: str = "multisine",
    substeps: int | None = None,
) -> Episode:
    """Reset sim and log environment 0 under setpoints for duration_s (see module doc).

    substeps: physics steps per row (default: the robot's control decimation); 1 logs
    at the physics rate, with the set-points updated every step (what the regressor's
    accelerations want).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    model = sim.model
    sim.reset()
    nominal = model.key("nominal").ctrl.copy()
    limited = model.actuator_ctrllimited.astype(bool)
    ctrl_range = np.where(limited[:, None], model.actuator_ctrlrange, [-np.inf, np.inf])
    force = sim.batch.bind("actuator_force")
    env = np.zeros(1, dtype=np.int64)
    substeps = sim.decimation if substeps is None else int(substeps)
    row_dt = substeps * float(model.opt.timestep)
    steps = int(round(duration_s / row_dt)) + 1
    rows: dict[str, list[np.ndarray]] = {k: [] for k in ("time", "qpos", "qvel", "ctrl", "actuator_force")}
    for _ in range(steps):
        u = setpoints(float(sim.time[0]), nominal, ctrl_range)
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
        controller=controller,
        params={a: sim.read(a)[0].ravel().tolist() for a in truth},
        joint_names=tuple(model.joint(j).name for j in range(model.njnt)),
        actuator_names=tuple(model.actuator(i).name for i in range(model.nu)),
        feet=tuple(sim.graph.meta.feet),
        timestep_s=float(model.opt.timestep),
        control_dt_s=row_dt,
    )
    return Episode(meta=meta, signals=signals)


def _noisy_qpos(model: mujoco.MjModel, qpos: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    out = qpos + std * rng.standard_normal(qpos.shape)
    for j in np.flatnonzero(model.jnt_type == _FREE):
        quat = slice(model.jnt_qposadr[j] + 3, model.jnt_qposadr[j] + 7)
        out[:, quat] /= np.linalg.norm(out[:, quat], axis=1, keepdims=True)
    return out
