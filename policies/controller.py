"""A trained rsl_rl actor as a controller: proprioception in, PD set-points out.

    actor, info = load_actor(run_dir)                 # the latest checkpoint of a run
    ctrl_fn = PolicyController(graph, model, actor, task, command=(0.10, 0.0))
    sim.step(ctrl_fn(sim.time, sim.qpos, sim.qvel))   # same call as the baseline controllers

The observation is built by the task's own function (`transfer.tasks.walk`), from qpos and
qvel only, so a trained policy, the trot baseline and any other controller run through
the same evaluation (`transfer.evaluate`). The controller keeps the last action per
environment; `reset()` clears it. With a heading task (`task.heading_gain` > 0) the
command's second entry is a heading in the world (0: +x) and the policy sees the yaw
rate that steers towards it (`WalkTask.policy_command`), as in training. With
`history_len` > 0 it also keeps the last `history_len` observations and feeds them as
the `history` group (adaptive students, `policies.adapt_models`), as the training env
does: oldest first, the current one last, filled with the first observation of an
episode. `last_obs` is what the actor saw last. A perceptive policy (`task.height_scan`)
reads the terrain from the simulator it runs on: `transfer.episodes.run_episode` hands it
the Sim (`attach`), and it scans the boards there (`transfer.height_scan`), through a
map displaced by `map_error` (dx, dy, dz [m], dyaw [rad]) if one is given: a target's
registration error; with `scan_latency_steps` > 0 it sees the scan of that many control
steps ago (an episode starts from its first scan, as in training's `ScanLatency`).
"""

from __future__ import annotations

import json
import logging
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from tensordict import TensorDict

from robots.errors import UserError
from robots.graph import BodyGraph
from transfer.height_scan import HeightScan
from transfer.tasks.walk import WalkLayout, WalkTask, proprio

log = logging.getLogger(__name__)


@dataclass
class PolicyController:
    """Deterministic actor output -> set-points, vectorized over environments."""

    graph: BodyGraph
    model: mujoco.MjModel
    actor: torch.nn.Module
    task: WalkTask
    command: tuple[float, float] = (0.10, 0.0)  # (vx [m/s], yaw rate [rad/s] or, task.heading_gain > 0, heading [rad])
    history_len: int = 0  # > 0: feed the `history` group too
    map_error: Any = None  # a perceptive policy's map, displaced: (4,) or (num_envs, 4) (dx, dy, dz, dyaw)
    scan_latency_steps: int = 0  # a perceptive policy sees the scan of this many control steps ago
    _scans: list | None = field(default=None, init=False)
    _last: np.ndarray | None = field(default=None, init=False)
    _history: np.ndarray | None = field(default=None, init=False)
    _gait_sum: np.ndarray | None = field(default=None, init=False)  # (n, 2) swing height [m] and stride factor, summed
    _gait_steps: int = field(default=0, init=False)
    last_obs: TensorDict | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        self.layout = WalkLayout.from_model(self.graph, self.model)
        self.prior = self.task.prior(self.graph, self.model)
        self.scan = HeightScan.of(self.graph, self.model) if self.task.height_scan else None
        self._sim = None
        self.actor.eval()

    def attach(self, sim) -> None:
        """The Sim this controller runs on: a perceptive policy scans its terrain (and its terrain trot walks on it)."""
        self._sim = sim
        if self.prior is not None:
            self.prior.attach(sim)

    def _scan(self, qpos: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        if self._sim is None:
            raise UserError("a perceptive policy (task.height_scan) needs the terrain: run it through "
                            "transfer.episodes.run_episode, or attach(sim) first")
        assert self.scan is not None
        b = self.layout.base_qpos
        error = None if self.map_error is None else np.broadcast_to(np.asarray(self.map_error, float), (len(qpos), 4))
        now = self.scan.observe(self._sim, qpos[:, b : b + 3], yaw, error)
        if not self.scan_latency_steps:
            return now
        if self._scans is None or len(self._scans[0]) != len(now):
            self._scans = [now] * (self.scan_latency_steps + 1)
        self._scans = [*self._scans[1:], now]
        return self._scans[0]

    def reset(self) -> None:
        self._last = None
        self._history = None
        self._scans = None
        self._gait_sum, self._gait_steps = None, 0

    @property
    def mean_swing_height_m(self) -> np.ndarray | None:
        """(n,) the swing height the gait actions asked for, averaged over the episode's steps so far;
        None without gait actions."""
        return None if self._gait_sum is None else self._gait_sum[:, 0] / max(self._gait_steps, 1)

    @property
    def mean_stride_factor(self) -> np.ndarray | None:
        """(n,) the stride factor the gait actions asked for (0-2, 1: the prior's), averaged over the
        episode's steps so far; None without gait actions."""
        return None if self._gait_sum is None else self._gait_sum[:, 1] / max(self._gait_steps, 1)

    def __call__(self, time_s: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        n = len(qpos)
        if self._last is None or len(self._last) != n or np.all(np.asarray(time_s) <= self.model.opt.timestep * 2):
            self._last = np.zeros((n, self.task.num_actions(self.model.nu)))
            self._history = None
            self._scans = None
            self._gait_sum, self._gait_steps = None, 0
        cmd = np.broadcast_to(np.asarray(self.command, float), (n, 2))
        t = np.broadcast_to(np.asarray(time_s, float), (n,))
        phase = None if self.prior is None else self.prior.phase_obs(t)
        p = proprio(self.layout, qpos, qvel)
        proprio_obs = self.task.observe(p, self._last, self.task.policy_command(cmd, p.yaw), phase)
        obs = proprio_obs if self.scan is None else np.concatenate([proprio_obs, self._scan(qpos, p.yaw)], axis=1)
        groups = {"policy": torch.as_tensor(obs, dtype=torch.float32)}
        if self.history_len:  # the env's history: proprioception only (the scan is the current one)
            new = proprio_obs[:, None]
            self._history = (np.repeat(new, self.history_len, axis=1) if self._history is None
                             else np.concatenate([self._history[:, 1:], new], axis=1))
            groups["history"] = torch.as_tensor(self._history.reshape(n, -1), dtype=torch.float32)
        self.last_obs = TensorDict(groups, batch_size=[n])
        with torch.inference_mode():
            action = self.actor(self.last_obs)
        a = np.clip(action.numpy().astype(np.float64), -self.task.action_clip, self.task.action_clip)
        self._last = a
        joints, gait = self.task.split_actions(a, self.model.nu)
        if gait is not None and self.prior is not None:
            asked = self.prior.asked(gait)
            self._gait_sum = asked if self._gait_sum is None else self._gait_sum + asked
            self._gait_steps += 1
        if self.prior is not None and self.prior.reads_map:  # the map the scan reads, displaced alike
            self.prior.set_map_error(None if self.map_error is None
                                     else np.broadcast_to(np.asarray(self.map_error, float), (n, 4)))
        base = self.layout.nominal_ctrl if self.prior is None else self.prior.ctrl(t, qpos, cmd, gait, qvel)
        return base + self.task.action_scale * joints


def latest_checkpoint(run_dir: Path) -> Path:
    """The complete model_<iteration>.pt with the highest iteration in run_dir.

    A run killed while torch.save was writing leaves a truncated file (a zip without its
    central directory): it is skipped with a warning, and the one before it is used.
    """
    ckpts = sorted(Path(run_dir).glob("model_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    while ckpts and not zipfile.is_zipfile(ckpts[-1]):
        log.warning("%s is incomplete (a run killed while saving it?); using the checkpoint before it", ckpts[-1])
        ckpts.pop()
    if not ckpts:
        raise UserError(f"{run_dir}: no complete checkpoint (model_*.pt); train first with `s2r train`")
    return ckpts[-1]


def deployed_checkpoint(run_dir: Path) -> Path:
    """best.pt (the best nominal evaluation during training) if there is a complete one, else the latest."""
    best = Path(run_dir) / "best.pt"
    if best.is_file():
        if zipfile.is_zipfile(best):
            return best
        log.warning("%s is not a complete checkpoint; deploying the newest complete model_*.pt instead", best)
    return latest_checkpoint(run_dir)


def load_actor(run_dir: Path) -> tuple[torch.nn.Module, dict]:
    """Rebuild the actor of a training run from its policy.json and latest checkpoint."""
    from rsl_rl.utils import resolve_class

    run_dir = Path(run_dir)
    meta_path = run_dir / "policy.json"
    if not meta_path.is_file():
        raise UserError(f"{run_dir}: not a training run (no policy.json); give the run directory of `s2r train`")
    info = json.loads(meta_path.read_text())
    cls, kwargs = resolve_class(info["actor"])
    dims = info["obs_dims"]
    obs = TensorDict({k: torch.zeros(1, d) for k, d in dims.items()}, batch_size=[1])
    actor = cls(obs, info["obs_groups"], "actor", info["num_actions"], **kwargs)
    from policies.checkpoints import read_checkpoint

    state = read_checkpoint(deployed_checkpoint(run_dir))
    # a distilled student (`s2r train adapt=...`) is saved as rsl_rl's student_state_dict
    actor.load_state_dict(state[info.get("state_key", "actor_state_dict")])
    actor.eval()
    return actor, info
