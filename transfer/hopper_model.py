"""The seed's 1-D hopper: a point mass that bounces on a spring-damper over sine terrain.

    terrain = SineTerrain()                              # nominal a1=0.10, a2=0.05, w1=4, w2=1.3
    roll = simulate(terrain, z0=np.array([0.5, 0.4]), vz0=np.array([4.5, 3.0]), num_steps=1500)
    roll.states.shape                                    # (2, 1501, 2): [z, z_dot] [m, m/s]
    roll.contact.mean()                                  # fraction of stance transitions
    wide = simulate(sine_batch(terrains), z0, vz0, 1500)  # trajectory i on terrains[i]

Dynamics (SEEDS.md, "Hybrid contact dynamics and the 1D hopper"): height z, vertical
velocity v = ż, horizontal drift x = x0 + vx t. Flight: z̈ = −g. Stance:
m z̈ = −m g − k (z − h(x_c)) − b ż. One explicit (forward) Euler step of dt per
transition, both updates from the old state:

    z[t+1] = z[t] + dt v[t],    v[t+1] = v[t] + dt a(z[t], v[t], mode[t])

Mode switches are decided from s[t] before the step (so `contact[:, t]` is the mode the
transition t -> t+1 used): flight -> stance (touchdown) when z <= h(x) and v <= 0, and the
contact point is frozen there, x_c = x[t]; stance -> flight (liftoff) when
z > h(x_c) + 1e-3. The seed writes the stance force with h(x_c), "the contact point", and
does not say whether x_c moves with the drift; we read it as a planted foot: h is sampled
once at touchdown, and the liftoff test uses the same h(x_c), so the spring's rest length
and its release point agree. (Sampling h at the drifting x instead would make a sloped
patch feed energy into the spring during stance.)

There is no actuation: the damper takes energy at every stance (a hopper landing at
4.4 m/s on flat ground lifts off at 2.1 m/s, slower landings lose a larger share), so hops
decay, and a hopper left long enough rests in stance at z = h(x_c) − m g / k. Forward Euler adds a little energy to the
spring (a factor 1 + (k/m) dt² per step, 8e-4 at dt = 2 ms), far less than the damper
removes over a stance. Everything is vectorized over trajectories; the time loop is
Python: about 20-40 µs per step for tens of trajectories, 170 µs for a thousand.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from transfer.terrain import SineTerrain, sine_terrain

log = logging.getLogger(__name__)

Terrain: TypeAlias = Callable[[np.ndarray], np.ndarray]
"""x (N,) [m] -> h (N,) [m]: the terrain height under each of N trajectories; entry i may
use its own terrain (see `sine_batch`), or every entry the same one (a `SineTerrain`)."""


@dataclass(frozen=True)
class HopperParams:
    """Physical constants of the hopper; defaults are the seed's."""

    mass_kg: float = 1.0
    stiffness_n_m: float = 200.0
    damping_n_s_m: float = 5.0
    gravity_m_s2: float = 9.81
    dt_s: float = 0.002
    """Explicit Euler step [s]."""
    vx_m_s: float = 1.5
    """Horizontal drift: x = x0 + vx t [m/s]."""
    liftoff_margin_m: float = 1e-3
    """Liftoff when z > h(x_c) + this [m]."""

    @property
    def rest_offset_m(self) -> float:
        """Static compression m g / k [m]: a resting hopper sits this far below h(x_c)."""
        return self.mass_kg * self.gravity_m_s2 / self.stiffness_n_m


@dataclass(frozen=True)
class HopperRollout:
    """N simulated trajectories of T transitions."""

    states: np.ndarray
    """(N, T+1, 2): [z, ż] at each step [m, m/s]."""
    x: np.ndarray
    """(N, T+1): horizontal position [m]."""
    contact: np.ndarray
    """(N, T) bool: True where transition t -> t+1 was a stance step."""
    contact_x: np.ndarray
    """(N, T): frozen contact point x_c of stance steps [m]; NaN in flight."""
    params: HopperParams

    @property
    def num_steps(self) -> int:
        return self.contact.shape[1]

    def transitions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s_t, s_{t+1}, contact_t), each flattened over trajectories: (N T, 2), (N T, 2), (N T,)."""
        return (self.states[:, :-1].reshape(-1, 2), self.states[:, 1:].reshape(-1, 2),
                self.contact.reshape(-1))


def sine_batch(terrains: Sequence[SineTerrain]) -> Terrain:
    """One terrain per trajectory: entry i of x is looked up on terrains[i]."""
    a1, a2, w1, w2 = (np.array([getattr(t, f) for t in terrains]) for f in ("a1", "a2", "w1", "w2"))
    return lambda x: sine_terrain(x, a1, a2, w1, w2)  # type: ignore[arg-type]  # it broadcasts arrays


def acceleration(z: np.ndarray, v: np.ndarray, h_c: np.ndarray, stance: np.ndarray,
                 p: HopperParams) -> np.ndarray:
    """z̈ [m/s²]: −g in flight; −g − (k (z − h_c) + b v) / m in stance."""
    spring = (p.stiffness_n_m * (z - h_c) + p.damping_n_s_m * v) / p.mass_kg
    return -p.gravity_m_s2 - np.where(stance, spring, 0.0)


def simulate(terrain: Terrain, z0: np.ndarray | float, vz0: np.ndarray | float, num_steps: int,
             params: HopperParams | None = None, x0: float | np.ndarray = 0.0) -> HopperRollout:
    """Roll N hoppers forward num_steps explicit Euler steps; every one starts in flight.

    Args:
        terrain: heights under the N trajectories (a `SineTerrain`, or `sine_batch(...)`).
        z0, vz0: initial height [m] and vertical velocity [m/s], shape (N,) (or scalars).
        num_steps: transitions T to simulate.
        params: constants; the seed's by default.
        x0: initial horizontal position [m], scalar or (N,).

    Raises:
        ValueError: num_steps < 1, or z0 / vz0 / x0 do not broadcast to one shape (N,).
    """
    p = params or HopperParams()
    if num_steps < 1:
        raise ValueError(f"num_steps={num_steps}: must be >= 1")
    try:
        z, v, x = (np.array(a, dtype=float) for a in np.broadcast_arrays(z0, vz0, x0))
    except ValueError as err:
        raise ValueError(f"z0, vz0, x0 shapes {np.shape(z0)}, {np.shape(vz0)}, {np.shape(x0)} "
                         "do not broadcast to one (N,)") from err
    z, v, x = z.reshape(-1), v.reshape(-1), x.reshape(-1)
    n = z.size
    states = np.empty((n, num_steps + 1, 2))
    xs = x[:, None] + p.vx_m_s * p.dt_s * np.arange(num_steps + 1)
    contact = np.zeros((n, num_steps), dtype=bool)
    contact_x = np.full((n, num_steps), np.nan)
    stance = np.zeros(n, dtype=bool)
    x_c, h_c = np.full(n, np.nan), np.zeros(n)
    states[:, 0, 0], states[:, 0, 1] = z, v
    for t in range(num_steps):
        x = xs[:, t]
        touchdown = ~stance & (z <= terrain(x)) & (v <= 0.0)
        if touchdown.any():
            x_c = np.where(touchdown, x, x_c)
            h_c = np.where(touchdown, terrain(x_c), h_c)
        liftoff = stance & (z > h_c + p.liftoff_margin_m)
        stance = (stance | touchdown) & ~liftoff
        a = acceleration(z, v, h_c, stance, p)
        z, v = z + p.dt_s * v, v + p.dt_s * a
        states[:, t + 1, 0], states[:, t + 1, 1] = z, v
        contact[:, t] = stance
        contact_x[:, t] = np.where(stance, x_c, np.nan)
    log.debug("simulated %d hoppers x %d steps, %.1f%% stance", n, num_steps, 100 * contact.mean())
    return HopperRollout(states=states, x=xs, contact=contact, contact_x=contact_x, params=p)


def energy_j(states: np.ndarray, h_c: np.ndarray | float, stance: np.ndarray | bool,
             p: HopperParams | None = None) -> np.ndarray:
    """Mechanical energy ½ m ż² + m g z (+ ½ k (z − h_c)² in stance) [J], states (..., 2)."""
    p = p or HopperParams()
    z, v = states[..., 0], states[..., 1]
    spring = np.where(stance, 0.5 * p.stiffness_n_m * (z - h_c) ** 2, 0.0)
    return 0.5 * p.mass_kg * v**2 + p.mass_kg * p.gravity_m_s2 * z + spring
