"""Disturbances: observation noise, pushes and a tilted gravity vector.

    noise = ObservationNoise(std=0.01, bias_std=0.005)
    noise.reset(np.arange(num_envs), rng, n_obs=48)   # per-env bias, drawn at reset
    obs = noise.apply(obs, rng)                       # + bias + white noise, each step
    push = Push(interval_s=(2.0, 4.0), impulse_n_s=0.3, body="trunk")
    sim = Sim(graph, 512, reset_hooks=[push, GravityTilt(3.0)], step_hooks=[push.step])

Three of the few stateful objects of the package, each holding only per-environment
arrays (a bias, the next push time) in a private dict; their configuration is frozen.
`ObservationNoise` is applied by whoever builds observations (the policy env), not by
the Sim. `Push` is both a reset hook (it draws each environment's first push time) and a
step hook (`push.step`): when an environment's time passes its push time, a horizontal
force of impulse / control period in a uniformly random direction acts on the body's
CoM (`xfrc_applied`) for one control step, and the next push is drawn `interval_s`
later. It writes only the force's x, y components of that body while a push is on.
`GravityTilt` rotates the nominal gravity vector by an angle uniform in
[0, max_deg], in a uniformly random direction, keeping |g|: the same as standing on a
slope of that angle.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean

if TYPE_CHECKING:
    from transfer.sim import Sim


@dataclass(frozen=True)
class ObservationNoise:
    """Additive observation noise: a bias per environment and episode, white noise per step.

    obs' = obs + b + n with b ~ N(0, bias_std²) drawn at `reset` and n ~ N(0, std²) at each
    `apply`, per observation component, in the observation's units.
    """

    std: float
    """White noise standard deviation, per step."""
    bias_std: float = 0.0
    """Standard deviation of the bias, drawn per environment at reset."""
    _state: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.std < 0 or self.bias_std < 0:
            raise UserError(f"ObservationNoise: std={self.std:g} and bias_std={self.bias_std:g} must be >= 0")

    @property
    def bias(self) -> np.ndarray | None:
        """(num_envs, n_obs) biases in force, or None before the first reset."""
        return self._state.get("bias")

    def reset(self, ids: np.ndarray, rng: np.random.Generator, n_obs: int) -> None:
        """Draw new biases for environments ids (reset every environment once first)."""
        ids = np.asarray(ids, dtype=np.int64)
        bias = self._state.get("bias")
        need = int(ids.max()) + 1 if len(ids) else 0
        if bias is None or bias.shape[1] != n_obs or len(bias) < need:
            grown = np.zeros((max(need, 0 if bias is None else len(bias)), n_obs))
            if bias is not None and bias.shape[1] == n_obs:
                grown[: len(bias)] = bias
            bias = self._state["bias"] = grown
        bias[ids] = self.bias_std * rng.standard_normal((len(ids), n_obs))

    def apply(self, obs, rng: np.random.Generator):
        """obs (num_envs, n_obs), numpy or torch, plus bias and fresh white noise."""
        bias = self._state.get("bias")
        if bias is None or bias.shape[0] < obs.shape[0] or bias.shape[1] != obs.shape[1]:
            raise ValueError(
                f"ObservationNoise.apply: obs {tuple(obs.shape)} but biases "
                f"{None if bias is None else bias.shape}; call reset(ids, rng, n_obs) for every env first"
            )
        noise = bias[: obs.shape[0]] + self.std * rng.standard_normal(tuple(obs.shape))
        if isinstance(obs, np.ndarray):
            return obs + noise
        import torch

        return obs + torch.as_tensor(noise, dtype=obs.dtype, device=obs.device)


@dataclass(frozen=True)
class Push:
    """A reset hook and a step hook (`step`) that push `body` at random times.

    Contract: `push(sim, ids, rng)` on reset draws the first push time of ids;
    `push.step(sim, rng)` before each control step clears last step's force and starts
    the pushes that are due.
    """

    interval_s: Sequence[float]
    """(lo, hi): time between pushes, uniform [s]."""
    impulse_n_s: float
    """Impulse of one push [N·s]: a force impulse_n_s / control period for one control step."""
    body: str = ""
    """Body pushed (at its CoM); '' is the robot's base body."""
    _state: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.interval_s) != 2 or not 0 < self.interval_s[0] <= self.interval_s[1]:
            raise UserError(
                f"Push: interval_s={list(self.interval_s)} must be [lo, hi] with 0 < lo <= hi [s]"
            )

        if self.impulse_n_s < 0:
            raise UserError(f"Push: impulse_n_s={self.impulse_n_s:g} must be >= 0 (the direction is random)")

    def describe(self, model, base_body: str) -> dict[str, Any]:
        """What `s2r dr show` adds to the term's fields: the body pushed."""
        return {"body": self.body or base_body}

    def scaled(self, scale) -> Push:
        """The push for a robot of `transfer.scale.RobotScale` scale: the impulse × its mass, the same shove in m/s."""
        if scale.mass == 1.0:
            return self
        return dataclasses.replace(self, impulse_n_s=self.impulse_n_s * scale.mass)

    def body_name(self, sim: Sim) -> str:
        return self.body or str(sim.graph.meta.base_body)

    def _interval(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """count times to the next push [s]."""
        return rng.uniform(float(self.interval_s[0]), float(self.interval_s[1]), count)

    def __call__(self, sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        st = self._arrays(sim, rng)
        st["next"][ids] = sim.time[ids] + self._interval(rng, len(ids))
        pushed = ids[st["active"][ids]]
        st["xfrc"][pushed, st["body_id"], :2] = 0.0
        st["active"][ids] = False

    def step(self, sim: Sim, rng: np.random.Generator) -> None:
        st = self._arrays(sim, rng)
        xfrc = st["xfrc"]
        b = st["body_id"]
        xfrc[st["active"], b, :2] = 0.0
        due = sim.time >= st["next"]
        st["active"] = due
        k = int(due.sum())
        if not k:
            return
        yaw = rng.uniform(0.0, 2 * math.pi, k)
        force = self.impulse_n_s / sim.dt
        xfrc[due, b, 0] = force * np.cos(yaw)
        xfrc[due, b, 1] = force * np.sin(yaw)
        st["next"][due] = sim.time[due] + self._interval(rng, k)

    def check(self, model: mujoco.MjModel) -> None:
        """UserError if the body is not in the model."""
        names = [model.body(i).name for i in range(1, model.nbody)]
        if self.body and self.body not in names:
            raise UserError(f"Push: no body {self.body!r}{did_you_mean(self.body, names)}; bodies: {', '.join(names)}")

    def _arrays(self, sim: Sim, rng: np.random.Generator) -> dict[str, Any]:
        st = self._state
        if st.get("sim") is not sim:  # first use, or a new Sim: push times for every env
            st.clear()
            st["sim"] = sim
            st["xfrc"] = sim.batch.bind("xfrc_applied")
            st["body_id"] = sim.model.body(self.body_name(sim)).id
            st["next"] = np.asarray(sim.time) + self._interval(rng, sim.num_envs)
            st["active"] = np.zeros(sim.num_envs, bool)
        return st


@dataclass(frozen=True)
class GravityTilt:
    """A reset hook tilting option/gravity by up to max_deg, keeping its magnitude.

    Contract: `tilt(sim, ids, rng)` writes option/gravity for ids.
    """

    max_deg: float
    """Largest tilt from the nominal gravity direction [deg]; the tilt is uniform in [0, max_deg]."""

    def __post_init__(self) -> None:
        if not 0 <= self.max_deg <= 90:
            raise UserError(f"GravityTilt: max_deg={self.max_deg:g} must be in [0, 90] degrees")

    def widened(self, factor: float) -> GravityTilt:
        """The curriculum's widening: factor times the largest tilt, at most 90°."""
        return dataclasses.replace(self, max_deg=min(90.0, self.max_deg * factor))

    def __call__(self, sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        sim.write("option/gravity", self.sample(sim.nominal("option/gravity")[0], rng, len(ids))[:, None], ids)

    def sample(self, g0: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
        """(count, 3) gravity vectors: g0 rotated by a random tilt."""
        g0 = np.asarray(g0, float)
        mag = float(np.linalg.norm(g0))
        if mag == 0:
            return np.zeros((count, 3))
        d = g0 / mag
        e1 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d, e1)
        tilt = np.radians(rng.uniform(0.0, self.max_deg, count))[:, None]
        yaw = rng.uniform(0.0, 2 * math.pi, count)[:, None]
        side = np.cos(yaw) * e1 + np.sin(yaw) * e2
        return mag * (np.cos(tilt) * d + np.sin(tilt) * side)
