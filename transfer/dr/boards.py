"""TerrainTerm: a terrain board per environment, drawn when the Sim is built.

    term = TerrainTerm(classes=["rough", "steps", "gap"], heights_cm=(2.0, 8.0), seeds=(0, 99))
    boards = term.sample_boards(num_envs=64, rng=np.random.default_rng(0))
    sim = Sim(graph, num_envs=64, terrain=boards)   # one compiled model per distinct board

Unlike the other terms this one is not a reset hook: per-environment terrain goes
through `Sim(terrain=[...])`, which compiles one model per distinct board and runs each
environment on its board's model, so boards are drawn once, when building the Sim, and a
new draw (a terrain curriculum step) means building a new Sim. Each environment draws a
class uniformly, a difficulty (`TerrainSpec.height_cm`) uniformly in `heights_cm`,
rounded to `height_step_cm` (and kept in `heights_cm`) so that many environments share
a board (fewer models to compile), and a seed uniformly among the integers in `seeds` (inclusive). `flat` boards
get height 0. Keep train and test seeds apart: the "A"/"B" board split of
`transfer.terrain`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robots.errors import UserError, did_you_mean
from transfer.terrain import KINDS, TerrainSpec


@dataclass(frozen=True)
class TerrainTerm:
    """Board class, difficulty and seed per environment; see `sample_boards`."""

    classes: Sequence[str]
    """Board classes (transfer.terrain.KINDS) drawn uniformly."""
    heights_cm: Sequence[float]
    """(lo, hi) maximum obstacle height [cm], uniform."""
    seeds: Sequence[int]
    """(lo, hi) board seeds, integers, inclusive."""
    height_step_cm: float = 0.5
    """Heights are rounded to this step [cm] (fewer distinct boards); 0 keeps them exact."""
    size_m: Sequence[float] = (4.0, 2.0)
    """(x length, y width) of every board [m]."""
    scale: float = 1.0
    """Geometric scale of the boards' obstacles (`TerrainSpec.scale`); `scaled` sets it for a robot."""

    def __post_init__(self) -> None:
        if not len(self.classes):
            raise UserError(f"TerrainTerm: classes is empty; choose among {', '.join(KINDS)}")
        for kind in self.classes:
            if kind not in KINDS:
                raise UserError(
                    f"TerrainTerm: unknown board class {kind!r}{did_you_mean(kind, KINDS)}; "
                    f"valid: {', '.join(KINDS)}"
                )
        if len(self.heights_cm) != 2 or not 0 <= self.heights_cm[0] <= self.heights_cm[1]:
            raise UserError(f"TerrainTerm: heights_cm={list(self.heights_cm)} must be [lo, hi] with 0 <= lo <= hi")
        if len(self.seeds) != 2 or int(self.seeds[0]) > int(self.seeds[1]):
            raise UserError(f"TerrainTerm: seeds={list(self.seeds)} must be [lo, hi] integers with lo <= hi")
        if self.height_step_cm < 0:
            raise UserError(f"TerrainTerm: height_step_cm={self.height_step_cm:g} must be >= 0")

    def widened(self, factor: float) -> TerrainTerm:
        """The curriculum's widening: the height range grows from its low end, factor times as wide."""
        lo, hi = self.heights_cm
        return dataclasses.replace(self, heights_cm=(lo, lo + factor * (hi - lo)))

    def scaled(self, scale) -> TerrainTerm:
        """The boards for a robot of `transfer.scale.RobotScale` scale: heights, size and obstacles × its length."""
        k = scale.length
        if k == 1.0:
            return self
        return dataclasses.replace(self, heights_cm=tuple(k * h for h in self.heights_cm),
                                   height_step_cm=k * self.height_step_cm, size_m=tuple(k * v for v in self.size_m),
                                   scale=k * self.scale)

    def describe(self, model, base_body: str) -> dict[str, Any]:
        """What `s2r dr show` adds to the term's fields: four example boards."""
        return {"example_boards": [dataclasses.asdict(b) for b in self.sample_boards(4, np.random.default_rng(0))]}

    def sample_boards(self, num_envs: int, rng: np.random.Generator) -> list[TerrainSpec]:
        """One TerrainSpec per environment."""
        kinds = rng.integers(len(self.classes), size=num_envs)
        lo, hi = float(self.heights_cm[0]), float(self.heights_cm[1])
        heights = rng.uniform(lo, hi, num_envs)
        seeds = rng.integers(int(self.seeds[0]), int(self.seeds[1]) + 1, num_envs)
        step = self.height_step_cm
        if step > 0:
            heights = np.clip(np.round(heights / step) * step, lo, hi)
        size = (float(self.size_m[0]), float(self.size_m[1]))
        extra = {} if self.scale == 1.0 else {"resolution_m": TerrainSpec.resolution_m * self.scale, "scale": self.scale}
        out = []
        for k, h, s in zip(kinds, heights, seeds):
            kind = self.classes[k]
            h = 0.0 if kind == "flat" else max(float(h), 1e-3)
            out.append(TerrainSpec(kind, round(h, 6), int(s), size, **extra))
        return out
