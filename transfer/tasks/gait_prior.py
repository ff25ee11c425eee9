"""A trot as the policy's prior: the policy learns residuals on a trajectory generator.

    prior = TrotPrior.build(graph, model)           # LegError (one line) for legs the trot cannot drive
    ctrl = prior.ctrl(time_s, qpos, command) + action_scale * action
    obs_extra = prior.phase_obs(time_s)             # sin, cos of the gait phase

As in Lee et al. (2020, blind ANYmal over rough terrain) and PMTG (Iscen et al. 2018): a
periodic foot-trajectory generator (the trot of `transfer.controllers.trot`, with its
stride scaled by the commanded speed and its heading feedback off, since the command
sets the yaw rate) proposes set-points, and the policy adds joint offsets. The policy
sees the gait phase. The generator makes learning fast on two cores; the policy does
the balancing, speed tracking and terrain adaptation. `prior: none` trains from scratch;
`prior: terrain_crawl` is the crawl on the map (`transfer.controllers.terrain_crawl`), `prior: crawl`
the same crawl on level ground (blind: the control of a perceptive policy on the crawl);
`prior: terrain_trot` is the trot on the map (`transfer.controllers.terrain_trot`: feet
that follow the terrain, land on level ground and swing over what lies ahead), for a
perceptive policy: it reads the map the policy's scan reads, displaced by the same map
error.

With gait actions (`WalkTask.gait_actions`, for obstacles the 2.5 cm lift cannot clear)
the policy also sets, every step, the swing height and the stride (`gait(a)`: two
actions in [-1, 1] after clipping, mapped linearly from the prior's own size at 0 to
`MAX_LIFT` of the leg's reach above the stance foot and 0-2 strides), as PMTG's policy
modulates its generator. Below 0 the lift falls to `min_lift` of the prior's (0: a shuffle;
1: the prior's lift is the lowest, so that a policy cannot learn to drag its feet, as the
perceptive and blind LittleDog policies did with 0: 0-0.7 cm swings, docs/results.md), and
the stride to `min_stride` of the prior's (0: none; 1: never shorter than the prior's, whose
stride crosses a gap the policy's shortened steps fall into). `speed_scale`
(`task.prior_speed_scale`) makes the prior stride for the commanded speed times it.
With `hold=True` (`task.gait_hold`) the gait actions are read once per half-cycle, when a
diagonal pair lifts off, and held through that swing (`GaitHold`): an exploring policy's
per-step noise then makes one coherent swing height and stride per step of the gait rather
than a foot target that jitters within each swing, and the stride moves from the one before
without a jump (`TrotController.foot_targets`); on the crawl the swing height is read at
each quarter's start (its body shift, then one leg's swing) and held through it, the stride
read every step. Measured on LittleDog's preset, the held
lift still falls to a shuffle on the terrain trot (docs/results.md). `action_scale`
(`task.gait_action_scale`) sets how far one unit of the policy's output moves them: at 1 the
policy's exploration noise (its std of 0.3-0.5 per action) throws the swing height by up to
±2 cm each step, five times what the same noise moves a foot through the joint offsets
(0.1 rad per unit); at 1/`action_clip` the whole clipped output spans the gait range, as it
spans ±0.3 rad for the joints. Measured on the preset, the swing still falls to a shuffle at
1/3 (docs/results.md): the low swing is not an escape from the noise.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from transfer.controllers.terrain_trot import TerrainTrotController
from transfer.controllers.trot import WALK_FRACTION, TrotController, TrotGait

MAX_LIFT = 0.65
"""The highest swing the gait actions ask for, as a fraction of the stance foot's depth below the hip:
within the knee's range (LittleDog: 8.0 cm of its 12.4 cm stance depth, the knee at -2.55 of its
-2.6 rad limit; 0.7 would pass it)."""


class GaitHold:
    """The swing height and stride of each environment, read at the start of each half-cycle of
    the trot (when a diagonal pair lifts off) and held until the next; the stride before kept.

        hold = GaitHold(period_s)
        lift, stride, stride_before = hold(time_s, lift, stride)   # (n,) each, every control step
        hold = GaitHold(period_s, slots=4, stride=False)           # the crawl: the swing per quarter

    `slots` per cycle (2: the trot's half-cycles; 4: the crawl's quarters, each its body shift and
    then one leg's swing); with `stride=False` only the swing height is held, and the stride given
    every step passes through (stride_before: None), as the crawl's stance feet blend no held
    stride. An environment whose time runs back (a new episode) starts over: its stride before is
    its first.
    """

    def __init__(self, period_s: float, slots: int = 2, stride: bool = True):
        if slots < 1:
            raise ValueError(f"slots={slots}: a gait cycle holds at least one slot")
        self.slot_s = period_s / slots  # one slot [s]
        self.holds_stride = bool(stride)
        self.index = np.zeros(0, dtype=np.int64)  # (n,) the slot each holds, -1: none yet
        self.lift = np.zeros(0)
        self.stride = np.zeros(0)
        self.stride_before = np.zeros(0)

    def __call__(self, time_s: np.ndarray, lift: np.ndarray, stride: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        n = len(lift)
        if len(self.index) != n:
            self.index = np.full(n, -1, dtype=np.int64)
            self.lift, self.stride, self.stride_before = np.ones(n), np.ones(n), np.ones(n)
        # 1e-9: a control step that lands on a boundary reads as the new half-cycle
        k = np.floor(np.broadcast_to(np.asarray(time_s, float), (n,)) / self.slot_s + 1e-9).astype(np.int64)
        new = k != self.index
        if new.any():
            restart = new & ((self.index < 0) | (k < self.index))
            self.stride_before = np.where(new, np.where(restart, stride, self.stride), self.stride_before)
            self.stride = np.where(new, stride, self.stride)
            self.lift = np.where(new, lift, self.lift)
            self.index = k
        if not self.holds_stride:
            return self.lift.copy(), np.asarray(stride, float).copy(), None
        return self.lift.copy(), self.stride.copy(), self.stride_before.copy()


@dataclass(frozen=True)
class TrotPrior:
    trot: TrotController
    nominal_speed_m_s: float  # the speed the unscaled stride gives (measured: the trot 0.65 of no-slip, the crawl 0.98)
    min_lift: float = 0.0  # the lift factor at gait action -1 (1: never below the prior's swing)
    min_stride: float = 0.0  # the stride factor at gait action -1 (1: never shorter than the prior's)
    speed_scale: float = 1.0  # the prior strides for the commanded speed times this (1: the command's)
    hold: GaitHold | None = None  # the gait actions held per half-cycle (the crawl's swing per quarter: `GaitHold`), or read every step
    action_scale: float = 1.0  # gait units per unit of the policy's output, before the clip to [-1, 1]

    @staticmethod
    def build(graph, model, gait: TrotGait | None = None, min_lift: float = 0.0, terrain: bool = False,
              hold: bool = False, action_scale: float = 1.0, crawl: bool = False, blind: bool = False,
              planned_landing: bool = False, hole_check: bool = False, min_stride: float = 0.0,
              speed_scale: float = 1.0) -> TrotPrior:
        """The trot of graph's legs (sizes scaled to them); LegError if it has none the trot can drive.
        terrain: the trot on the map (`TerrainTrotController`), which needs `attach(sim)`; crawl: the
        crawl on the map instead (`TerrainCrawlController`, four legs); blind: the crawl on level ground
        instead of the map (`TerrainCrawlController(blind=True)`); hold: the gait actions are held
        per half-cycle (`GaitHold`; the crawl's swing height per quarter, its stride read every step); action_scale: the policy's gait outputs are multiplied by it
        before the clip to [-1, 1]; planned_landing, hole_check: the footholds of the prior on the map
        (`TerrainTrotController`); min_stride: the stride factor at gait action -1; speed_scale: the
        prior strides for the commanded speed times it."""
        fraction = WALK_FRACTION
        gait = dataclasses.replace(gait or TrotGait(), heading_gain=0.0, ramp_s=0.0)
        if crawl:
            from transfer.controllers.terrain_crawl import CRAWL_WALK_FRACTION, TerrainCrawlController

            fraction = CRAWL_WALK_FRACTION
            trot: TrotController = TerrainCrawlController(graph, model, gait, blind=blind, hole_check=hole_check,
                                                          planned_landing=planned_landing)
        elif terrain:
            trot = TerrainTrotController(graph, model, gait, hole_check=hole_check, planned_landing=planned_landing)
        else:
            trot = TrotController(graph, model, gait)
        g = trot.gait
        assert g.step_length_m is not None and g.period_s is not None
        held = (GaitHold(g.period_s, slots=4, stride=False) if crawl else GaitHold(g.period_s)) if hold else None
        return TrotPrior(trot, fraction * g.step_length_m / (g.duty * g.period_s), min_lift=min_lift,
                         min_stride=min_stride, speed_scale=speed_scale, hold=held, action_scale=action_scale)

    def ctrl(self, time_s: np.ndarray, qpos: np.ndarray, command: np.ndarray,
             gait: np.ndarray | None = None, qvel: np.ndarray | None = None) -> np.ndarray:
        """Set-points of the trot at the commanded speed; gait (n, 2) actions modulate lift and stride
        (held per half-cycle, the crawl's swing per quarter, with `hold`); qvel (n, nv): the terrain trot's footholds lead the body's
        travel (the trot's feedback is off)."""
        scale = np.clip(self.speed_scale * command[:, 0] / self.nominal_speed_m_s, 0.0, 2.0)
        lift, before = None, None
        if gait is not None:
            lift, stride = self.gait(gait)
            scale = np.clip(scale * stride, 0.0, 2.0)
            if self.hold is not None:
                lift, scale, before = self.hold(time_s, lift, scale)
        if qvel is None:
            qvel = np.zeros((len(qpos), self.trot._vel_adr + 6))
        return self.trot(time_s, qpos, qvel, stride_scale=scale, lift_scale=lift, stride_from_scale=before)

    @property
    def stance_rise_m(self) -> float:
        """How much higher than robot.yaml's pose the trunk stands on this prior (`TrotGait.stance_scale`) [m]."""
        return self.trot.stance_rise_m

    @property
    def reads_map(self) -> bool:
        """Whether the trot reads the terrain (`task.gait_prior=terrain_trot`, `terrain_crawl`): it needs `attach`."""
        return isinstance(self.trot, TerrainTrotController) and not self.trot.blind

    def attach(self, sim) -> None:
        """The Sim whose boards the terrain trot reads (its map error: `set_map_error`)."""
        if isinstance(self.trot, TerrainTrotController):
            self.trot.attach(sim)

    def set_map_error(self, map_error: np.ndarray | None) -> None:
        """The map's registration error the terrain trot reads through from now on (n, 4), or None."""
        if isinstance(self.trot, TerrainTrotController):
            self.trot.map_error = map_error

    def reset(self, ids: np.ndarray) -> None:
        """Environments ids start an episode (the terrain trot's footholds, the held gait)."""
        if isinstance(self.trot, TerrainTrotController):
            self.trot.reset(ids)
        if self.hold is not None and len(self.hold.index):
            self.hold.index[ids] = -1

    def gait(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lift factor, stride factor), (n,) each, of gait actions (n, 2) times `action_scale`,
        clipped to [-1, 1].

        0 keeps the prior's gait; +1 lifts the swing foot to `MAX_LIFT` of the room between
        the stance foot and the hip (LittleDog: 2.5 -> 8.0 cm) and doubles the stride, -1
        lifts `min_lift` of the prior's swing (0: a shuffle) with `min_stride` of its stride (0: none).
        """
        a = np.clip(self.action_scale * np.asarray(actions), -1.0, 1.0)
        top = self.max_lift_factor
        lift = np.where(a[:, 0] >= 0, 1.0 + a[:, 0] * (top - 1.0), 1.0 + a[:, 0] * (1.0 - self.min_lift))
        stride = np.where(a[:, 1] >= 0, 1.0 + a[:, 1], 1.0 + a[:, 1] * (1.0 - self.min_stride))
        return lift, stride

    def asked(self, actions: np.ndarray) -> np.ndarray:
        """(n, 2) what gait actions (n, 2) ask for: the swing height [m] and the stride factor (0-2, 1: the prior's)."""
        lift, stride = self.gait(actions)
        assert self.trot.gait.step_height_m is not None
        return np.stack([lift * self.trot.gait.step_height_m, stride], axis=1)

    @property
    def max_lift_factor(self) -> float:
        """The largest swing height over the prior's, `MAX_LIFT` of the stance foot's depth below the hip."""
        g = self.trot.gait
        assert g.step_height_m is not None
        depth = float(-self.trot._foot0[:, 2].min())
        return max(1.0, MAX_LIFT * depth / g.step_height_m)

    def phase_obs(self, time_s: np.ndarray) -> np.ndarray:
        phase = 2 * np.pi * np.asarray(time_s) / self.trot.period_s
        return np.stack([np.sin(phase), np.cos(phase)], axis=1)
