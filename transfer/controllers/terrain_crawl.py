"""A statically stable crawl on the map: one foot in the air at a time, the body over the other three.

    crawl = TerrainCrawlController(graph, model, TrotGait(period_s=1.0, step_length_m=0.06, stance_scale=1.15))
    ep = run_episode(sim, crawl, 30.0)                 # controller=terrain_crawl; attach(sim) gives the map

The gait the LittleDog teams crossed their boards with (a quasi-static walk with the body
shifted over the support triangle before each step), on the trot on the map of
`transfer.controllers.terrain_trot` (terrain-following feet, level footholds, swings over
the ground ahead), whose footholds here also keep the shin clear of the ground behind the
foot (`shin_check`). Four legs step in the lateral sequence, hind left, fore left, hind
right, fore right, each in its own quarter of the cycle. A quarter opens with all four
feet down while the body moves (`shift_fraction` of the quarter) to its point in the
triangle of the three feet that carry it next, then the quarter's leg swings while the
body stays there. The stance feet slide backward all the time (the trot's straight stance
lines), so the body moves forward at the stride over the stance time, `step_length_m` /
(duty · period), duty = 1 − (1 − shift_fraction) / 4.

The body's point is the one nearest where it stands over its feet (no shift) that lies
`margin_m` inside the triangle of the three stance feet's targets, in the base's
horizontal axes, times `shift_gain` (`inside_triangle`): the centre of mass of a robot
whose legs weigh little (LittleDog: 0.36 of its 2.9 kg over four legs) sits at the base's
origin, and the nearest point moves the body least (a centroid would rock it 7 cm fore and
aft every quarter). The shift ramps up with the stride (`TrotGait.ramp_s`).

Limits: four legs only; no dynamic balance (the body is slow or it tips), no planning of
footstep sequences beyond the trot's footholds, no body pitch for steps taller than the
legs' reach (the terrain following clips at `max_step_m`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from robots.graph import BodyGraph
from robots.legs import LegError
from transfer.controllers.terrain_trot import TerrainTrotController
from transfer.controllers.trot import REFERENCE_LEG_M, TrotGait

CRAWL_GAIT = TrotGait(period_s=1.0, step_length_m=0.10, step_height_m=0.04, stance_scale=1.15,
                      speed_gain=0.0, placement_gain=0.0)
"""LittleDog's crawl (configs/controller/terrain_crawl.yaml; the prior of `task.gait_prior=terrain_crawl`):
a 1 s cycle, 10 cm strides (no-slip 11.8 cm/s; the B robot walks 8.5 cm/s on flat ground), 4 cm
swings over the map's clearance, the tallest stance within the legs' reach (1.16), open loop;
`crawl_gait` scales it to other legs."""


def crawl_gait(leg_length_m: float) -> TrotGait:
    """`CRAWL_GAIT` for legs of leg_length_m: lengths × leg / 15 cm, the period × its square root."""
    ratio = leg_length_m / REFERENCE_LEG_M
    g = CRAWL_GAIT
    assert g.period_s is not None and g.step_length_m is not None and g.step_height_m is not None
    return dataclasses.replace(g, period_s=g.period_s * float(np.sqrt(ratio)), step_length_m=g.step_length_m * ratio,
                               step_height_m=g.step_height_m * ratio)

CRAWL_WALK_FRACTION = 0.98
"""Forward speed of the crawl over its no-slip speed (nominal LittleDog, flat ground, `CRAWL_GAIT`: 11.6 of
11.8 cm/s; three or four stance feet carry the body, where the trot's two lag: its `WALK_FRACTION`)."""

SEQUENCE = ("hind left", "fore left", "hind right", "fore right")
"""The lateral-sequence walk: the order the legs swing in, one per quarter of the cycle."""


def inside_triangle(tri: np.ndarray, margin: float) -> np.ndarray:
    """(n, 2) the points nearest the origin that lie margin inside the triangles tri (n, 3, 2);
    a triangle too small for the margin gives its incentre."""
    a, b = tri, np.roll(tri, -1, axis=1)  # the edges a -> b, (n, 3, 2)
    edge = b - a
    normal = np.stack([-edge[..., 1], edge[..., 0]], axis=-1) / np.linalg.norm(edge, axis=-1, keepdims=True)
    c = np.roll(tri, -2, axis=1)  # the vertex facing each edge: the normal points to it
    normal = normal * np.sign(np.sum((c - a) * normal, axis=-1, keepdims=True))
    offset = np.sum(normal * a, axis=-1) + margin  # inside: normal . p >= offset, (n, 3)
    points = [np.zeros_like(tri[:, 0])]
    points += [normal[:, e] * offset[:, e, None] for e in range(3)]  # the origin projected onto each line
    for e in range(3):  # where two inset lines meet
        f = (e + 1) % 3
        det = normal[:, e, 0] * normal[:, f, 1] - normal[:, e, 1] * normal[:, f, 0]
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        x = (offset[:, e] * normal[:, f, 1] - offset[:, f] * normal[:, e, 1]) / det
        y = (normal[:, e, 0] * offset[:, f] - normal[:, f, 0] * offset[:, e]) / det
        points.append(np.stack([x, y], axis=-1))
    cands = np.stack(points, axis=1)  # (n, 7, 2)
    ok = np.all(np.einsum("nkd,ned->nke", cands, normal) >= offset[:, None, :] - 1e-9, axis=-1)
    dist = np.where(ok, np.sum(cands**2, axis=-1), np.inf)
    best = cands[np.arange(len(tri)), np.argmin(dist, axis=1)]
    sides = np.linalg.norm(edge, axis=-1)  # the incentre, where no point keeps the margin
    incentre = np.einsum("ne,ned->nd", np.roll(sides, -1, axis=1), tri) / sides.sum(axis=1, keepdims=True)
    return np.where(np.isfinite(dist.min(axis=1))[:, None], best, incentre)


def crawl_duty(shift_fraction: float) -> float:
    """The stance fraction of a leg when each quarter of the cycle shifts for shift_fraction of it."""
    return 1.0 - (1.0 - shift_fraction) / 4.0


class TerrainCrawlController(TerrainTrotController):
    """The crawl on the map of the Sim it is attached to (module docstring).

    Args:
        gait: the trot parameters the crawl keeps (period, stride, lift, stance height,
            ramp, heading); its duty is set from shift_fraction.
        shift_fraction: share of each quarter of the cycle with four feet down, while the
            body moves to the next support triangle [-], in [0, 1).
        shift_gain: how far the body moves to its point in the triangle [-] (1: onto it).
        margin_m: how far inside the triangle that point lies [m]; None: 1.5 cm · leg / 15 cm.
        clearance_m, max_step_m, blind: as `TerrainTrotController`'s (blind: the crawl on level
            ground, without the map; `controller=crawl`, `task.gait_prior=crawl`).
    """

    def __init__(self, graph: BodyGraph, model, gait: TrotGait | None = None, speed_m_s: float | None = None,
                 clearance_m: float | None = None, max_step_m: float | None = None,
                 shift_fraction: float = 0.4, shift_gain: float = 1.0, margin_m: float | None = None,
                 blind: bool = False, hole_check: bool = False, planned_landing: bool = False):
        if not 0.0 <= shift_fraction < 1.0:
            raise ValueError(f"shift_fraction={shift_fraction:g}: use one in [0, 1) (the share of each quarter "
                             f"with four feet down)")
        if shift_gain < 0:
            raise ValueError(f"shift_gain={shift_gain:g} must be >= 0 (1: onto its point in the support triangle)")
        gait = dataclasses.replace(gait or TrotGait(), duty=crawl_duty(shift_fraction))
        super().__init__(graph, model, gait, speed_m_s, clearance_m, max_step_m, shin_check=True, blind=blind,
                         hole_check=hole_check, planned_landing=planned_landing)
        if self.legs.n != 4:
            raise LegError(f"the crawl steps four legs in sequence; {graph.name} has {self.legs.n} "
                           f"({', '.join(self.legs.names)}): use controller=terrain_trot")
        self.shift_fraction = float(shift_fraction)
        self.shift_gain = float(shift_gain)
        self.margin_m = 0.015 * self.legs.leg_length_m / REFERENCE_LEG_M if margin_m is None else float(margin_m)
        """How far inside the support triangle the body's centre goes [m]."""
        self.order = self._sequence()
        """Leg indices in the order they swing (`SEQUENCE`)."""
        slot = np.empty(4, int)
        slot[self.order] = np.arange(4)
        # a leg of quarter k swings from (k + shift_fraction) / 4 of the cycle to (k + 1) / 4:
        # TrotController's phase mod(t / T + offset, 1) reaches the duty there
        self._phase = np.mod(self.gait.duty - (slot + self.shift_fraction) / 4.0, 1.0)
        self._centre = (self.legs.hip_pos[:, :2] + self._foot0[:, :2]).mean(axis=0)
        """Where the body stands over its feet in the base's horizontal axes: no shift."""
        self._support = np.array([[leg for leg in self.order if leg != self.order[q]] for q in range(4)])
        """(4, 3) the stance legs of each quarter."""

    def _sequence(self) -> np.ndarray:
        """Leg indices of hind left, fore left, hind right, fore right, from the hips' positions."""
        left = self.legs.left > 0
        if left.sum() != 2:
            raise LegError(f"the crawl needs two left and two right legs; {', '.join(self.legs.names)} has "
                           f"{int(left.sum())} left")
        out = []
        for side in (left, ~left):
            idx = np.flatnonzero(side)
            hind, fore = idx[np.argsort(self.legs.hip_pos[idx, 0])]
            out += [hind, fore]
        return np.array(out)

    def quarter(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nenv,) the quarter of the cycle (0-3, `SEQUENCE`) and how far into it (0 to 1)."""
        assert self.gait.period_s is not None
        c = np.mod(np.asarray(time_s) / self.gait.period_s, 1.0) * 4.0
        k = np.minimum(np.floor(c), 3.0)
        return k.astype(int), c - k

    def body_shift(self, time_s: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(nenv, 2) where the body goes in its horizontal axes [m]: the nearest point to where it
        stands over its feet that lies `margin_m` inside the triangle of the three stance feet of
        targets (nenv, 4, 3), the hip-frame paths before the shift (module docstring)."""
        feet = self.legs.hip_pos[None, :, :2] + targets[..., :2]  # base frame, (n, 4, 2)
        k, u = self.quarter(time_s)
        rows = np.arange(len(k))[:, None]
        now = inside_triangle(feet[rows, self._support[k]] - self._centre, self.margin_m)
        before = inside_triangle(feet[rows, self._support[(k - 1) % 4]] - self._centre, self.margin_m)
        if self.shift_fraction > 0:
            b = 0.5 * (1.0 - np.cos(np.pi * np.clip(u / self.shift_fraction, 0.0, 1.0)))
        else:
            b = np.ones_like(u)
        g = self.gait
        ramp = np.clip(np.asarray(time_s) / g.ramp_s, 0.0, 1.0) if g.ramp_s > 0 else np.ones(len(k))
        return self.shift_gain * ramp[:, None] * (before + (now - before) * b[:, None])

    def foot_targets(self, time_s, qpos, stride_scale=None, lift_scale=None, stride_from_scale=None) -> np.ndarray:
        targets = super().foot_targets(time_s, qpos, stride_scale, lift_scale, stride_from_scale)
        targets[..., :2] -= self.body_shift(time_s, targets)[:, None, :]  # feet back, body over the triangle
        return targets
