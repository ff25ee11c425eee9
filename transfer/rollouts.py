"""Recorded rollouts in memory: what a log holds, per episode, as numpy arrays.

    ep = Episode(meta=EpisodeMeta(robot="littledog", ...), signals={"qpos": (T, nq) array, ...})
    ep.signals["qpos"], ep.duration_s, ep.rate_hz

One `Episode` is one continuous run of one robot under one set of Params. Its signals
are sampled together at the control rate (or any fixed rate) and all have T rows:

| signal          | shape     | meaning                                                   |
|-----------------|-----------|-----------------------------------------------------------|
| `time`          | (T,)      | simulation or robot time [s]                              |
| `qpos`          | (T, nq)   | MuJoCo generalized positions (free joint: xyz, quat wxyz) |
| `qvel`          | (T, nv)   | MuJoCo generalized velocities (free joint: world linear)  |
| `ctrl`          | (T, nu)   | commanded action: PD set-points [rad] or torques [N·m]     |
| `actuator_force`| (T, nu)   | applied actuator torque [N·m]                              |
| `sensordata`    | (T, ns)   | the model's sensors (optional)                             |
| `contacts`      | (T, nfeet)| foot in contact with the ground, 0/1, in `meta.feet` order |

Rows are the state *after* the control step that applied `ctrl` of the previous row:
row t holds the state at time[t], and ctrl[t] is the command applied from time[t] to
time[t+1]. A real robot's log converts to this layout with its joint order mapped to the
model's by name (`meta.joint_names`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

REQUIRED_SIGNALS = ("time", "qpos", "qvel", "ctrl")
OPTIONAL_SIGNALS = ("actuator_force", "sensordata", "contacts")


@dataclass(frozen=True)
class EpisodeMeta:
    """Who and what an episode is: robot, Params in force, controller, seed."""

    robot: str
    controller: str = ""
    seed: int = 0
    params: dict[str, list[float]] = field(default_factory=dict)  # address -> values in force
    target: str = ""  # the target (member) the episode ran under, if simulated
    joint_names: tuple[str, ...] = ()  # qpos joint order (MuJoCo names)
    actuator_names: tuple[str, ...] = ()  # ctrl order
    feet: tuple[str, ...] = ()  # contacts order
    timestep_s: float = 0.002  # physics step of the simulator that made it (if simulated)
    control_dt_s: float = 0.01  # sampling period of the signals [s]
    source: str = "sim"  # sim | robot


@dataclass(frozen=True)
class Episode:
    """One episode's signals, (T, ...) each, and its metadata."""

    meta: EpisodeMeta
    signals: dict[str, np.ndarray]

    def __post_init__(self) -> None:
        missing = [s for s in REQUIRED_SIGNALS if s not in self.signals]
        if missing:
            raise ValueError(f"episode of {self.meta.robot}: missing signals {missing}")
        n = {k: len(v) for k, v in self.signals.items()}
        if len(set(n.values())) > 1:
            raise ValueError(f"episode of {self.meta.robot}: signals have different lengths {n}")

    @property
    def steps(self) -> int:
        return len(self.signals["time"])

    @property
    def duration_s(self) -> float:
        t = self.signals["time"]
        return float(t[-1] - t[0]) if len(t) else 0.0

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.meta.control_dt_s
