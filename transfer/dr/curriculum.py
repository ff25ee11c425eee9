"""Curriculum: widen the DR ranges from a fraction of their width to their full width.

    cur = Curriculum(start=0.2, end=1.0, steps=100)          # 20 % -> 100 % in 100 updates
    state = CurriculumState(cur)
    for it in range(iterations):
        sim.reset_hooks = state.apply(dr).reset_hooks()       # this iteration's ranges
        ...
        state.update(success=mean_success)                    # schedule: counts calls

`widen(term, factor)` returns a new frozen term: a term with `low`/`high` (ParamTerm,
InertiaTerm) gets the range centre ± factor · half-width, in log space for loguniform
(around the geometric centre, so the bounds stay positive); a TerrainTerm's
difficulty range becomes [lo, lo + factor · (hi - lo)]; a GravityTilt's max_deg is
scaled. Other terms (pushes, observation noise) come back unchanged, the same object.
widen(term, 1) is the term itself. factor is `start + (end - start) · level / steps`:
in mode "schedule" `update` raises the level by one per call (or sets it to the
iteration given); in mode "success" only when the success reported is at least
`success_threshold`. The ranges therefore only widen (start <= end). `terms` limits the
curriculum to some entries (e.g. `[terrain]`: full Param ranges from the start, board
difficulty raised on success); the others keep their configured ranges. Terrain is drawn
when the Sim is built, so a terrain step needs a new Sim (`DR.terrain().sample_boards`).

`s2r train` (`policies.training.train`) applies a DR's curriculum: it trains at level 0,
and after every `eval_every` iterations calls `update` with that chunk's no-fall rate
(1 − falls per episode length of simulated time), and, if the factor changed, restarts
the environments under the widened DR (`LocomotionEnv.set_dr`, new boards if the terrain
changed).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from robots.errors import UserError, did_you_mean

if TYPE_CHECKING:
    from transfer.dr.build import DR

CURRICULUM_MODES = ("schedule", "success")


@dataclass(frozen=True)
class Curriculum:
    """How the DR ranges widen: factor from start to end over `steps` levels."""

    start: float = 0.2
    """Width factor at level 0."""
    end: float = 1.0
    """Width factor from level `steps` on (1: the configured ranges)."""
    steps: int = 100
    """Levels from start to end."""
    mode: str = "schedule"
    """schedule: one level per update; success: one level per update with success >= threshold."""
    success_threshold: float = 0.8
    """Success (e.g. fraction of episodes without a fall) that earns a level."""
    terms: Sequence[str] | None = None
    """DR entries the curriculum widens (None: every entry)."""

    def __post_init__(self) -> None:
        if self.mode not in CURRICULUM_MODES:
            raise UserError(
                f"Curriculum: unknown mode {self.mode!r}{did_you_mean(self.mode, CURRICULUM_MODES)}; "
                f"valid: {', '.join(CURRICULUM_MODES)}"
            )
        if not 0 <= self.start <= self.end:
            raise UserError(f"Curriculum: need 0 <= start <= end, got start={self.start:g}, end={self.end:g}")
        if self.steps < 1:
            raise UserError(f"Curriculum: steps={self.steps} must be >= 1")

    def factor(self, level: int) -> float:
        """Width factor at a level (levels past `steps` stay at `end`)."""
        return self.start + (self.end - self.start) * min(max(level, 0), self.steps) / self.steps


class CurriculumState:
    """The training loop's curriculum position: a level, raised by `update`."""

    def __init__(self, curriculum: Curriculum, level: int = 0):
        self.curriculum = curriculum
        self.level = int(level)

    @property
    def factor(self) -> float:
        return self.curriculum.factor(self.level)

    def update(self, success: float | None = None, iteration: int | None = None) -> float:
        """Advance per the curriculum's mode; returns the new factor.

        Args:
            success: this iteration's success; required in mode "success".
            iteration: in mode "schedule", set the level to it instead of counting calls.
        """
        cur = self.curriculum
        if cur.mode == "schedule":
            self.level = self.level + 1 if iteration is None else int(iteration)
        elif success is None:
            raise ValueError("CurriculumState.update: mode 'success' needs success=")
        elif success >= cur.success_threshold:
            self.level += 1
        return self.factor

    def apply(self, dr: DR) -> DR:
        """dr with every range (of the curriculum's terms) widened by the current factor."""
        unknown = sorted(set(self.curriculum.terms or ()) - set(dr.terms))
        if unknown:
            raise UserError(f"Curriculum: terms {unknown} are not entries of the dr config; entries: "
                            f"{', '.join(dr.terms)}")
        return dr.widened(self.factor, self.curriculum.terms)


def widen(term: Any, factor: float) -> Any:
    """A new term whose range is `factor` times as wide around its centre (see module doc).

    A term with its own notion of width says how it widens (`term.widened(factor)`:
    boards, gravity tilt); a term with `low`/`high`/`distribution` widens around its
    centre (log-centre for log-uniform); any other term stays as it is.
    """
    if factor < 0:
        raise UserError(f"widen: factor={factor:g} must be >= 0")
    if factor == 1:
        return term
    if hasattr(term, "widened"):
        return term.widened(factor)
    if not all(hasattr(term, f) for f in ("low", "high", "distribution")):
        return term
    low, high = np.asarray(term.low, float), np.asarray(term.high, float)
    if term.distribution == "loguniform":
        c, h = (np.log(low) + np.log(high)) / 2, (np.log(high) - np.log(low)) / 2
        new_low, new_high = np.exp(c - factor * h), np.exp(c + factor * h)
    else:
        c, h = (low + high) / 2, (high - low) / 2
        new_low, new_high = c - factor * h, c + factor * h
    return dataclasses.replace(term, low=_like(term.low, new_low), high=_like(term.high, new_high))


def _like(original: Any, values: np.ndarray) -> float | list[float]:
    """values as original was given: a float, or a list."""
    if np.ndim(original) == 0:
        return float(values)
    return [float(v) for v in np.ravel(values)]
