"""TerrainLevels: the anchors' per-environment terrain curriculum (legged_gym, Isaac Lab).

    dr:                                          # configs/dr/perceptive.yaml
      terrain_levels: {_target_: transfer.dr.TerrainLevels, classes: [rough, steps, gap],
                       heights_cm: [1.0, 12.0], levels: 10}

    term = dr.terrain_levels()
    state = term.state(num_envs=512, rng=rng)        # LevelState: a class per env, a row each
    boards = term.boards()                           # the pool of training boards
    sim = Sim(graph, 512, terrain=[boards[i] for i in state.board_ids()])
    changed = state.update(ids, walked_m, commanded_m, rng)   # at the end of each episode
    sim.set_boards(changed, [boards[i] for i in state.board_ids(changed)])
    state.report()                                   # success per class and level, since the last report

Every board class has `levels` rows of rising difficulty, obstacle heights from
`heights_cm[0]` to `heights_cm[1]`, and `boards_per_level` boards per row, with seeds
drawn from the training ("A") seeds. Boards are `size_m` long, shorter than the
evaluation's so that the obstacles lie within an episode's reach. An environment keeps
its class (classes are dealt round-robin) and starts at a random level up to
`max_start_level`. When its episode ends it is promoted if it walked (forward, +x) more
than `promote_fraction` of its board's length (or, with `promote_fraction: null`, if it
crossed the board: every obstacle behind it), demoted if it walked less than
`demote_fraction` of the distance its commands asked for, and a promotion past the top
row sends it to a random level, as the anchors do; every episode draws a new board of
its row. `report` gives, per class and level, the episodes that ended there and the
share promoted, the success the anchors' mean level hides (a mean level plateaus
mid-range even when the terrain is solved, because solved environments restart low).

The env (`transfer.env.LocomotionEnv`) ends an episode that crosses its board (10 cm
before the far edge) as a time-out, not a fall. Terrain is per environment in the Sim
(`Sim.set_boards`), so a level change costs one model copy, not a new Sim.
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
class TerrainLevels:
    """Board classes × rows of rising difficulty, and the promotion rule; see the module doc."""

    classes: Sequence[str]
    """Board classes (transfer.terrain.KINDS); an environment keeps one."""
    heights_cm: Sequence[float] = (1.0, 12.0)
    """Obstacle height of the first and the last row [cm]; rows are evenly spaced."""
    levels: int = 10
    """Rows per class."""
    seeds: Sequence[int] = (0, 99)
    """(lo, hi) training board seeds, inclusive; held-out boards use others."""
    boards_per_level: int = 2
    """Boards (seeds) per class and row; an episode draws one."""
    size_m: Sequence[float] = (2.5, 2.0)
    """(x length, y width) of the boards [m]."""
    max_start_level: int = 2
    """Environments start at a random row in [0, max_start_level]."""
    promote_fraction: float | None = 0.5
    """Promoted when the forward distance walked exceeds this share of the board's length; None:
    when the episode crossed its board (`TerrainSpec.cross_distance_m`, where the env ends it).
    Half a board is the anchors' rule on their tiles, obstacles all along them; on these
    boards, whose obstacles lie in the second half, it promotes many episodes that stopped
    before the obstacle (on 2 m boards the highest obstacle lies behind the hind feet at the
    half-board line on 10 % of the gap boards, 30 % of the barrier boards, 45 % of the steps)."""
    demote_fraction: float = 0.5
    """Demoted when it is below this share of the distance commanded."""
    scale: float = 1.0
    """Geometric scale of the obstacles (`TerrainSpec.scale`); `scaled` sets it for a robot."""

    def __post_init__(self) -> None:
        if not len(self.classes):
            raise UserError(f"TerrainLevels: classes is empty; choose among {', '.join(KINDS)}")
        for kind in self.classes:
            if kind not in KINDS or kind == "flat":
                valid = [k for k in KINDS if k != "flat"]
                raise UserError(f"TerrainLevels: board class {kind!r} has no difficulty"
                                f"{did_you_mean(kind, valid)}; valid: {', '.join(valid)}")
        if len(self.heights_cm) != 2 or not 0 < self.heights_cm[0] <= self.heights_cm[1]:
            raise UserError(f"TerrainLevels: heights_cm={list(self.heights_cm)} must be [lo, hi] with 0 < lo <= hi")
        if len(self.seeds) != 2 or int(self.seeds[0]) > int(self.seeds[1]):
            raise UserError(f"TerrainLevels: seeds={list(self.seeds)} must be [lo, hi] integers with lo <= hi")
        if self.levels < 1 or self.boards_per_level < 1:
            raise UserError(f"TerrainLevels: levels={self.levels} and boards_per_level={self.boards_per_level} "
                            "must be >= 1")
        if not 0 <= self.max_start_level < self.levels:
            raise UserError(f"TerrainLevels: max_start_level={self.max_start_level} must be in [0, levels-1="
                            f"{self.levels - 1}]")
        if not ((self.promote_fraction is None or 0 < self.promote_fraction) and 0 <= self.demote_fraction):
            raise UserError("TerrainLevels: promote_fraction must be > 0 (or null: on crossing the board) "
                            "and demote_fraction >= 0")

    @property
    def level_heights_cm(self) -> np.ndarray:
        """(levels,) obstacle height of each row [cm]."""
        lo, hi = float(self.heights_cm[0]), float(self.heights_cm[1])
        return np.linspace(lo, hi, self.levels) if self.levels > 1 else np.array([hi])

    @property
    def promote_m(self) -> float:
        """The forward distance an episode must walk past to be promoted [m]."""
        if self.promote_fraction is None:
            return self._board(self.classes[0], float(self.level_heights_cm[0]), int(self.seeds[0])).cross_distance_m
        return self.promote_fraction * float(self.size_m[0])

    def board_index(self, cls: Any, level: Any, variant: Any) -> np.ndarray:
        """Index into `boards()` of class, row and variant (arrays)."""
        return (np.asarray(cls) * self.levels + np.asarray(level)) * self.boards_per_level + np.asarray(variant)

    def boards(self) -> list[TerrainSpec]:
        """Every training board, in `board_index` order; seeds drawn once from the config (deterministic)."""
        n = len(self.classes) * self.levels * self.boards_per_level
        lo, hi = int(self.seeds[0]), int(self.seeds[1])
        seeds = np.random.default_rng(lo * 7919 + hi).integers(lo, hi + 1, n)
        out = []
        for c, kind in enumerate(self.classes):
            for level, h in enumerate(self.level_heights_cm):
                for v in range(self.boards_per_level):
                    out.append(self._board(kind, float(h), int(seeds[int(self.board_index(c, level, v))])))
        return out

    def _board(self, kind: str, height_cm: float, seed: int) -> TerrainSpec:
        size = (float(self.size_m[0]), float(self.size_m[1]))
        extra = {} if self.scale == 1.0 else {"resolution_m": TerrainSpec.resolution_m * self.scale, "scale": self.scale}
        return TerrainSpec(kind, round(height_cm, 6), seed, size, **extra)

    def state(self, num_envs: int, rng: np.random.Generator) -> LevelState:
        """A `LevelState` of num_envs environments: what the env keeps."""
        return LevelState(self, num_envs, rng)

    def widened(self, factor: float) -> TerrainLevels:
        """The levels are the curriculum: a global `Curriculum` leaves them as they are."""
        return self

    def scaled(self, scale) -> TerrainLevels:
        """The boards for a robot of `transfer.scale.RobotScale` scale: heights, size and obstacles × its length."""
        k = scale.length
        if k == 1.0:
            return self
        return dataclasses.replace(self, heights_cm=tuple(k * h for h in self.heights_cm),
                                   size_m=tuple(k * v for v in self.size_m), scale=k * self.scale)

    def describe(self, model, base_body: str) -> dict[str, Any]:
        """What `s2r dr show` adds to the term's fields."""
        heights = ", ".join(f"{h:.3g}" for h in self.level_heights_cm)
        promote = ("on crossing the board" if self.promote_fraction is None
                   else f"past {self.promote_fraction:.0%} of the board")
        return {"summary": f"{len(self.classes)} classes x {self.levels} rows ({heights} cm), "
                           f"{self.boards_per_level} boards per row, {self.size_m[0]:g} x {self.size_m[1]:g} m; "
                           f"promote {promote}, demote under "
                           f"{self.demote_fraction:.0%} of the commanded distance"}


class LevelState:
    """Each environment's class, row and board, the promotion rule, and success per class and row."""

    def __init__(self, term: TerrainLevels, num_envs: int, rng: np.random.Generator):
        self.term = term
        self.cls = np.arange(num_envs) % len(term.classes)
        self.level = rng.integers(0, term.max_start_level + 1, num_envs)
        self.variant = rng.integers(0, term.boards_per_level, num_envs)
        self._counts = np.zeros((len(term.classes), term.levels, 2), dtype=np.int64)  # episodes, promoted

    def state_dict(self) -> dict[str, list[int]]:
        """Each environment's class, row and board variant, to restore a resumed run's curriculum."""
        return {"cls": self.cls.tolist(), "level": self.level.tolist(), "variant": self.variant.tolist()}

    def load_state_dict(self, state: dict) -> None:
        """Take the classes, rows and variants of `state_dict`; ValueError if they do not fit this curriculum."""
        t = self.term
        limits = {"cls": len(t.classes), "level": t.levels, "variant": t.boards_per_level}
        arrays = {}
        for key, top in limits.items():
            a = np.asarray(state.get(key, ()), dtype=np.int64)
            if a.shape != self.cls.shape or (a.size and (a.min() < 0 or a.max() >= top)):
                raise ValueError(f"terrain levels: {key} needs {len(self.cls)} values in [0, {top}), "
                                 f"got {a.size} in [{a.min() if a.size else '-'}, {a.max() if a.size else '-'}]")
            arrays[key] = a
        self.cls, self.level, self.variant = arrays["cls"], arrays["level"], arrays["variant"]

    def board_ids(self, ids: np.ndarray | None = None) -> np.ndarray:
        """Index into `term.boards()` of each environment's board (of ids, default all)."""
        sel = slice(None) if ids is None else np.asarray(ids)
        return self.term.board_index(self.cls[sel], self.level[sel], self.variant[sel])

    def update(self, ids: np.ndarray, walked_m: np.ndarray, commanded_m: np.ndarray,
               rng: np.random.Generator) -> np.ndarray:
        """Promote or demote the environments ids whose episodes ended; the ids whose board changed.

        walked_m: forward distance each walked this episode; commanded_m: the forward
        distance its commands asked for (∫ v_cmd dt). Every ended episode draws a new
        board of its (new) row.
        """
        ids = np.asarray(ids, dtype=np.int64)
        if not len(ids):
            return ids
        t = self.term
        before = self.board_ids(ids)
        walked_m = np.asarray(walked_m)
        # crossing is walked >= the cross distance, as the env ends the episode
        up = walked_m >= t.promote_m if t.promote_fraction is None else walked_m > t.promote_m
        down = (np.asarray(walked_m) < t.demote_fraction * np.asarray(commanded_m)) & ~up
        np.add.at(self._counts, (self.cls[ids], self.level[ids], 0), 1)
        np.add.at(self._counts, (self.cls[ids], self.level[ids], 1), up.astype(np.int64))
        level = self.level[ids] + up.astype(np.int64) - down.astype(np.int64)
        solved = level >= t.levels  # past the top row: a random row, as the anchors do
        level[solved] = rng.integers(0, t.levels, int(solved.sum()))
        self.level[ids] = np.maximum(level, 0)
        self.variant[ids] = rng.integers(0, t.boards_per_level, len(ids))
        return ids[self.board_ids(ids) != before]

    def report(self) -> dict[str, Any]:
        """Per class: {height_cm: [episodes, promoted share]} since the last report, then the window restarts.

        Also the distribution of rows now held (`envs_per_level`).
        """
        out: dict[str, Any] = {"success": {}, "envs_per_level": {}}
        heights = [f"{h:.3g}" for h in self.term.level_heights_cm]
        for c, kind in enumerate(self.term.classes):
            rows = {}
            for level, h in enumerate(heights):
                n, ok = (int(v) for v in self._counts[c, level])
                if n:
                    rows[h] = [n, ok / n]
            out["success"][kind] = rows
            held = np.bincount(self.level[self.cls == c], minlength=self.term.levels)
            out["envs_per_level"][kind] = [int(v) for v in held]
        self._counts[:] = 0
        return out

    def summary(self, report: dict[str, Any]) -> str:
        """A progress-line fragment: per class, the highest row where most episodes were promoted."""
        parts = []
        for kind, rows in report["success"].items():
            solved = [float(h) for h, (n, share) in rows.items() if share >= 0.5]
            parts.append(f"{kind} {max(solved):.3g}" if solved else f"{kind} -")
        return "cleared (cm): " + " ".join(parts)
