"""Perception DR: what is wrong with a height scan (`transfer.height_scan`) the policy sees.

    dr:                                     # configs/dr/perceptive.yaml
      scan_noise:  {_target_: transfer.dr.ScanNoise, noise_m: 0.027}
      map_offset:  {_target_: transfer.dr.MapOffset, xy_m: 0.02, z_m: 0.01, yaw_rad: 0.02}
      scan_latency: {_target_: transfer.dr.ScanLatency, steps: [0, 2]}
      scan_dropout: {_target_: transfer.dr.ScanDropout, rate: 0.02}

    perception = Perception.of(dr)          # the DR's perception terms, or an inactive one
    perception.reset(ids, rng)              # per-episode draws (map offset, latency)
    heights = scan.heights(sim, xy, yaw, perception.map_error)  # the map as registered
    values = perception.perceive(scan.normalize(z, heights + perception.noise(heights.shape, rng)), rng)

Four terms, each an entry of a `dr` config like the others, in LittleDog's units (scaled
to a robot by `scaled`, lengths by its leg):
- `ScanNoise`: uniform noise in +-noise_m on every point's height, every step (legged_gym
  and Isaac Lab: +-0.1 m for ANYmal, 2.7 cm at LittleDog's leg);
- `MapOffset`: the registration error of a scanned map, drawn per episode: the map is
  displaced by (dx, dy) uniform in +-xy_m, dz in +-z_m and rotated by dyaw in +-yaw_rad
  about the board's centre (`HeightScan.heights`);
- `ScanLatency`: the policy sees the scan of `steps` control steps ago, an integer drawn
  per episode in [low, high];
- `ScanDropout`: each point returns nothing with probability `rate` per step and reads 0
  (the nominal height over flat ground: no information).

Noise and dropout draw from the env's generator at every step, offsets and latency at
reset, so a seeded env sees the same errors. The terms are neither reset nor step hooks
of the Sim: the env applies them where it builds observations.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robots.errors import UserError


@dataclass(frozen=True)
class ScanNoise:
    """Uniform noise in +-noise_m [m] on every scanned height, every step."""

    noise_m: float = 0.0

    def __post_init__(self) -> None:
        if not self.noise_m >= 0:
            raise UserError(f"ScanNoise: noise_m={self.noise_m:g} must be >= 0")

    def scaled(self, scale) -> ScanNoise:
        return dataclasses.replace(self, noise_m=self.noise_m * scale.length)

    def describe(self, model, base_body: str) -> dict[str, Any]:
        return {"summary": f"scan heights + uniform +-{100 * self.noise_m:.3g} cm per point and step"}


@dataclass(frozen=True)
class MapOffset:
    """Per-episode map registration error: shift in +-xy_m, +-z_m [m], rotation in +-yaw_rad."""

    xy_m: float = 0.0
    z_m: float = 0.0
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if min(self.xy_m, self.z_m, self.yaw_rad) < 0:
            raise UserError(f"MapOffset: xy_m, z_m and yaw_rad must be >= 0, not {self.xy_m:g}, {self.z_m:g}, "
                            f"{self.yaw_rad:g}")

    def scaled(self, scale) -> MapOffset:
        return dataclasses.replace(self, xy_m=self.xy_m * scale.length, z_m=self.z_m * scale.length)

    def describe(self, model, base_body: str) -> dict[str, Any]:
        return {"summary": f"map shifted +-{100 * self.xy_m:.3g} cm in x, y, +-{100 * self.z_m:.3g} cm in z, "
                           f"turned +-{self.yaw_rad:g} rad, per episode"}

    def draw(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """(count, 4) errors (dx, dy, dz, dyaw), each uniform in its +- bound."""
        bound = np.array([self.xy_m, self.xy_m, self.z_m, self.yaw_rad])
        return rng.uniform(-1.0, 1.0, size=(count, 4)) * bound


@dataclass(frozen=True)
class ScanLatency:
    """The scan of `steps` control steps ago: an integer per episode in [low, high] (or exactly steps)."""

    steps: Any = 0

    def __post_init__(self) -> None:
        low, high = self.bounds
        if low < 0 or high < low:
            raise UserError(f"ScanLatency: steps={self.steps} must be an integer >= 0 or [low, high] with "
                            f"0 <= low <= high")

    @property
    def bounds(self) -> tuple[int, int]:
        steps = list(self.steps) if isinstance(self.steps, (list, tuple)) else [self.steps, self.steps]
        if len(steps) != 2 or any(int(s) != s for s in steps):
            raise UserError(f"ScanLatency: steps={self.steps} must be an integer or [low, high] of integers")
        return int(steps[0]), int(steps[1])

    def describe(self, model, base_body: str) -> dict[str, Any]:
        low, high = self.bounds
        return {"summary": f"the scan of {low}-{high} control steps ago, per episode"}

    def draw(self, rng: np.random.Generator, count: int) -> np.ndarray:
        low, high = self.bounds
        return rng.integers(low, high + 1, size=count)


@dataclass(frozen=True)
class ScanDropout:
    """Each point returns nothing (reads 0) with probability `rate`, every step."""

    rate: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.rate < 1.0:
            raise UserError(f"ScanDropout: rate={self.rate:g} must be in [0, 1)")

    def describe(self, model, base_body: str) -> dict[str, Any]:
        return {"summary": f"{100 * self.rate:.3g} % of the points read 0 (no return), per step"}


@dataclass
class Perception:
    """The perception terms of a DR, with their per-environment state (see the module docstring)."""

    noise: ScanNoise | None = None
    offset: MapOffset | None = None
    latency: ScanLatency | None = None
    dropout: ScanDropout | None = None
    _state: dict[str, Any] = field(default_factory=dict, repr=False)

    @staticmethod
    def of(dr) -> Perception:
        terms = [] if dr is None else list(dr.terms.values())

        def first(kind):
            return next((t for t in terms if isinstance(t, kind)), None)

        return Perception(first(ScanNoise), first(MapOffset), first(ScanLatency), first(ScanDropout))

    @property
    def active(self) -> bool:
        return any(t is not None for t in (self.noise, self.offset, self.latency, self.dropout))

    @property
    def map_error(self) -> np.ndarray | None:
        """(num_envs, 4) map errors in force (`MapOffset`), or None."""
        return self._state.get("map_error")

    def set_map_error(self, ids: np.ndarray, error: np.ndarray, num_envs: int) -> None:
        """Fix the map error of environments ids (a target's map, `s2r eval`): (len(ids), 4) or (4,)."""
        current = self._state.get("map_error")
        if current is None or len(current) != num_envs:
            current = self._state["map_error"] = np.zeros((num_envs, 4))
        current[ids] = error

    def reset(self, ids: np.ndarray, rng: np.random.Generator, num_envs: int) -> None:
        """New per-episode draws for ids: map offsets and latencies; the latency buffer refills."""
        ids = np.asarray(ids, dtype=np.int64)
        if self.offset is not None:
            self.set_map_error(ids, self.offset.draw(rng, len(ids)), num_envs)
        if self.latency is not None:
            lag = self._state.get("lag")
            if lag is None or len(lag) != num_envs:
                lag = self._state["lag"] = np.zeros(num_envs, dtype=np.int64)
            lag[ids] = self.latency.draw(rng, len(ids))
            if "buffer" in self._state:
                self._state.setdefault("refill", set()).update(ids.tolist())

    def height_noise(self, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray | float:
        """Noise [m] to add to the scanned heights this step (0.0 without `ScanNoise`)."""
        if self.noise is None or self.noise.noise_m == 0:
            return 0.0
        return rng.uniform(-self.noise.noise_m, self.noise.noise_m, size=shape)

    def perceive(self, values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(n, P) normalized scan values -> what the policy sees: points dropped, then delayed."""
        out = values
        if self.dropout is not None and self.dropout.rate > 0:
            out = np.where(rng.random(values.shape) < self.dropout.rate, 0.0, values)
        if self.latency is None:
            return out
        lag = self._state["lag"]
        depth = self.latency.bounds[1] + 1
        buffer = self._state.get("buffer")
        if buffer is None or buffer.shape[0] != len(out) or buffer.shape[2] != out.shape[1]:
            buffer = self._state["buffer"] = np.repeat(out[:, None], depth, axis=1)
            self._state["head"] = 0
            self._state.pop("refill", None)
        head = self._state["head"] = (self._state["head"] + 1) % depth
        buffer[:, head] = out
        refill = self._state.pop("refill", None)
        if refill:  # a new episode starts from its first scan
            ids = np.fromiter(refill, dtype=np.int64)
            buffer[ids] = out[ids, None]
        return buffer[np.arange(len(out)), (head - lag) % depth]
