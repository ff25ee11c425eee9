"""`s2r run`: a baseline controller on one robot, terrain and ParameterSet; metrics + plot.

    s2r run robot=littledog controller=trot terrain=flat duration_s=10
    s2r run robot=hopper controller=hop duration_s=5 'set={body/body/mass:1.2}'

Prints forward speed, distance and falls, writes `results.json` (`speed_cm_s`, `falls`,
`distance_m`, `set`: the Params of `set=` read back from the sim, ...), `trajectory.png`, and `video.mp4` where offscreen rendering works.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from robots.graph import load_robot
from robots.legs import body_length_m
from transfer.apps.common import hydra_app
from transfer.config_nodes import instantiate, parameter_set, terrain_spec
from transfer.episodes import measured_mean, run_episode, summarize
from transfer.plots import plot_trajectory
from transfer.sim import Sim, read_set

log = logging.getLogger(__name__)


@hydra_app("run")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    terrain = terrain_spec(cfg)
    sim = Sim(graph, num_envs=cfg.num_envs, terrain=terrain, nthread=cfg.nthread, seed=cfg.seed)
    pset = parameter_set(cfg)
    if pset:
        sim.apply(pset)
    controller = instantiate(cfg.controller, graph=graph, model=sim.model)
    ep = run_episode(sim, controller, cfg.duration_s)
    m = summarize(ep)
    results = {
        "robot": graph.name,
        "controller": cfg.controller._target_.rsplit(".", 1)[-1],
        "terrain": "flat" if terrain is None else f"{terrain.kind}/{terrain.height_cm}cm/seed{terrain.seed}",
        "duration_s": float(cfg.duration_s),
        "speed_cm_s": measured_mean(m["speed_cm_s"]),
        "distance_m": measured_mean(m["distance_m"]),
        "lateral_drift_m": measured_mean(m["lateral_drift_m"]),
        "falls": int(m["fell"].sum()),
        "diverged_episodes": int(m["diverged"].sum()),
        "episodes": sim.num_envs,
        "energy_j": float(np.mean(m["energy_j"])),
        "set": read_set(sim, pset),
    }
    length = body_length_m(sim.model, graph.meta.base_body or sim.model.body(1).name)
    results.update(body_length_m=length, speed_body_lengths_s=results["speed_cm_s"] / 100 / length if length else None)
    print(
        f"{graph.name} {results['controller']} on {results['terrain']}: "
        f"speed {results['speed_cm_s']:.2f} cm/s"
        + (f" ({results['speed_body_lengths_s']:.2f} body lengths/s)" if length else "")
        + f", distance {results['distance_m']:.2f} m, "
        f"falls {results['falls']}/{sim.num_envs}, drift {results['lateral_drift_m']:+.3f} m"
        + (f", diverged {results['diverged_episodes']}/{sim.num_envs} (no speed)" if results["diverged_episodes"] else "")
    )
    plot_trajectory(ep, out / "trajectory.png", title=f"{graph.name} · {results['terrain']}")
    if cfg.video:
        from transfer.render import render_video

        render_video(sim, controller, float(min(cfg.duration_s, 5.0)), out / "video.mp4")
    return results
