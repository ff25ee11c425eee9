"""What the walk task's tracking rewards pay a gait prior for each swing height, with and without the cycle window.

    python benchmarks/gait_reward.py                                   # the crawl on the map, LittleDog
    python benchmarks/gait_reward.py --prior terrain_trot --cycles 0 1
    python benchmarks/gait_reward.py --dr wide --envs 32 --cycles 0     # robots drawn from the DR

The prior alone (no joint offsets) walks a constant gait action (swing height: -1 a shuffle, 0
the prior's own, +1 the highest; the stride as the prior's) at a 10 cm/s command for
`--seconds` on flat ground and on training boards, the nominal robot (`--dr wide`: a robot drawn
from configs/dr/wide.yaml per environment), `--envs` environments; per
swing it prints the distance walked and the mean per-step reward terms that depend on the gait
(tracking of speed and yaw, torques, air time). A reward that pays more for less progress
teaches a policy to shuffle: `task.tracking_cycles` sets the window the tracking terms average
the base velocity over (0: the instantaneous velocity).
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir

from robots.graph import load_robot
from transfer.dr import build_dr
from transfer.env import LocomotionEnv
from transfer.scale import RobotScale
from transfer.tasks.walk import WalkTask
from transfer.terrain import TerrainSpec

TERMS = ("tracking_lin_vel", "tracking_yaw", "torques", "feet_air_time")
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def drawn_robots(name: str | None, graph):
    """The DR configs/dr/<name>.yaml sized for the robot, or None (the nominal robot)."""
    if name is None:
        return None
    with initialize_config_dir(config_dir=str(CONFIGS), version_base=None):
        cfg = compose("train", overrides=[f"robot={graph.name}", f"dr={name}"])
    dr = build_dr(cfg.dr, scale=RobotScale.of(graph))
    if dr.terrain_levels() is not None:
        raise SystemExit(f"--dr {name} has a terrain curriculum; use a DR without one (wide, narrow, littledog)")
    return dr  # its boards term is not used: the boards are --boards'


def walk(graph, prior: str, cycles: float, lift: float, terrain, envs: int, seconds: float, nthread: int, dr=None):
    task = WalkTask(gait_prior=prior, height_scan=True, gait_actions=True, prior_level_gain=0.0,
                    command_vx_m_s=(0.1, 0.1), command_yaw_rad_s=(0.0, 0.0), episode_s=seconds + 1.0,
                    tracking_cycles=cycles)
    env = LocomotionEnv(graph, task, envs, dr=dr, seed=0, nthread=nthread, terrain=terrain)
    action = torch.zeros(envs, env.num_actions)
    action[:, -2] = lift
    x0 = env.sim.qpos[:, 0].copy()
    sums: dict[str, float] = collections.defaultdict(float)
    fell = np.zeros(envs, bool)
    steps = int(round(seconds / env.dt))
    for _ in range(steps):
        _, _, done, _ = env.step(action)
        fell |= done.numpy().astype(bool)
        for k in TERMS:
            sums[k] += float(env.last_terms[k].mean())
    return float(np.mean(env.sim.qpos[:, 0] - x0)), int(fell.sum()), {k: v / steps for k, v in sums.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="littledog")
    ap.add_argument("--prior", default="terrain_crawl", help="task.gait_prior: terrain_crawl, terrain_trot or trot")
    ap.add_argument("--cycles", type=float, nargs="+", default=[0.0, 1.0], help="task.tracking_cycles to compare")
    ap.add_argument("--lifts", type=float, nargs="+", default=[-0.75, -0.5, 0.0, 0.5], help="swing-height actions")
    ap.add_argument("--boards", nargs="+", default=["flat", "rocks:4.0", "steps:4.0"], help="flat or class:height_cm")
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--nthread", type=int, default=2)
    ap.add_argument("--dr", default=None, help="configs/dr/<name>.yaml draws each environment's robot (default: nominal)")
    args = ap.parse_args()
    graph = load_robot(args.robot)
    dr = drawn_robots(args.dr, graph)
    print(f"{args.robot} ({'dr=' + args.dr if args.dr else 'nominal'}), prior {args.prior}, {args.envs} envs x "
          f"{args.seconds:g} s at 10 cm/s; per-step means, falls: environments that fell at least once")
    print(f"{'window':>8} {'board':>10} {'lift':>6} {'dist m':>7} {'falls':>5} " + " ".join(f"{k:>16}" for k in TERMS))
    for cycles in args.cycles:
        for board in args.boards:
            terrain = None
            if board != "flat":
                kind, height = board.split(":")
                terrain = [TerrainSpec(kind=kind, height_cm=float(height), seed=s) for s in range(args.envs)]
            for lift in args.lifts:
                dist, falls, terms = walk(graph, args.prior, cycles, lift, terrain, args.envs, args.seconds,
                                          args.nthread, dr)
                window = f"{cycles:g} cyc" if cycles else "instant"
                print(f"{window:>8} {board:>10} {lift:+6.2f} {dist:7.2f} {falls:5d} "
                      + " ".join(f"{terms[k]:16.4f}" for k in TERMS), flush=True)


if __name__ == "__main__":
    main()
