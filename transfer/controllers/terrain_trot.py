"""The trot on a known map: feet follow the terrain, land on level ground and swing over what lies ahead.

    trot = TerrainTrotController(graph, model, TrotGait())   # controller=terrain_trot
    ep = run_episode(sim, trot, 30.0)                         # attach(sim) hands it the boards

What LittleDog's teams had and the blind trot lacks: the board's heights (a scanned board
registered by motion capture). The hip-frame trot of `transfer.controllers.trot` is kept
and three things are added, each read from the map (`transfer.height_scan.map_ground`: the
triangles MuJoCo collides with, displaced by `map_error` if one is set):
- terrain following: each foot target is raised by the ground under the foot (the highest
  its sphere spans) relative to the mean under all feet, so the legs conform to the
  terrain and the body follows the mean ground;
- footholds: at lift-off a foot picks the landing spot nearest the trot's whose ground is
  level under it (no edge within its radius and 1 cm), shifted by up to 0.3 leg lengths
  (`FOOTHOLD_SHIFTS`), and holds it through the next stance; a foot that lands on an
  edge slides off it, one that lands at a step's face stubs;
- swing clearance: a swing foot rises, on top of the trot's lift, over the highest ground
  between it and where it lands, plus `clearance_m` wherever that ground is higher than
  the ground under it.
Two options sharpen the footholds (`planned_landing`, `hole_check`; off by default, on in
`task.prior_planned_landing` / `task.prior_hole_check` and the controller's config keys):
the landing is read off the gait's own plan rather than the base's speed at lift-off (the
crawl's body moves in bursts: the speed rule lands its feet 2.4 cm short on average), and a
gap's level floor is no foothold while a rim is within reach. `footholds` holds where each
foot's last swing was planned to land.

Uses: a scripted baseline with the map (`s2r eval controller=terrain_trot`, whose config
turns the trot's roll/pitch levelling off: fed back on the trunk's attitude, it throws the
trot at edges and under an actuator delay; docs/results.md), the check of
what a scripted motion can cross on a board class, and the prior of a perceptive policy
(`task.gait_prior=terrain_trot`, reading the map the policy's scan reads). Myopic: no
body shift, no footstep sequence planning, no recovery.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robots.errors import UserError
from robots.graph import NOMINAL_KEY, BodyGraph
from robots.legs import leg_fk
from transfer.controllers.trot import REFERENCE_LEG_M, TrotController, TrotGait
from transfer.height_scan import map_ground
from transfer.spatial import yaw

PATH_SAMPLES = 6
"""Points of the ground sampled along each swing foot's remaining path."""
FOOTHOLD_SHIFTS = (0.0, 0.05, 0.1, -0.05, 0.15, 0.2, -0.1, 0.25, 0.3)
"""Landing shifts a foot tries, in leg lengths (LittleDog: 0.75 cm steps), in order of preference."""
FOOTHOLD_MARGIN_M = 0.01
"""Level ground a foothold needs beyond the foot's radius, each side [m]."""
FOOTHOLD_LEVEL_M = 0.006
"""The most the ground may vary under a foothold [m]."""
HOLE_DEPTH_M = 0.02
"""How much lower than the ground on both sides a foothold must lie to be in a hole (`hole_check`) [m]."""
HOLE_SPAN_LEGS = 1.5
"""How far past a foothold, in leg lengths, a hole's far rim is looked for (`hole_check`)."""
HOLE_SAMPLES = 8
"""Points of the ground sampled between a foothold and `HOLE_SPAN_LEGS` past it."""
FAR_SHIFTS = (-0.15, 0.35, -0.2, 0.4, -0.25, -0.3)
"""More landing shifts a foot tries with `hole_check`, after `FOOTHOLD_SHIFTS` [leg lengths]."""
SHIN_SAMPLES = 4
"""Points of the ground checked under a shin (`TerrainTrotController.shin_check`)."""
SHIN_MARGIN_M = 0.01
"""Clearance a foothold leaves between the ground and the shin's axis, beyond the shin's radius [m]."""


def _shin_lines(graph: BodyGraph, model, feet: tuple[str, ...]) -> np.ndarray:
    """(legs, 3): each knee's fore-aft and height offsets from its foot's centre in the nominal pose [m],
    and the shin's radius: where the shin runs over the ground beside a planted foot."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(NOMINAL_KEY).id)
    mujoco.mj_kinematics(model, data)
    out = []
    for foot in feet:
        g = model.geom(foot).id
        body = int(model.geom_bodyid[g])
        radius = max((float(model.geom_size[k][0]) for k in range(model.ngeom)
                      if model.geom_bodyid[k] == body and k != g), default=0.0)
        knee = data.xpos[body] - data.geom_xpos[g]
        out.append((knee[0], knee[2], radius))
    return np.array(out)


class TerrainTrotController(TrotController):
    """The trot with terrain-following feet on the map of the Sim it is attached to (module docstring).

    Args:
        clearance_m: extra swing height over ground ahead that is higher than the ground
            the foot left [m]; None: 1.5 cm · leg / 15 cm.
        max_step_m: the most a foot target is raised or lowered from the trot's [m]
            (the leg's reach); None: 0.8 of the stance height below the hip.
        shin_check: a foothold also needs the ground under the shin, from the foot to the
            knee of the nominal pose, to stay below the shin (`SHIN_MARGIN_M`): a foot that lands
            just past a barrier would rest its shin on it.
        blind: the map is flat (every height 0, no Sim needed): the same gait with the feet on
            level ground in the hip frame, what a robot without the map assumes (the blind
            control of a prior that reads the map; `task.gait_prior=crawl`).
        planned_landing: where a lifting foot lands is read off the gait's own plan (its
            hip-frame target a swing later, against the stance feet's, which carry the body
            over the ground without slipping) instead of its stride plus the base's speed at
            lift-off times the swing (the crawl's body moves in bursts between swings, so
            its speed at a lift-off is not its travel over the swing).
        hole_check: a foothold must also not lie in a hole: ground `HOLE_DEPTH_M` lower than
            both where the foot lifts off and somewhere within `HOLE_SPAN_LEGS` past it (the
            floor of a gap is level, and a foot that lands there leaves the others on the rim);
            the feet also try `FAR_SHIFTS`. A drop with no far rim (a step down) is a foothold.
    """

    def __init__(self, graph: BodyGraph, model, gait: TrotGait | None = None, speed_m_s: float | None = None,
                 clearance_m: float | None = None, max_step_m: float | None = None, shin_check: bool = False,
                 blind: bool = False, hole_check: bool = False, planned_landing: bool = False):
        super().__init__(graph, model, gait or TrotGait(), speed_m_s)
        self.shin_check = bool(shin_check)
        self.hole_check = bool(hole_check)
        self.planned_landing = bool(planned_landing)
        self.blind = bool(blind)
        self._shin = _shin_lines(graph, model, self.legs.names)
        ratio = self.legs.leg_length_m / REFERENCE_LEG_M
        self.clearance_m = 0.015 * ratio if clearance_m is None else float(clearance_m)
        stance = float(-np.mean(self._foot0[:, 2]))
        self.max_step_m = 0.8 * stance if max_step_m is None else float(max_step_m)
        self._radius = np.array([model.geom(name).size[0] for name in self.legs.names])
        self._pos_adr = self._quat_adr - 3
        self._leg_qpos = np.array([[model.jnt_qposadr[model.joint(j).id] for j in names] for names in self.legs.joints])
        self._sim = None
        self.map_error: np.ndarray | None = None
        """(n, 4) (dx, dy, dz [m], dyaw [rad]) of the map against the terrain (`map_ground`), or None: exact."""
        self.footholds: np.ndarray | None = None
        """(n, legs, 2) world x, y [m] where each foot's last swing was planned to land (NaN: none yet)."""
        self._shift: np.ndarray | None = None  # (n, legs) fore shift of each foot's path [m]
        self._shift_from: np.ndarray | None = None
        self._was_swing: np.ndarray | None = None

    def attach(self, sim) -> None:
        """The Sim whose boards are the map; a new episode."""
        self._sim = sim
        self._shift = self._shift_from = self._was_swing = self.footholds = None

    def reset(self, ids: np.ndarray) -> None:
        """Environments ids start a new episode: their feet forget their footholds."""
        if self._shift is not None and self._shift_from is not None:
            self._shift[ids] = 0.0
            self._shift_from[ids] = 0.0
        if self.footholds is not None:
            self.footholds[ids] = np.nan

    def _ground(self, x: np.ndarray, y: np.ndarray, ids: np.ndarray | None = None) -> np.ndarray:
        """Map heights [m] at world points (rows: environments, or those of ids), (rows, ...) in and out."""
        shape = x.shape
        if self.blind:
            return np.zeros(shape)
        rows = len(x)
        h = map_ground(self._sim, x.reshape(rows, -1), y.reshape(rows, -1), self.map_error, ids)
        return h.reshape(shape)

    def plan(self, time_s, qpos, qvel, stride_scale=None, lift_scale=None, stride_from_scale=None) -> np.ndarray:
        targets = super().plan(time_s, qpos, qvel, stride_scale, lift_scale, stride_from_scale)
        if self._sim is None and not self.blind:
            raise UserError("controller=terrain_trot needs the map: run it through transfer.episodes.run_episode "
                            "(s2r eval, s2r rollout), or attach(sim) first")
        targets = targets.copy()
        span = self._swing_span(stride_scale, stride_from_scale)
        reach = None
        if self.planned_landing:
            def reach(rows):
                return self._planned_reach(time_s, qpos, targets, rows, stride_scale, lift_scale, stride_from_scale)
        shift = self.foothold_shift(time_s, qpos, qvel, targets, span, reach)
        targets[..., 0] += shift
        assert self._shift is not None
        targets[..., 2] += self.terrain_offsets(time_s, qpos, targets, self._shift - shift, span)
        return targets

    def _swing_span(self, stride_scale, stride_from_scale) -> np.ndarray | float:
        """How far a swing carries a foot along its path [m], (n, 1) or a float: the stride of the
        trot, or, with a stride held per half-cycle (stride_from_scale), the mean of the stride it
        leaves and the one it lands on. A stride that changes every step has no landing known at
        lift-off: the unscaled stride stands for it."""
        g = self.gait
        assert g.step_length_m is not None
        if stride_from_scale is None or stride_scale is None:
            return g.step_length_m
        return 0.5 * g.step_length_m * (np.asarray(stride_scale) + np.asarray(stride_from_scale))[:, None]

    def _planned_reach(self, time_s, qpos, targets, rows, stride_scale, lift_scale, stride_from_scale) -> np.ndarray:
        """(rows, legs) how far forward over the ground each foot of environments rows is a swing from
        now [m], from the plan: its hip-frame target then less now (targets), less the same for the
        feet in stance all that time (planted, they carry the body); a foot lifting off now lands that
        far ahead of its target."""
        g = self.gait
        assert g.period_s is not None

        def pick(a):
            return None if a is None else np.broadcast_to(np.asarray(a, dtype=float), (len(qpos),))[rows]
        now = pick(time_s)
        later = now + (1.0 - g.duty) * g.period_s * (1.0 - 1e-6)
        planned = self.foot_targets(later, qpos[rows], pick(stride_scale), pick(lift_scale), pick(stride_from_scale))
        moved = planned[..., 0] - targets[rows, :, 0]
        planted = ~(self._swing(now)[0] | self._swing(later)[0])
        travel = np.where(planted, moved, 0.0).sum(axis=1) / np.maximum(planted.sum(axis=1), 1)
        return moved - travel[:, None]

    def foothold_shift(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, targets: np.ndarray,
                       span: np.ndarray | float | None = None, reach=None) -> np.ndarray:
        """(nenv, legs) fore shifts [m] of the feet's paths: at each lift-off a foot picks the nearest
        landing spot whose ground is level under it (no edge within a radius and a margin), shifted
        by up to `FOOTHOLD_SHIFTS` leg lengths, blends to it over the swing and holds it through stance.
        span: how far the swing carries the foot (`_swing_span`; None: the trot's stride); reach:
        rows -> (rows, legs), how far ahead of its target a foot of those environments lifting off now
        lands (`_planned_reach`; None: span plus the base's speed times the swing)."""
        g = self.gait
        assert g.step_length_m is not None and g.period_s is not None
        span = g.step_length_m if span is None else span
        n, legs = targets.shape[:2]
        swing, progress = self._swing(time_s)
        if self._shift is None or self._shift.shape != (n, legs):
            self._shift = np.zeros((n, legs))
            self._shift_from = np.zeros((n, legs))
            self._was_swing = swing.copy()
        assert self._shift_from is not None and self._was_swing is not None
        lift_off = swing & ~self._was_swing
        rows = np.flatnonzero(lift_off.any(axis=1))
        if len(rows):
            q, t = qpos[rows], targets[rows]
            c, s = self._heading(q)
            v = c[:, 0] * qvel[rows, self._vel_adr] + s[:, 0] * qvel[rows, self._vel_adr + 1]
            tx, ty = self._world(q, c, s, t[..., :2])
            # where the trot would land: its stride on, plus the body's travel over the swing
            if reach is not None:
                land = reach(rows)
            else:
                ahead = span[rows] if isinstance(span, np.ndarray) else span
                land = ahead + np.maximum(v, 0.0)[:, None] * (1.0 - g.duty) * g.period_s
            order = FOOTHOLD_SHIFTS + (FAR_SHIFTS if self.hole_check else ())
            shifts = self.legs.leg_length_m * np.array(order)  # (C,) in order of preference
            r = self._radius[None, :, None, None]
            foot = np.linspace(-1.0, 1.0, 5) * (r + FOOTHOLD_MARGIN_M)  # (1, legs, 1, 5)
            along = (land[..., None, None] + shifts[None, None, :, None]) + foot  # (rows, legs, C, 5)
            h = self._ground(tx[..., None, None] + c[..., None, None] * along,
                             ty[..., None, None] + s[..., None, None] * along, rows)
            level = (h.max(axis=-1) - h.min(axis=-1)) < FOOTHOLD_LEVEL_M  # (rows, legs, C)
            if self.shin_check:
                level &= self._shin_clear(tx, ty, c, s, land[..., None] + shifts[None, None, :], h.max(axis=-1), rows)
            if self.hole_check:  # a level foothold out of a hole first, then any level one
                good = level & ~self._in_hole(tx, ty, c, s, land[..., None] + shifts[None, None, :], h.max(axis=-1), rows)
                level = np.where(good.any(axis=-1, keepdims=True), good, level)
            pick = shifts[np.where(level.any(axis=-1), level.argmax(axis=-1), 0)]
            new = lift_off[rows]
            if self.footholds is None or len(self.footholds) != n:
                self.footholds = np.full((n, legs, 2), np.nan)
            spot = land + pick  # along the heading from the targets
            self.footholds[rows] = np.where(new[..., None], np.stack([tx + c * spot, ty + s * spot], axis=-1),
                                            self.footholds[rows])
            self._shift_from[rows] = np.where(new, self._shift[rows], self._shift_from[rows])
            self._shift[rows] = np.where(new, pick, self._shift[rows])
        self._was_swing = swing
        blend = 0.5 * (1.0 - np.cos(np.pi * np.where(swing, progress, 1.0)))
        return self._shift_from + (self._shift - self._shift_from) * blend

    def _in_hole(self, tx, ty, c, s, along: np.ndarray, h: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(rows, legs, C) whether each candidate foothold (along (rows, legs, C) the heading from the
        targets tx, ty; its ground h) lies `HOLE_DEPTH_M` below both the ground where the foot is now
        and the highest ground within `HOLE_SPAN_LEGS` leg lengths past it."""
        here = self._ground(tx, ty, rows)  # (rows, legs)
        past = along[..., None] + self.legs.leg_length_m * HOLE_SPAN_LEGS * (
            np.arange(1, HOLE_SAMPLES + 1) / HOLE_SAMPLES)  # (rows, legs, C, K)
        rim = self._ground(tx[..., None, None] + c[..., None, None] * past,
                           ty[..., None, None] + s[..., None, None] * past, rows).max(axis=-1)
        return (here[..., None] - h > HOLE_DEPTH_M) & (rim - h > HOLE_DEPTH_M)

    def _shin_clear(self, tx, ty, c, s, along: np.ndarray, h: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(rows, legs, C) whether the ground under each candidate foothold's shin (along (rows, legs, C)
        the heading from the targets tx, ty; the foothold's ground h) stays below it."""
        dx, dz, radius = self._shin[:, 0], self._shin[:, 1], self._shin[:, 2]
        frac = np.linspace(1.0, SHIN_SAMPLES, SHIN_SAMPLES) / SHIN_SAMPLES  # from the foot to the knee
        reach = self._radius[:, None] + (np.abs(dx)[:, None] - self._radius[:, None]) * frac  # (legs, K)
        under = along[..., None] + np.sign(dx)[None, :, None, None] * reach[None, :, None, :]  # (rows, legs, C, K)
        ground = self._ground(tx[..., None, None] + c[..., None, None] * under,
                              ty[..., None, None] + s[..., None, None] * under, rows)
        foot_z = h + self._radius[None, :, None]  # the foot's centre over the foothold
        slope = dz / np.maximum(np.abs(dx), 1e-6)  # a knee straight over its foot: a vertical shin
        shin_z = foot_z[..., None] + slope[None, :, None, None] * reach[None, :, None, :]
        return np.all(ground < shin_z - radius[None, :, None, None] - SHIN_MARGIN_M, axis=-1)

    def _swing(self, time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(nenv, legs) whether each foot swings, and how far into its swing (0 to 1; 0 in stance)."""
        g = self.gait
        assert g.period_s is not None
        phase = np.mod(time_s[:, None] / g.period_s + self._phase, 1.0)
        swing = phase >= g.duty
        return swing, np.where(swing, (phase - g.duty) / (1.0 - g.duty), 0.0)

    def _heading(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """cos and sin (nenv, 1) of the base's yaw."""
        psi = yaw(qpos[:, self._quat_adr : self._quat_adr + 4])
        return np.cos(psi)[:, None], np.sin(psi)[:, None]

    def _world(self, qpos, c, s, local):
        """World x, y (n, legs) of hip-frame points (n, legs, 2) (base axes, yaw only)."""
        base = qpos[:, self._pos_adr : self._pos_adr + 2]
        local = self.legs.hip_pos[None, :, :2] + local
        return base[:, :1] + c * local[..., 0] - s * local[..., 1], base[:, 1:2] + s * local[..., 0] + c * local[..., 1]

    def terrain_offsets(self, time_s: np.ndarray, qpos: np.ndarray, targets: np.ndarray,
                        shift_left: np.ndarray | float = 0.0, span: np.ndarray | float | None = None) -> np.ndarray:
        """(nenv, legs) heights [m] added to the hip-frame foot targets (module docstring); shift_left
        (nenv, legs): how much further each foot's foothold lies than its target's path [m]; span:
        how far a swing carries a foot (`_swing_span`; None: the trot's stride)."""
        g = self.gait
        assert g.step_length_m is not None and g.period_s is not None
        span = g.step_length_m if span is None else span
        c, s = self._heading(qpos)
        foot = leg_fk(qpos[:, self._leg_qpos], self.legs)  # where the feet are, (n, legs, 3)
        ax, ay = self._world(qpos, c, s, foot[..., :2])
        tx, ty = self._world(qpos, c, s, targets[..., :2])
        swing, s_swing = self._swing(time_s)
        # a swing foot's path: from where it is (one radius behind) to where it lands, what is
        # left of the trot's -cos travel (at most two strides) past its target, one radius on
        left = np.where(swing, span * (1.0 + np.cos(np.pi * s_swing)) + shift_left, 0.0)
        r = self._radius
        start = (ax - tx) * c + (ay - ty) * s - r  # along the heading, from the target
        ahead = np.linspace(0.0, 1.0, PATH_SAMPLES)
        along = start[..., None] + (left + r - start)[..., None] * ahead  # (n, legs, K)
        px, py = tx[..., None] + c[..., None] * along, ty[..., None] + s[..., None] * along
        ground = self._ground(px, py)
        # under a foot: the highest ground its sphere spans, where it is
        fx = ax[..., None] + c[..., None] * r[:, None] * np.array([-1.0, 0.0, 1.0])
        fy = ay[..., None] + s[..., None] * r[:, None] * np.array([-1.0, 0.0, 1.0])
        here = self._ground(fx, fy).max(axis=-1)
        ref = here.mean(axis=1, keepdims=True)
        path = np.where(swing, np.maximum(ground.max(axis=-1), here), here)
        bump = np.where(path > here + 0.005, self.clearance_m * np.sin(np.pi * s_swing), 0.0)
        return np.clip(path - ref + bump, -self.max_step_m, self.max_step_m)
