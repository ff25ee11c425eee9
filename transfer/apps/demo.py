"""`s2r demo` (`make demo`): the main job on the shipped default.

    s2r demo                           # defaults: configs/demo.yaml
    s2r demo height_cm=6.4 episodes=20

1. A tour: the LittleDog trot over one board of each terrain class, all boards at once
   (one environment per board, `Sim` with a terrain list): speed, distance and falls
   per board, `boards.png`.
2. A short training run: PPO with DR (`train_dr`, `train_budget_s`) on the walk task:
   the method `dr`.
3. The sysid loop (`sysid: true`, `transfer.apps.sysid_demo`): the held-out robot recorded under the
   standing excitation (60 s with sensor noise), its Params identified by `s2r sysid`,
   and a policy trained as briefly under `dr=from_sysid` around the estimate: `sysid`.
4. Rapid adaptation (`adapt_budget_s` > 0): `s2r train adapt=rma`, a privileged teacher
   and the student that infers the latent from proprioceptive history: `adaptive`.
5. The held-out evaluation: the trot and every trained policy on every member of `target`
   (littledog_b: unseen B boards at the LittleDog evaluation heights on a perturbed
   robot), `episodes` each, in one per-board table with 95% intervals; `report.md`.
6. Residual dynamics: target logs under a DC-motor torque–speed line plus joint friction
   (no Param models it), a gated residual fitted on them, and its one-step and 1 s
   open-loop error against the nominal simulator on held-out logs.
`results.json` holds the tour's `tour` rows and the evaluation's `rows`.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from policies.deploy import from_run
from robots.graph import load_robot
from transfer.apps.common import compose, hydra_app, target_config
from transfer.config_nodes import instantiate
from transfer.episodes import measured_mean, run_episode, summarize
from transfer.evaluate import evaluate
from transfer.methods import Method
from transfer.plots import plot_boards
from transfer.report import format_table, write_report
from transfer.sim import Sim
from transfer.targets import Target
from transfer.terrain import TerrainSpec

log = logging.getLogger(__name__)


@hydra_app("demo")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    boards = [TerrainSpec(kind=k, height_cm=0.0 if k == "flat" else float(cfg.height_cm), seed=int(cfg.seed))
              for k in cfg.boards]
    sim = Sim(graph, num_envs=len(boards), terrain=boards, nthread=cfg.nthread, seed=int(cfg.seed))
    controller = instantiate(cfg.controller, graph=graph, model=sim.model)
    log.info("trotting over %d boards for %.0f s", len(boards), cfg.duration_s)
    ep = run_episode(sim, controller, float(cfg.duration_s))
    m = summarize(ep, sim.ground_height(ep.base_pos[..., 0], ep.base_pos[..., 1]))
    rows: list[dict] = []
    print(f"{graph.name}, trot, {cfg.duration_s:g} s per board, obstacles {cfg.height_cm:g} cm, seed {cfg.seed}")
    print(f"{'board':10s} {'speed cm/s':>11s} {'distance m':>11s} {'fell':>5s} {'time to fall s':>15s}")
    for i, b in enumerate(boards):
        row = {"board": b.kind, "height_cm": b.height_cm, "seed": b.seed,
               "speed_cm_s": float(m["speed_cm_s"][i]), "distance_m": float(m["distance_m"][i]),
               "falls": int(m["fell"][i]), "time_to_fall_s": None if not m["fell"][i] else float(m["time_to_fall_s"][i])}
        rows.append(row)
        ttf = "-" if row["time_to_fall_s"] is None else f"{row['time_to_fall_s']:.1f}"
        print(f"{b.kind:10s} {row['speed_cm_s']:11.2f} {row['distance_m']:11.2f} {row['falls']:5d} {ttf:>15s}")
    falls = sum(int(r["falls"]) for r in rows)
    speed = measured_mean(np.array([r["speed_cm_s"] for r in rows]))
    print(f"mean speed {speed:.2f} cm/s, falls {falls}/{len(rows)} boards")
    plot_boards(rows, out / "boards.png")
    tour = {"rows": rows, "falls": falls, "speed_cm_s": speed, "diverged_episodes": int(m["diverged"].sum())}

    target = Target.from_config(cfg.target)
    methods = [Method.from_controller_config(cfg.controller, "trot")]
    trained: dict = {}
    if cfg.train_budget_s > 0:
        trained["dr"] = _train(cfg, out / "policy", [f"dr={cfg.train_dr}"])
        methods.append(from_run(out / "policy", target, "dr"))
    identified = None
    if cfg.sysid and cfg.train_budget_s > 0:
        from transfer.apps.sysid_demo import summary as sysid_summary
        from transfer.apps.sysid_demo import sysid_demo

        print(f"\nsystem identification: the {target.name} robot recorded under the standing excitation")
        identified = sysid_demo(out / "sysid", graph.name, target.name, nthread=cfg.nthread)
        print(sysid_summary(identified))
        trained["sysid"] = _train(cfg, out / "policy_sysid", ["dr=from_sysid", f"sysid_result={identified['identified']}"])
        methods.append(from_run(out / "policy_sysid", target, "sysid"))
    if cfg.adapt_budget_s > 0:
        trained["adaptive"] = _train(cfg, out / "policy_adaptive", [
            f"dr={cfg.train_dr}", "adapt=rma", f"time_budget_s={cfg.adapt_budget_s}",
            f"adapt.student.time_budget_s={cfg.adapt_student_budget_s}"])
        methods.append(from_run(out / "policy_adaptive", target, "adaptive"))

    print(f"\nheld-out target {target.name}: {len(target.members)} members x {cfg.episodes} episodes, "
          f"methods {', '.join(m.name for m in methods)}")
    episodes = []
    for method in methods:
        episodes += evaluate(graph, target, method.make_controller, method.name, int(cfg.episodes), int(cfg.seed),
                             cfg.nthread)
    report = write_report(episodes, out / "heldout", f"{graph.name} on {target.name}", np.random.default_rng(0))
    print(format_table(report["rows"]))
    print(f"report in {out / 'heldout' / 'report.md'}")
    residual = None
    if cfg.residual:
        from transfer.residual.demo import residual_demo, summary

        print("\nresidual dynamics: target logs (DC-motor torque-speed line + joint friction), fit, held-out error")

        actuators = Target.from_config(target_config(graph.name, "littledog_actuators"))
        residual = residual_demo(out / "residual", actuators, nthread=cfg.nthread)
        print(summary(residual))
    return {"robot": graph.name, "methods": [m.name for m in methods], "tour": tour, "training": trained,
            "sysid": identified, "residual": residual, **report}


def _train(cfg: DictConfig, run_dir: Path, extra: list[str]) -> dict:
    """A short training run (the `train` config, the demo's overrides, then extra) into run_dir."""

    from policies.train_job import train_run

    run_dir.mkdir(parents=True, exist_ok=True)
    overrides = [f"robot={cfg.robot.name}", f"time_budget_s={cfg.train_budget_s}", f"seed={cfg.seed}",
                 *cfg.train_overrides, *extra]
    train_cfg = compose("train", overrides)
    print(f"\ntraining a {cfg.robot.name} policy ({' '.join(extra)}) for {train_cfg.time_budget_s:g} s")
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(train_cfg, resolve=False))
    result = train_run(train_cfg, run_dir)
    (run_dir / "results.json").write_text(json.dumps(result, indent=2, default=float))
    return {k: result[k] for k in ("wall_time_s", "env_steps", "success_rate", "speed_cm_s", "time_to_walk_s")}
