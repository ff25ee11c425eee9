"""`s2r demo` (`make demo`): the main job on the shipped default.

    s2r demo                           # defaults: configs/demo.yaml
    s2r demo height_cm=6.4 episodes=20

1. A tour: the LittleDog trot over one board of each terrain class, all boards at once
   (one environment per board, `Sim` with a terrain list): speed, distance and falls
   per board, `boards.png`.
2. The learned methods (`methods`): `dr`, PPO with DR (`train_dr`) on the walk task;
   `sysid`, PPO under `dr=from_sysid` around the identification of step 3; `adaptive`,
   `s2r train adapt=rma` (a privileged teacher and the student that infers the latent
   from proprioceptive history); `perceptive`, `s2r train preset=perceptive_crawl_fast` on
   the faster crawl on the map (`perceptive_overrides`: the height scan, perception DR, the
   terrain curriculum, small joint offsets, the gait floors; 55 minutes on 2 cores). Their small checkpoints are shipped
   (`checkpoints/demo/<robot>/<method>`, each with the command, config, seed and code
   revision that made it); `retrain=true` (or a robot with none shipped) trains them here
   for fixed iteration counts, so the same seed gives the same policies on any machine,
   and writes the checkpoints to ship into `<run>/checkpoints`.
3. The sysid loop (`sysid: true`, `transfer.apps.sysid_demo`): the held-out robot recorded
   under the standing excitation (60 s with sensor noise) and its Params identified by
   `s2r sysid`; with `retrain=true` the `sysid` policy trains around this estimate.
4. The held-out evaluation: the trot and every trained policy on every member of `target`
   (littledog_b: unseen B boards at the LittleDog evaluation heights on a perturbed
   robot), `episodes` each, in one per-board table with 95% intervals; `report.md`.
5. Residual dynamics: target logs under a DC-motor torque–speed line plus joint friction
   (no Param models it), a gated residual fitted on them, and its one-step and 1 s
   open-loop error against the nominal simulator on held-out logs.
`results.json` holds the tour's `tour` rows, the evaluation's `rows` and the `seconds` of each phase.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from policies.deploy import from_run
from policies.shipping import made_by, ship_run
from robots.graph import load_robot
from transfer.apps.common import compose, hydra_app, target_config
from transfer.config_nodes import instantiate, parameter_set, set_values
from transfer.episodes import measured_mean, run_episode, summarize
from transfer.evaluate import evaluate
from transfer.files import provenance, write_json
from transfer.methods import Method
from transfer.plots import plot_boards
from transfer.report import format_table, write_report
from transfer.sim import Sim
from transfer.targets import Target
from transfer.terrain import TerrainSpec

log = logging.getLogger(__name__)
PROJECT_ROOT = Path(__file__).resolve().parents[2]
UNBOUNDED_S = 10**7
"""The trainings stop on iterations, not wall time, so a shipped policy is the same on any machine."""


@hydra_app("demo")
def main(cfg: DictConfig, out: Path) -> dict:
    phase = _Phases(5 if cfg.residual else 4)
    graph = load_robot(cfg.robot.name)
    phase("the trot tour over one board of each class")
    boards = [TerrainSpec(kind=k, height_cm=0.0 if k == "flat" else float(cfg.height_cm), seed=int(cfg.seed))
              for k in cfg.boards]
    sim = Sim(graph, num_envs=len(boards), terrain=boards, nthread=cfg.nthread, seed=int(cfg.seed))
    if parameter_set(cfg):  # set=: the robot of the tour, the trainings and the held-out members
        sim.apply(parameter_set(cfg))
    controller = instantiate(cfg.controller, graph=graph, model=sim.model)
    log.info("trotting over %d boards for %.0f s", len(boards), cfg.duration_s)
    ep = run_episode(sim, controller, float(cfg.duration_s))
    m = summarize(ep)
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

    target = Target.from_config(cfg.target).with_set(set_values(cfg))
    methods = [Method.from_controller_config(cfg.controller, "trot")]
    trained: dict = {}
    shipped = _shipped_dir(cfg, graph.name)
    use_shipped = not cfg.retrain and all((shipped / m / "policy.json").is_file() for m in _wanted(cfg))
    identified = None
    phase("system identification" if cfg.sysid and "sysid" in _wanted(cfg) else "no system identification")
    if cfg.sysid and "sysid" in _wanted(cfg):
        from transfer.apps.sysid_demo import summary as sysid_summary
        from transfer.apps.sysid_demo import sysid_demo

        print(f"the {target.name} robot recorded under the standing excitation")
        identified = sysid_demo(out / "sysid", graph.name, target.name, max_windows=cfg.sysid_windows,
                                nthread=cfg.nthread)
        print(sysid_summary(identified))
    runs = {
        "dr": (out / "policy", [f"dr={cfg.train_dr}", f"max_iterations={cfg.train_iterations}"]),
        "sysid": (out / "policy_sysid", ["dr=from_sysid", f"sysid_result={identified and identified['identified']}",
                                         f"max_iterations={cfg.train_iterations}"]),
        "adaptive": (out / "policy_adaptive", [
            f"dr={cfg.train_dr}", "adapt=rma", f"max_iterations={cfg.adapt_iterations}",
            f"adapt.student.iterations={cfg.adapt_student_iterations}", f"adapt.student.time_budget_s={UNBOUNDED_S}"]),
        # the preset's own settings (512 envs, its checks), stopped on iterations instead of its hour
        "perceptive": (out / "policy_perceptive", [*cfg.perceptive_overrides,
                                                   f"max_iterations={cfg.perceptive_iterations}"]),
    }
    own_settings = {"perceptive"}  # trainings that skip the demo's train_overrides
    phase("the learned methods: " + ("shipped checkpoints" if use_shipped else "training them"))
    if use_shipped:
        print(f"policies: shipped in {shipped} (made by `s2r demo retrain=true`; see made_by.json)")
    elif not cfg.retrain and _wanted(cfg):
        print(f"policies: none shipped for {graph.name} in {shipped}: training them here")
    for name in _wanted(cfg):
        run_dir, extra = runs[name]
        if use_shipped:
            info = made_by(shipped / name)
            trained[name] = {"shipped": str(shipped / name), "made_by": info.get("command"),
                             "commit": info.get("revision", {}).get("commit")}
            methods.append(from_run(shipped / name, target, name))
            continue
        trained[name] = _train(cfg, run_dir, extra, base=[] if name in own_settings else list(cfg.train_overrides))
        ship_run(run_dir, out / "checkpoints" / name,
                 {"command": "s2r demo retrain=true", "method": name, "seed": int(cfg.seed), "overrides": extra})
        methods.append(from_run(run_dir, target, name))
    if trained and not use_shipped:
        print(f"\nsmall checkpoints of these policies in {out / 'checkpoints'}; to ship them: "
              f"rm -r {shipped} && cp -r {out / 'checkpoints'} {shipped}")

    phase(f"the held-out evaluation on {target.name}")
    print(f"held-out target {target.name}: {len(target.members)} members x {cfg.episodes} episodes, "
          f"methods {', '.join(m.name for m in methods)}")
    episodes = []
    started = time.perf_counter()
    for k, method in enumerate(methods, 1):
        episodes += evaluate(graph, target, method.make_controller, method.name, int(cfg.episodes), int(cfg.seed),
                             cfg.nthread)
        spent = time.perf_counter() - started
        print(f"  {method.name}: done ({k}/{len(methods)} methods, {spent:.0f} s, "
              f"ETA {spent / k * (len(methods) - k):.0f} s)", flush=True)
    report = write_report(episodes, out / "heldout", f"{graph.name} on {target.name}", np.random.default_rng(0))
    print(format_table(report["rows"]))
    print(f"report in {out / 'heldout' / 'report.md'}")
    residual = None
    if cfg.residual:
        from transfer.residual.demo import residual_demo, summary

        phase("residual dynamics")
        print("residual dynamics: target logs (DC-motor torque-speed line + joint friction), fit, held-out error")

        actuators = Target.from_config(target_config(graph.name, "littledog_actuators"))
        residual = residual_demo(out / "residual", actuators, nthread=cfg.nthread)
        print(summary(residual))
    phase.done()
    return {"robot": graph.name, "methods": [m.name for m in methods], "tour": tour, "training": trained,
            "sysid": identified, "residual": residual, "seconds": phase.seconds, **report}


class _Phases:
    """Numbered phase headings with the elapsed time; `seconds` per phase for results.json."""

    def __init__(self, count: int):
        self.count, self.k, self.t0 = count, 0, time.perf_counter()
        self.seconds: dict[str, float] = {}
        self._name, self._start = "", self.t0

    def __call__(self, name: str) -> None:
        self._close()
        self.k += 1
        self._name, self._start = name, time.perf_counter()
        print(f"\n[{self.k}/{self.count}] {name} ({self._start - self.t0:.0f} s elapsed)", flush=True)

    def _close(self) -> None:
        if self._name:
            self.seconds[self._name] = time.perf_counter() - self._start

    def done(self) -> None:
        self._close()
        self.seconds["total"] = time.perf_counter() - self.t0
        print(f"\ndemo done in {self.seconds['total']:.0f} s", flush=True)


def _wanted(cfg: DictConfig) -> list[str]:
    """The learned methods of the held-out table, in order: `methods` of demo.yaml."""
    return [str(m) for m in cfg.methods if m != "sysid" or cfg.sysid]


def _shipped_dir(cfg: DictConfig, robot: str) -> Path:
    """Where robot's shipped demo policies lie (`checkpoints` relative to the project root)."""
    root = Path(cfg.checkpoints)
    return (root if root.is_absolute() else PROJECT_ROOT / root) / robot


def _train(cfg: DictConfig, run_dir: Path, extra: list[str], base: list[str]) -> dict:
    """A training run of fixed iterations (the `train` config, base overrides, then extra) into run_dir."""

    from policies.train_job import train_run

    run_dir.mkdir(parents=True, exist_ok=True)
    overrides = [f"robot={cfg.robot.name}", f"time_budget_s={UNBOUNDED_S}", f"seed={cfg.seed}",
                 *base, *extra]
    train_cfg = compose("train", overrides)
    train_cfg.set = cfg.get("set")
    print(f"\ntraining a {cfg.robot.name} policy ({' '.join(extra)}) for {train_cfg.max_iterations} iterations")
    write_json(run_dir / "provenance.json", provenance())
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(train_cfg, resolve=False))
    result = train_run(train_cfg, run_dir)
    (run_dir / "results.json").write_text(json.dumps(result, indent=2, default=float))
    return {k: result[k] for k in ("wall_time_s", "env_steps", "success_rate", "speed_cm_s", "time_to_walk_s")}
