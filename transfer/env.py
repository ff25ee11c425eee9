"""rsl_rl's VecEnv over the batched simulator, for the walk task.

    env = LocomotionEnv(graph, WalkTask(), num_envs=512, dr=build_dr(cfg.dr), seed=0)
    obs = env.get_observations()          # TensorDict: policy, critic, (history)
    obs, rew, dones, extras = env.step(actions)   # resets finished envs itself

Observation groups (`num_envs` rows each):
- `policy`: proprioception (`transfer.tasks.walk`), what a deployed policy sees, with
  the DR's observation noise and bias if it has one.
- `critic`: privileged — the noiseless policy observation, base linear velocity in the
  base frame, the true Params of each environment read back from the batch (every Param
  the DR randomizes, as value/nominal − 1), the ground height under each foot relative
  to the base's ground, the base height, and with `task.height_scan` the noiseless scan.
  With `task.height_scan` the policy observation ends with the height scan
  (`transfer.height_scan`) as the DR's perception terms corrupt it
  (`transfer.dr.perception`: noise, map offset, dropped points, latency); the DR's
  `ObservationNoise` applies to the proprioception before it.
- `history` (if `history_len` > 0): the last `history_len` policy observations,
  oldest first, flattened; for adaptation modules. With a height scan only their
  proprioceptive part (the scan is in `policy`, once).
- `privileged` (if the DR randomizes Params): the compact privileged vector of
  `transfer.privileged`, one normalized number per DR'd kind of Param (trunk mass,
  friction, kp, ...), for a teacher's encoder (`policies.adapt_models`).

`step_hooks` run after the DR's own on every control step: `s2r train residual=PATH`
passes the gated torque of a `s2r residual fit` model (`transfer.residual.hook`), so the
policy trains in MuJoCo + Δ. `reset_hooks` run after the DR's on every reset: `s2r train
set=...` passes `transfer.sim.pinned(pset)`, so the Params it names keep the user's values
whatever the DR draws. Without hooks the simulation is unchanged.

Commands are (vx, yaw) per environment, redrawn every `task.resample_s`; with a heading
task the yaw entry is a target heading and the policy sees, and is rewarded for, the
yaw rate that steers towards it (`WalkTask.policy_command`). `set_dr(dr, terrain)`
restarts every environment under another DR (a curriculum step of `policies.training`);
`env_steps` and `episodes_fell` count what step() simulated, for the curriculum;
`episodes_ended` and `episodes_diverged` (episodes MuJoCo had to reset) for training's
divergence check.

With a DR's `TerrainLevels` (`transfer.dr.terrain_levels`) every environment walks a board
of its class and row; when its episode ends it is promoted or demoted on the forward
distance it walked against its board's length and its commands' distance, and moves to
a board of its new row (`Sim.set_boards`); an episode that crosses its board (10 cm
before the far edge) ends as a time-out. `level_report()` gives the success per class
and row since the last call.

rsl_rl's runner never calls reset(): finished environments are reset inside step().
Time-outs are in `extras["time_outs"]`, episode statistics (reward terms, tracking
error, falls, the swing height and stride the gait actions asked for) in `extras["log"]`,
the last step's reward terms in `last_terms`; with `final_obs=True` (off-policy learners: SAC) the
observations after an episode's last action, before its reset, in `extras["final_obs"]`. The hot path is numpy over all environments; the only
Python loop is over reward terms.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from robots.graph import BodyGraph
from transfer.episodes import fallen
from transfer.height_scan import HeightScan
from transfer.privileged import PrivilegedParams
from transfer.sim import Sim
from transfer.tasks.velocity_window import VelocityWindow
from transfer.tasks.walk import WalkLayout, WalkTask, proprio

log = logging.getLogger(__name__)


class LocomotionEnv(VecEnv):
    """num_envs walking environments of one robot under a DR (see module docstring)."""

    def __init__(self, graph: BodyGraph, task: WalkTask, num_envs: int, dr=None, terrain=None,
                 seed: int = 0, nthread: int | None = None, history_len: int = 0, device: str = "cpu",
                 step_hooks: tuple = (), final_obs: bool = False, reset_hooks: tuple = ()):
        self.graph, self.task, self.dr = graph, task, dr
        self.final_obs = final_obs
        self.num_envs = int(num_envs)
        self.device = device
        self.cfg = {"robot": graph.name, "task": type(task).__name__}
        self.rng = np.random.default_rng(seed + 7919)
        self._nthread = nthread
        self._extra_steps = tuple(step_hooks)
        self._extra_resets = tuple(reset_hooks)
        hooks = (*(dr.reset_hooks() if dr is not None else ()), *self._extra_resets)
        steps = dr.step_hooks() if dr is not None else ()
        steps = (*steps, *self._extra_steps)
        levels = dr.terrain_levels() if dr is not None else None
        self.levels = None if levels is None else levels.state(self.num_envs, self.rng)
        if levels is not None and self.levels is not None:
            self._pool = levels.boards()
            terrain = [self._pool[i] for i in self.levels.board_ids()]
        self.sim = Sim(graph, self.num_envs, terrain=terrain, nthread=nthread, seed=seed,
                       reset_hooks=hooks, step_hooks=steps)
        if self.levels is not None:
            self.sim.add_boards(self._pool)
            self._cross_m = self._pool[0].cross_distance_m
        self.has_terrain = terrain is not None
        self.noise = dr.observation_noise() if dr is not None else None
        self.perception = dr.perception() if dr is not None else None
        self.scan = HeightScan.of(graph, self.sim.model) if task.height_scan else None
        self.layout = WalkLayout.from_model(graph, self.sim.model)
        self.prior = task.prior(graph, self.sim.model)
        if self.prior is not None:
            self.prior.attach(self.sim)  # the terrain trot reads the boards
            if self.prior.stance_rise_m:  # the base-height reward asks for the prior's stance
                self.layout = dataclasses.replace(
                    self.layout, nominal_height=self.layout.nominal_height + self.prior.stance_rise_m)
        self.num_actions = task.num_actions(self.sim.model.nu)
        self.dt = self.sim.dt
        self._velocity_window = None  # the tracking rewards' mean velocity over prior cycles (task.tracking_cycles)
        if task.tracking_cycles > 0 and self.prior is not None:
            steps = max(1, int(round(task.tracking_cycles * self.prior.trot.period_s / self.dt)))
            self._velocity_window = VelocityWindow(self.num_envs, steps)
        self.max_episode_length = int(round(task.episode_s / self.dt))
        self.resample_steps = max(1, int(round(task.resample_s / self.dt)))
        self._ep_len = np.zeros(self.num_envs, dtype=np.int64)
        self.action = np.zeros((self.num_envs, self.num_actions))
        self.last_action = np.zeros_like(self.action)
        self.command = task.sample_commands(self.rng, self.num_envs)
        nfeet = len(self.layout.foot_geoms)
        self.air_time = np.zeros((self.num_envs, nfeet))
        self.in_contact = np.ones((self.num_envs, nfeet), bool)
        self._foot_xy: np.ndarray | None = None  # (n, feet, 2) the feet's last positions, for their speed
        self._foot_speed = np.zeros((self.num_envs, nfeet))
        self._clearance = np.zeros((self.num_envs, nfeet))
        self._start_x = np.zeros(self.num_envs)  # base x at the episode's start
        self._commanded_m = np.zeros(self.num_envs)  # ∫ commanded forward speed dt this episode
        self._priv_params = dr.marginals(self.sim.model) if dr is not None else {}
        self._priv_nominal = {k: t.param for k, t in self._priv_params.items()}
        width = sum(self.sim.param(a).nominal(self.sim.model).size for a in self._priv_nominal.values())
        self.params_obs = np.zeros((self.num_envs, width))
        self.privileged = PrivilegedParams.from_dr(dr, self.sim.model) if dr is not None else PrivilegedParams(())
        self.privileged_obs = np.zeros((self.num_envs, self.privileged.width))
        self.history_len = int(history_len)
        self._geom_xpos = self.sim.batch.bind("geom_xpos")
        self._force = self.sim.batch.bind("actuator_force")
        self._episode_sums: dict[str, np.ndarray] = {}
        self.last_terms: dict[str, np.ndarray] = {}  # the last step's reward terms, (n,) each
        self._gait_sums = np.zeros((self.num_envs, 2))  # this episode's sums of the asked swing height [m] and stride
        self.env_steps = 0  # environment steps and falls simulated by step(), for curricula
        self.episodes_fell = 0
        self.episodes_ended = 0  # never reset by curricula: for the divergence check of training
        self.episodes_diverged = 0
        self._restart()

    def set_dr(self, dr, terrain=None) -> None:
        """Run under another DR from now on (a curriculum step); every environment restarts.

        The reset and step hooks become dr's; terrain (a list of TerrainSpecs, one per
        environment) rebuilds the simulator on those boards, None keeps the boards. The
        privileged observations keep the layout of the DR the env was built with, so dr
        should randomize the same Params (a widened copy of it).
        """
        self.dr = dr
        hooks, steps = (*dr.reset_hooks(), *self._extra_resets), (*dr.step_hooks(), *self._extra_steps)
        if terrain is not None and self.levels is not None:
            raise ValueError("LocomotionEnv.set_dr: boards come from the TerrainLevels curriculum; pass terrain=None")
        if terrain is not None:
            self.sim = Sim(self.graph, self.num_envs, terrain=terrain, nthread=self._nthread,
                           seed=int(self.rng.integers(2**31)), reset_hooks=hooks, step_hooks=steps)
            self.has_terrain = True
            if self.prior is not None:
                self.prior.attach(self.sim)
            self._geom_xpos = self.sim.batch.bind("geom_xpos")
            self._force = self.sim.batch.bind("actuator_force")
        else:
            self.sim.reset_hooks, self.sim.step_hooks = tuple(hooks), tuple(steps)
        self.noise = dr.observation_noise()
        self.perception = dr.perception()
        for v in self._episode_sums.values():
            v[:] = 0.0
        self._gait_sums[:] = 0.0
        self._restart()

    def _restart(self) -> None:
        self._reset_envs(np.arange(self.num_envs))
        self._obs = self._observe()
        self.history = np.repeat(self._history_entry()[:, None], max(self.history_len, 1), axis=1)

    # --- VecEnv ---------------------------------------------------------------------
    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.as_tensor(self._ep_len)

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # the runner randomizes initial episode lengths by assigning this buffer
        self._ep_len[:] = np.asarray(value.cpu() if isinstance(value, torch.Tensor) else value)

    def get_observations(self) -> TensorDict:
        return self._tensordict(self._obs)

    def step(self, actions: torch.Tensor):
        a = np.clip(actions.detach().cpu().numpy().astype(np.float64), -self.task.action_clip, self.task.action_clip)
        self.last_action, self.action = self.action, a
        joints, gait = self.task.split_actions(a, self.sim.model.nu)
        self.sim.step(self._base_ctrl(gait) + self.task.action_scale * joints)
        if gait is not None and self.prior is not None:  # what the gait actions ask for, logged per episode
            self._gait_sums += self.prior.asked(gait)
        self._ep_len += 1
        self.env_steps += self.num_envs
        ground = self._base_ground()
        p = proprio(self.layout, self.sim.qpos, self.sim.qvel, ground)
        feet_ground = self._foot_heights() if self.has_terrain else None
        touchdown_air = self._update_feet(feet_ground)
        fell = fallen(self._support_height(p.height, feet_ground), -p.gravity[:, 2], self.sim.diverged,
                      self.graph.meta.fall_height)
        tracked = None
        if self._velocity_window is not None:
            tracked = self._velocity_window.push(np.stack([p.lin_vel[:, 0], p.lin_vel[:, 1], p.ang_vel[:, 2]], axis=1))
        reward, terms = self.task.reward(p, self.layout, self.task.policy_command(self.command, p.yaw), self.action,
                                         self.last_action, self._force, touchdown_air, fell,
                                         self._clearance, self._foot_speed, tracked)
        time_out = self._ep_len >= self.max_episode_length
        self._commanded_m += self.command[:, 0] * self.dt
        walked = self._walked() if self.levels is not None else None
        if walked is not None:  # crossing the board ends the episode: nothing is left to walk
            time_out |= walked >= self._cross_m
        done = fell | time_out
        self.last_terms = terms
        for k, v in terms.items():
            self._episode_sums.setdefault(k, np.zeros(self.num_envs))[:] += v
        extras: dict[str, Any] = {"time_outs": torch.as_tensor(time_out & ~fell), "log": {}}
        ids = np.flatnonzero(done)
        if len(ids):
            if self.final_obs:  # the perception's latency buffer advances once per step: not here
                extras["final_obs"] = self._tensordict(self._observe(perceive=False))
            extras["log"] = {**self._episode_log(ids, fell),
                             "/episode/diverged_rate": float(self.sim.diverged[ids].mean())}
            self.episodes_fell += int(fell[ids].sum())
            self.episodes_ended += len(ids)
            self.episodes_diverged += int(self.sim.diverged[ids].sum())
            if walked is not None and self.levels is not None:
                extras["log"]["/terrain/crossed_rate"] = float((walked[ids] >= self._cross_m).mean())
                moved = self.levels.update(ids, walked[ids], self._commanded_m[ids], self.rng)
                self.sim.set_boards(moved, [self._pool[i] for i in self.levels.board_ids(moved)])
                extras["log"]["/terrain/mean_level"] = float(self.levels.level.mean())
            self._reset_envs(ids)
        resample = (self._ep_len % self.resample_steps == 0) & ~done
        if resample.any():
            self.command[resample] = self.task.sample_commands(self.rng, int(resample.sum()))
        self._obs = self._observe()
        if self.history_len:
            self.history = np.roll(self.history, -1, axis=1)
            entry = self._history_entry()
            self.history[:, -1] = entry
            self.history[ids] = entry[ids, None]
        return (self._tensordict(self._obs), torch.as_tensor(reward, dtype=torch.float32),
                torch.as_tensor(done, dtype=torch.long), extras)

    def restore_levels(self, state: dict) -> None:
        """Put every environment back on the class, row and board of `LevelState.state_dict` (a resumed
        run's curriculum) and start new episodes there; ValueError if the state does not fit."""
        if self.levels is None:
            raise ValueError("restore_levels: this env has no terrain curriculum")
        self.levels.load_state_dict(state)
        ids = np.arange(self.num_envs)
        self.sim.set_boards(ids, [self._pool[i] for i in self.levels.board_ids(ids)])
        self._restart()

    def level_report(self) -> dict | None:
        """Success per class and row of the terrain curriculum since the last call (`LevelState.report`), or None."""
        return None if self.levels is None else self.levels.report()

    # --- internals ------------------------------------------------------------------
    def _walked(self) -> np.ndarray:
        """(n,) forward (+x) distance of each base since its episode started [m]."""
        return self.sim.qpos[:, self.layout.base_qpos] - self._start_x
    def _base_ctrl(self, gait: np.ndarray | None = None) -> np.ndarray:
        if self.prior is None:
            return self.layout.nominal_ctrl
        if self.prior.reads_map:  # through the map the policy's scan reads
            self.prior.set_map_error(None if self.perception is None else self.perception.map_error)
        return self.prior.ctrl(self.sim.time, self.sim.qpos, self.command, gait, self.sim.qvel)

    def _observe(self, perceive: bool = True) -> dict[str, np.ndarray]:
        ground = self._base_ground()
        p = proprio(self.layout, self.sim.qpos, self.sim.qvel, ground)
        phase = None if self.prior is None else self.prior.phase_obs(self.sim.time)
        clean = self.task.observe(p, self.action, self.task.policy_command(self.command, p.yaw), phase)
        noisy = self.noise.apply(clean, self.rng) if self.noise is not None else clean
        feet = self._foot_heights() - ground[:, None] if self.has_terrain else np.zeros_like(self.air_time)
        critic = [clean, p.lin_vel, self.params_obs, feet, p.height[:, None]]
        if self.scan is not None:
            seen, true_scan = self._scan(p.yaw, perceive)
            noisy = np.concatenate([noisy, seen], axis=1)
            critic.append(true_scan)
        out = {"policy": noisy, "critic": np.concatenate(critic, axis=1)}
        if self.privileged.width:
            out["privileged"] = self.privileged_obs.copy()
        return out

    def _scan(self, yaw: np.ndarray, perceive: bool) -> tuple[np.ndarray, np.ndarray]:
        """(what the policy sees, the true scan), (n, P) each."""
        assert self.scan is not None
        b = self.layout.base_qpos
        xy, z = self.sim.qpos[:, b : b + 2], self.sim.qpos[:, b + 2]
        ground = self.scan.heights(self.sim, xy, yaw)
        true_scan = self.scan.normalize(z, ground)
        if not perceive or self.perception is None:
            return true_scan, true_scan
        error = self.perception.map_error
        seen = ground if error is None else self.scan.heights(self.sim, xy, yaw, error)
        seen = self.scan.normalize(z, seen + self.perception.height_noise(seen.shape, self.rng))
        return self.perception.perceive(seen, self.rng), true_scan

    def _tensordict(self, obs: dict[str, np.ndarray]) -> TensorDict:
        data = {k: torch.as_tensor(v, dtype=torch.float32) for k, v in obs.items()}
        if self.history_len:
            data["history"] = torch.as_tensor(self.history.reshape(self.num_envs, -1), dtype=torch.float32)
        return TensorDict(data, batch_size=[self.num_envs])

    def _reset_envs(self, ids: np.ndarray) -> None:
        self.sim.reset(ids)
        self._start_x[ids] = self.sim.qpos[ids, self.layout.base_qpos]
        self._commanded_m[ids] = 0.0
        self._ep_len[ids] = 0
        self.action[ids] = 0.0
        self.last_action[ids] = 0.0
        self.air_time[ids] = 0.0
        self.in_contact[ids] = True
        if self._velocity_window is not None:
            self._velocity_window.reset(ids)
        if self._foot_xy is not None:  # no speed from the jump of a reset
            self._foot_xy[ids] = self._geom_xpos[ids][:, self.layout.foot_geoms, :2]
        self.command[ids] = self.task.sample_commands(self.rng, len(ids))
        if self.prior is not None:
            self.prior.reset(ids)
        if self.noise is not None:
            self.noise.reset(ids, self.rng, self._obs_width())
        if self.perception is not None:
            self.perception.reset(ids, self.rng, self.num_envs)
        if self._priv_params:
            cols = [(self.sim.read(a, ids) / np.where(self.sim.nominal(a) == 0, 1.0, self.sim.nominal(a))[None] - 1.0)
                    .reshape(len(ids), -1) for a in self._priv_nominal.values()]
            self.params_obs[ids] = np.concatenate(cols, axis=1)
        if self.privileged.width:
            self.privileged_obs[ids] = self.privileged.observe(self.sim, ids)

    def _history_entry(self) -> np.ndarray:
        """What the history keeps of the policy observation: all of it, or its proprioception with a scan."""
        policy = self._obs["policy"]
        return policy if self.scan is None else policy[:, : self._obs_width()]

    def _obs_width(self) -> int:
        """Width of the proprioceptive policy observation (`WalkTask.observe`)."""
        return 3 + 3 + 2 + 2 * self.sim.model.nu + self.num_actions + (0 if self.prior is None else 2)

    def _base_ground(self) -> np.ndarray:
        if not self.has_terrain:
            return np.zeros(self.num_envs)
        b = self.layout.base_qpos
        return self.sim.ground_height(self.sim.qpos[:, b][None], self.sim.qpos[:, b + 1][None])[0]

    def _foot_heights(self) -> np.ndarray:
        """(n, feet) ground height under each foot [m]."""
        xy = self._geom_xpos[:, self.layout.foot_geoms, :2]
        return self.sim.ground_height(xy[..., 0].T, xy[..., 1].T).T

    def _support_height(self, base_height: np.ndarray, feet_ground: np.ndarray | None) -> np.ndarray:
        """(n,) the base's height over the ground under its feet (`transfer.episodes.support_ground`),
        which the fall rule reads; base_height (over the ground under the base) without feet or boards."""
        if feet_ground is None or not len(self.layout.foot_geoms):
            return base_height
        return self.sim.qpos[:, self.layout.base_qpos + 2] - feet_ground.mean(axis=1)

    def _update_feet(self, feet_ground: np.ndarray | None) -> np.ndarray:
        """Advance air times; return (n, feet) air time [s] at touchdowns, else 0. With a
        foot_clearance reward, also each foot's clearance and horizontal speed. feet_ground:
        (n, feet) the ground under each foot, None on flat ground."""
        z = self._geom_xpos[:, self.layout.foot_geoms, 2]
        ground = 0.0 if feet_ground is None else feet_ground
        clearance = z - ground - self.layout.foot_radius[None]
        if self.task.rewards.foot_clearance:  # only its reward needs the feet's speed
            xy = self._geom_xpos[:, self.layout.foot_geoms, :2]
            if self._foot_xy is None:
                self._foot_xy = xy.copy()
            self._foot_speed = np.linalg.norm(xy - self._foot_xy, axis=2) / self.dt
            self._foot_xy[:] = xy
            self._clearance = clearance
        # hysteresis: touch at 2 mm, lift off at 8 mm, so ground chatter is not a step
        contact = np.where(self.in_contact, clearance < 0.008, clearance < 0.002)
        touchdown = contact & ~self.in_contact
        self.air_time += self.dt
        out = np.where(touchdown, self.air_time, 0.0)
        self.air_time[contact] = 0.0
        self.in_contact = contact
        return out

    def _episode_log(self, ids: np.ndarray, fell: np.ndarray) -> dict[str, float]:
        out = {}
        seconds = np.maximum(self._ep_len[ids], 1) * self.dt
        for k, v in self._episode_sums.items():
            out[f"/episode_reward/{k}"] = float(np.mean(v[ids] / seconds))
            v[ids] = 0.0
        if self.task.gait_actions:  # the mean swing height and stride factor the gait actions asked for
            steps = np.maximum(self._ep_len[ids], 1)[:, None]
            mean = self._gait_sums[ids] / steps
            out["/gait/swing_height_cm"] = float(100 * mean[:, 0].mean())
            out["/gait/stride_factor"] = float(mean[:, 1].mean())
            self._gait_sums[ids] = 0.0
        out["/episode/fall_rate"] = float(np.mean(fell[ids]))
        out["/episode/length_s"] = float(np.mean(seconds))
        return out
