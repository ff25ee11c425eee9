"""The residual step of `make demo`: record target logs, fit, score on held-out ones (< 2 min).

    from transfer.residual.demo import residual_demo
    results = residual_demo(out_dir, target)  # target: littledog_actuators (its member dcmotor_friction)
    results["one_step_error"], results["open_loop_error_1s"], results["reduction_pct"]
    summary(results)                          # two lines for the demo's output

The caller composes the target (`make demo`: littledog_actuators) and passes it; the
member `dcmotor_friction` is a LittleDog whose actuators are DC motors (MuJoCo's torque–speed line)
with extra joint dry friction: effects no Param of the nominal simulator expresses. It
records `train_episodes` episodes of the standing multisine excitation (`s2r rollout
controller=excite`) for fitting and `heldout_episodes` with other seeds (Sim and
excitation phases) for scoring, fits the residual (`transfer.residual.pipeline`, one
Gauss–Newton label step: on this target as good as the CLI's two, in half the time)
against the nominal simulator and evaluates nominal vs sim + residual vs persistence. Writes
`residual_train.mcap`, `residual_heldout.mcap`, `residual.pt`, `residual_fit.json` and
the plots into `out`, and returns `evaluate_from_logs`'s results plus `fit` (the fit's
summary) and `seconds`. The command line equivalent:

    s2r rollout robot=littledog controller=excite target=littledog_actuators member=dcmotor_friction \\
        episodes=8 duration_s=10 out=train.mcap
    s2r rollout ... episodes=4 seed=1 controller.seed=1 out=heldout.mcap
    s2r residual fit robot=littledog logs=[train.mcap]
    s2r residual eval model=outputs/residual_fit/<run>/residual.pt logs=[heldout.mcap]
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np

from robots.graph import BodyGraph, load_robot
from transfer.targets import Target

log = logging.getLogger(__name__)

def record_logs(path: Path, graph: BodyGraph, target: Target, member: str, episodes: int, duration_s: float,
                seed: int, nthread: int | None = 1) -> Path:
    """`s2r rollout controller=excite` of one target member (flat ground), in process, to path."""
    from transfer.excitation import ExcitationController
    from transfer.logs import LogWriter
    from transfer.recorder import columns, episode_meta, record, with_touch_sensors
    from transfer.sim import Sim
    from transfer.targets import perturb_initial_state

    m = next(x for x in target.members if x.name == member)
    variant = with_touch_sensors(m.robot_variant(graph))
    sim = Sim(variant, episodes, nthread=nthread, seed=seed * 1000, reset_hooks=[perturb_initial_state(target.perturbation)])
    if m.values:
        sim.apply(m.pset)
    exc = ExcitationController(variant, sim.model, seed=seed)
    model = sim.model
    with LogWriter(path, view_hz=0.0) as writer:
        ids = []
        for e in range(episodes):
            meta = episode_meta(sim, variant, m.name, (), target.name, exc.label, seed, e)
            ids.append(writer.begin_episode(meta, {"member": m.name, "env": e, "base": "standing", "terrain": None},
                                            columns(model)))
        record(sim, exc, int(round(duration_s / sim.dt)), writer, ids, {"qpos_std": 0.0, "qvel_std": 0.0},
               np.random.default_rng([seed, 1]))
    return path


def residual_demo(out: Path, target: Target, kind: str = "mlp", train_episodes: int = 8, heldout_episodes: int = 4,
                  duration_s: float = 10.0, steps: int = 2000, seed: int = 0, nthread: int | None = 1) -> dict:
    """Record, fit and score (see module docstring); the results dict."""
    from transfer.residual.fit import TrainConfig
    from transfer.residual.pipeline import FitSettings, evaluate_from_logs, fit_from_logs
    from transfer.residual.plots import plot_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    member, graph = "dcmotor_friction", load_robot(str(target.robot or "littledog"))
    train = record_logs(out / "residual_train.mcap", graph, target, member, train_episodes, duration_s, seed, nthread)
    heldout = record_logs(out / "residual_heldout.mcap", graph, target, member, heldout_episodes, duration_s,
                          seed + 1, nthread)
    t1 = time.perf_counter()
    settings = FitSettings(kind=kind, train=TrainConfig(steps=steps, seed=seed), newton=1, nthread=nthread)
    model, report = fit_from_logs(graph, [train], settings)
    model.save(out / "residual.pt")
    report["training"].pop("history", None)
    (out / "residual_fit.json").write_text(json.dumps(report, indent=2) + "\n")
    t2 = time.perf_counter()
    results = evaluate_from_logs(graph, model, [heldout], nthread=nthread)
    plot_report(results["methods"], out)
    t3 = time.perf_counter()
    results["fit"] = {k: report[k] for k in ("kind", "episodes", "transitions", "labels", "training")}
    results["seconds"] = {"record": t1 - t0, "fit": t2 - t1, "eval": t3 - t2, "total": t3 - t0}
    log.info("residual demo: one-step %s, open loop 1 s %s (%.0f s)", results["one_step_error"],
             results["open_loop_error_1s"], t3 - t0)
    return results


def summary(results: dict) -> str:
    """The demo's two lines: nominal → sim + residual on the held-out logs, with reductions."""
    one, ol, red = results["one_step_error"], results["open_loop_error_1s"], results["reduction_pct"]
    return (f"residual Δ on held-out littledog_actuators/dcmotor_friction logs ({results['episodes']} episodes):\n"
            f"  one-step {one['nominal']:.4f} -> {one['residual']:.4f} rad/s ({-red['one_step']:+.0f}%), "
            f"open loop 1 s {ol['nominal']:.5f} -> {ol['residual']:.5f} rad ({-red['open_loop_1s']:+.0f}%), "
            f"persistence {one['persistence']:.4f} rad/s / {ol['persistence']:.4f} rad")
