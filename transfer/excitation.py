"""Excitation for system identification: multisines or chirps on the PD set-points.

    exc = ExcitationController(graph, model, signal="multisine", amplitude_rad=0.05,
                               band_hz=(0.5, 5.0), base="standing", seed=0)
    ctrl = exc(time, qpos, qvel)          # (num_envs, nu): nominal set-points + excitation
    hung = fixed_base(graph)              # the robot with its trunk welded in the air

Every position-type actuator (pd, dcmotor) gets the keyframe `nominal` set-point plus its
own excitation; torque motors stay at their nominal command (zero). The excitation of an
actuator is, with a = `amplitude_rad` and a ramp from 0 over `ramp_s`:

- `multisine`: a sum of `components` sines at distinct multiples of 1/`period_s`, log-spaced
  over `band_hz`, with random phases; scaled so that its peak over one period is a
  (found on a grid of 50 points per cycle of the highest frequency: within 0.2%). The
  signal is periodic with `period_s`, so a whole number of periods has an exact line
  spectrum (no leakage), the usual choice for frequency-domain identification.
- `chirp`: a logarithmic sweep a·sin(φ(t)) from band_hz[0] to band_hz[1] over `period_s`,
  repeated; each actuator starts at its own random point of the sweep.

Phases and sweep offsets are drawn per (environment, actuator) from
`np.random.default_rng([seed, env])`, so actuators are decorrelated, environment e gets
the same signal whatever the number of environments, and a rerun is identical. The
controller holds no other state: time comes in, as for every controller here.

Base. `standing`: the robot stands on its feet; keep amplitudes small (≈0.05 rad) so it
does not walk off or fall. `fixed`: the trunk is welded in the air by `fixed_base`, a
robot variant whose free joint is removed and whose base body is raised
`FIXED_BASE_CLEARANCE_M` above its nominal height. A weld by removal is exact (no soft
constraint that lets the trunk shake as a mocap weld does) and cheap, at the price of a
different qpos layout (no free joint: nq = number of joints) — the log records the
joint names, so readers see it. The app builds the variant when the controller config
says `base: fixed` (see transfer/apps/rollout.py).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import NOMINAL_KEY, BodyGraph

log = logging.getLogger(__name__)

SIGNALS = ("multisine", "chirp")
BASES = ("standing", "fixed")
FIXED_BASE_CLEARANCE_M = 0.3
# edits a robot-alone spec (graph's robot_spec) in place: (spec, graph) -> None
SpecEdit = Callable[[mujoco.MjSpec, BodyGraph], None]


class EditedGraph(BodyGraph):
    """graph's robot with spec edits applied after `robot_spec` (edits of graph kept)."""

    def __init__(self, graph: BodyGraph, edits: Sequence[SpecEdit]):
        self.edits = (*getattr(graph, "edits", ()), *edits)
        super().__init__(graph.meta)

    def robot_spec(self) -> mujoco.MjSpec:
        spec = super().robot_spec()
        for edit in self.edits:
            edit(spec, self)
        return spec


def fixed_base(graph: BodyGraph, clearance_m: float = FIXED_BASE_CLEARANCE_M) -> BodyGraph:
    """graph with its base welded clearance_m above its nominal height (see module docstring)."""

    def weld(spec: mujoco.MjSpec, g: BodyGraph) -> None:
        base = spec.body(g.meta.base_body) if g.meta.base_body else spec.worldbody.bodies[0]
        free = [j for j in base.joints if j.type == mujoco.mjtJoint.mjJNT_FREE]
        if not free:
            raise UserError(f"robot {g.name} has no free base joint to weld; use base=standing")
        for joint in free:
            spec.delete(joint)
        base.pos = [base.pos[0], base.pos[1], g.meta.base_height_m + clearance_m]

    return EditedGraph(graph, [weld])


class ExcitationController:
    """Nominal set-points plus a seeded multisine or chirp per position actuator."""

    def __init__(self, graph: BodyGraph, model: mujoco.MjModel, signal: str = "multisine",
                 amplitude_rad: float = 0.05, band_hz: Sequence[float] = (0.5, 5.0), period_s: float = 10.0,
                 components: int = 12, ramp_s: float = 0.5, base: str = "standing", seed: int = 0):
        if signal not in SIGNALS:
            raise UserError(f"excitation signal {signal!r}: choose one of {', '.join(SIGNALS)}")
        if base not in BASES:
            raise UserError(f"excitation base {base!r}: choose one of {', '.join(BASES)}")
        f0, f1 = (float(f) for f in band_hz)
        nyquist = 0.5 / graph.meta.control_dt_s
        if not 0 < f0 < f1 < nyquist:
            raise UserError(f"excitation band_hz [{f0}, {f1}]: need 0 < low < high < {nyquist:g} Hz "
                            f"(half the control rate of {graph.name})")
        if amplitude_rad <= 0 or period_s <= 0:
            raise UserError(f"excitation amplitude_rad {amplitude_rad} and period_s {period_s} must be > 0")
        self.signal, self.amplitude, self.band = signal, float(amplitude_rad), (f0, f1)
        self.period, self.ramp, self.base, self.seed = float(period_s), float(ramp_s), base, int(seed)
        self.nominal = model.key(NOMINAL_KEY).ctrl.copy()
        excited = [graph.meta.actuator_for(model.joint(model.actuator_trnid[i, 0]).name) for i in range(model.nu)]
        self.excited = np.array([a is not None and a.kind != "motor" for a in excited])
        limited = model.actuator_ctrllimited.astype(bool)
        self.low = np.where(limited, model.actuator_ctrlrange[:, 0], -np.inf)
        self.high = np.where(limited, model.actuator_ctrlrange[:, 1], np.inf)
        self.freqs = self._frequencies(int(components)) if signal == "multisine" else np.array([f0, f1])
        self._draws: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def label(self) -> str:
        """Names the excitation in logs: signal, base, amplitude, band, seed."""
        f0, f1 = self.band
        return f"excite/{self.signal}/{self.base}/{self.amplitude:g}rad/{f0:g}-{f1:g}Hz/seed{self.seed}"

    def __call__(self, time: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        t = np.asarray(time, dtype=float).reshape(-1)
        n = len(qpos)
        t = np.broadcast_to(t, (n,)) if len(t) in (1, n) else t
        offsets = self.excitation(t)
        ctrl = self.nominal + np.where(self.excited, offsets, 0.0)
        return np.clip(ctrl, self.low, self.high)

    def excitation(self, t: np.ndarray) -> np.ndarray:
        """(n, nu) set-point offsets at times t (n,) of environments 0..n-1 [rad]."""
        phase, scale = self._draw(len(t))
        ramp = np.clip(t / self.ramp, 0.0, 1.0) if self.ramp > 0 else np.ones_like(t)
        if self.signal == "multisine":
            arg = 2 * np.pi * self.freqs * t[:, None, None] + phase  # (n, nu, K)
            s = np.sin(arg).sum(axis=-1) * scale
        else:
            s = np.sin(self._sweep_phase((t[:, None] + phase[..., 0]) % self.period))
        return self.amplitude * ramp[:, None] * s

    def _frequencies(self, k: int) -> np.ndarray:
        """k distinct multiples of 1/period in the band, as evenly spaced in log as the grid allows."""
        f0, f1 = self.band
        lo, hi = int(np.ceil(f0 * self.period)), int(np.floor(f1 * self.period))
        if hi < lo:
            raise UserError(f"excitation band_hz [{f0}, {f1}] holds no multiple of 1/period_s = "
                            f"{1 / self.period:g} Hz; widen the band or lengthen period_s")
        grid = np.unique(np.round(np.geomspace(lo, hi, k)).astype(int))
        if len(grid) < k:
            log.info("excitation: %d of %d components fit the band on a %g Hz grid", len(grid), k, 1 / self.period)
        return grid / self.period

    def _sweep_phase(self, t: np.ndarray) -> np.ndarray:
        f0, f1 = self.band
        rate = np.log(f1 / f0) / self.period
        return 2 * np.pi * f0 * (np.exp(rate * t) - 1.0) / rate

    def _draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Per env: phases (nu, K) or sweep offsets (nu, 1), and multisine peak scales (nu,)."""
        if n not in self._draws:
            nu, k = len(self.nominal), len(self.freqs)
            phases, scales = [], []
            for env in range(n):
                rng = np.random.default_rng([self.seed, env])
                if self.signal == "multisine":
                    p = rng.uniform(0, 2 * np.pi, (nu, k))
                    # peak of each actuator's unit-amplitude sum over one period, on a fine grid
                    grid = np.arange(0, self.period, 1 / (50 * self.band[1]))
                    peak = np.abs(np.sin(2 * np.pi * self.freqs * grid[:, None, None] + p).sum(-1)).max(0)
                    phases.append(p)
                    scales.append(1.0 / peak)
                else:
                    phases.append(rng.uniform(0, self.period, (nu, 1)))
                    scales.append(np.ones(nu))
            self._draws[n] = (np.stack(phases), np.stack(scales))
        return self._draws[n]
