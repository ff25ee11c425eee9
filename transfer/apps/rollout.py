"""`s2r rollout`: record a controller, policy or excitation on a robot under a target, to MCAP.

    s2r rollout robot=littledog controller=excite target=littledog_b episodes=5 out=target.mcap
    s2r rollout robot=littledog controller=excite controller.base=fixed target=littledog_actuators member=dcmotor
    s2r rollout robot=littledog controller=trot target=littledog_payload noise.qpos_std=0.002

Each target member (or only `member=<name>`) runs as one Sim of `episodes` environments,
as `s2r eval` runs it: the member's board, Params and actuator overrides, and a seeded
initial-state perturbation per episode (Sim seed `seed·1000 + member index`); `set=` goes
on top of every member's Params (`Target.with_set`: it wins, and is logged with them). Every
control step is logged (transfer.logs) for `duration_s` (default: the target's):
time, qpos, qvel, the commanded ctrl, actuator_force, sensordata and foot contacts.

Contacts come from a touch sensor per foot that the recording adds to the robot (a site
1.2× the foot geom, `<foot>_touch`): `contacts` is touch > 0 and `sensordata` holds the
normal forces [N], after any sensors of the model. Sensors do not change the dynamics.
`actuator_force` and `sensordata` of row t are those of state t under command t (a
forward pass before each step, as sysid's recorder does), so one row belongs together.
`controller.base=fixed` records with the trunk welded in the air (transfer.excitation).
`floor=flat` records the member's robot (Params, actuators) on the flat floor instead of
its board: the world `s2r sysid` replays its windows in.

Each episode's metadata holds the Params of the member in force, read back from the sim
(`sim.read(address)`) so that identification can report the truth, and `recording` holds
the rest: member, env, sim seed, noise, the controller config, actuator overrides,
terrain. `noise.qpos_std` / `noise.qvel_std` add Gaussian noise to the logged qpos/qvel
only (the controller sees the true state); orientations are turned by a rotation vector of
that std per axis (`transfer.spatial.noisy_qpos`). An episode
whose simulation diverges ends with its last good row (a warning says so).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, did_you_mean
from transfer.apps.common import hydra_app
from transfer.config_nodes import instantiate, set_values
from transfer.excitation import fixed_base
from transfer.logs import LogWriter
from transfer.recorder import columns, episode_meta, label, record, with_touch_sensors
from transfer.sim import Sim
from transfer.targets import Member, Target, perturb_initial_state

log = logging.getLogger(__name__)
FLOORS = ("member", "flat")



@hydra_app("rollout")
def main(cfg: DictConfig, out: Path) -> dict:
    from robots.graph import load_robot

    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target).with_set(set_values(cfg))
    target.check_robot(graph.name)
    members = _members(target, cfg.member)
    path = Path(cfg.out) if cfg.out else out / "rollouts.mcap"
    duration = float(cfg.duration_s if cfg.duration_s is not None else target.duration_s)
    episodes, seed = cfg.episodes, cfg.seed
    noise = {"qpos_std": float(cfg.noise.qpos_std), "qvel_std": float(cfg.noise.qvel_std)}
    base = cfg.controller.get("base", "standing")
    floor = str(cfg.get("floor", "member"))
    if floor not in FLOORS:
        raise UserError(f"floor={floor}: unknown; floor=member (the member's board) or floor=flat (the flat floor)")
    start, rows = time.perf_counter(), 0
    with LogWriter(path, float_dtype=np.dtype(cfg.log.float_dtype), flush_every_s=float(cfg.log.flush_every_s),
                   view_hz=float(cfg.log.view_hz), compression=str(cfg.log.get("compression", "lz4")),
                   overwrite=bool(cfg.overwrite),
                   foxglove_3d=bool(cfg.log.get("foxglove_3d", True))) as writer:
        for n, (k, member) in enumerate(members):
            variant = with_touch_sensors(member.robot_variant(graph))
            if base == "fixed":
                variant = fixed_base(variant)
            terrain = None if floor == "flat" else member.terrain
            sim = Sim(variant, episodes, terrain=terrain, nthread=cfg.nthread, seed=seed * 1000 + k,
                      reset_hooks=[perturb_initial_state(target.perturbation)])
            if member.values:
                sim.apply(member.pset)
            controller = instantiate(cfg.controller, graph=variant, model=sim.model)
            recording = {"member": member.name, "sim_seed": seed * 1000 + k, "noise": noise, "base": base,
                         "controller": OmegaConf.to_container(cfg.controller, resolve=True),
                         "actuators": member.actuators, "perturbation": dataclasses.asdict(target.perturbation),
                         "terrain": None if terrain is None else dataclasses.asdict(terrain)}
            ids = [writer.begin_episode(episode_meta(sim, variant, member.name, member.values, target.name, label(controller), seed, e),
                                        {**recording, "env": e}, columns(sim.model)) for e in range(episodes)]
            rows += record(sim, controller, int(round(duration / sim.dt)), writer, ids, noise,
                           np.random.default_rng([seed, k, 1]))
            log.info("[%d/%d] %s: %d episodes x %.1f s (%.1f s)", n + 1, len(members), member.name, episodes,
                     duration, time.perf_counter() - start)
    size = path.stat().st_size
    print(f"{graph.name} {label(controller)} under {target.name}: {len(members) * episodes} episodes "
          f"({len(members)} members x {episodes}) of {duration:g} s, {rows} steps -> {path} ({size / 1e6:.2f} MB)")
    return {"robot": graph.name, "target": target.name, "members": [m.name for _, m in members],
            "episodes": len(members) * episodes, "duration_s": duration, "steps": rows, "out": str(path),
            "bytes": size, "seconds": time.perf_counter() - start}


def _members(target: Target, name: str | None) -> list[tuple[int, Member]]:
    members = list(enumerate(target.members))
    if name is None:
        return members
    names = [m.name for m in target.members]
    if str(name) not in names:
        raise UserError(f"member={name}: no such member of target {target.name}{did_you_mean(str(name), names)}; "
                        f"members: {', '.join(names)}")
    return [members[names.index(str(name))]]

