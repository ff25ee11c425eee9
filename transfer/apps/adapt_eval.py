"""`s2r adapt eval`: adaptive vs DR-only vs sysid vs oracle vs no DR on held-out targets, per body.

    s2r adapt eval run=outputs/adapt/rma dr_run=outputs/adapt/dr none_run=outputs/adapt/none
    s2r adapt eval run=... dr_run=... sysid_run=outputs/train/<dr=from_sysid run>   # all four transfer methods
    s2r adapt eval run=... targets=[littledog_extrap] episodes=20 latency.episodes=32

Methods (the per-body table's names): `adaptive` the student of `s2r train adapt=rma`
(`run`, proprioception and its history only), `oracle` its teacher told each member's
true Params (`run/teacher`, `transfer.adapt.oracle`), `dr` a DR-only policy (`dr_run`),
`sysid` a policy trained under the DR around an identification of the held-out robot
(`sysid_run`: `s2r train dr=from_sysid sysid_result=...`) and `none` a policy trained
without DR (`none_run`); a method whose run is not given is left out. Every member of
every target is evaluated as a one-member target (the oracle needs the member's Params), with the same seeded episodes for every method
(`seed · 1000 + member index`, so the episodes differ from `s2r eval`'s).

Each target gets the report of `transfer.report` (`<target>/report.md`): per member and
pooled, success (95 % Wilson), speed and return (95 % bootstrap) per method, and the
pairwise tests (Fisher on success, permutation on speed and return, Holm-adjusted); the
console and `adaptation.md` show the pooled tests involving `adaptive`.

The online estimator (`calibration`): coverage of its 95 % intervals at
`calibration.at_s`, on fresh draws of the run's training DR and on every target member.
The intervals open past the training support they reach, and open the intervals of the
Params whose errors correlate with that one's (|r| >= `calibration.coupled`, measured on
`correlation_episodes` other training-DR draws; `estimates.intervals`).
Latency (`latency`): from the nominal robot, each jump's ParameterSet is applied at
`jump_s`; the settling time of the jumped Param's estimate and of the latent ẑ
(`transfer.adapt.estimates.settling`), over the episodes that did not fall.

`set={addr: value}` goes on top of every target member's Params (the oracle is told them),
is pinned after the training DR's draws of the calibration episodes, and is the robot the
latency episodes start from (a jump's own entries then win over it).

results.json: `pooled` (per target and method), `tests` (every pairwise test, per member
and pooled), `calibration` and `latency`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError
from robots.graph import load_robot
from transfer.adapt import estimates
from transfer.adapt.oracle import Oracle
from transfer.apps.common import hydra_app, target_config
from transfer.config_nodes import parameter_set, set_values
from transfer.evaluate import evaluate
from transfer.parameter_set import ParameterSet, overlay
from transfer.report import format_pairwise, format_table, write_report
from transfer.sim import Sim, pinned
from transfer.targets import Perturbation, Target, perturb_initial_state

log = logging.getLogger(__name__)
METHODS = ("adaptive", "dr", "sysid", "oracle", "none")


@hydra_app("adapt_eval")
def main(cfg: DictConfig, out: Path) -> dict:

    from policies.deploy import from_run

    torch.set_num_threads(cfg.torch_threads)
    if not cfg.run:
        raise UserError("s2r adapt eval needs run=DIR, a run of `s2r train adapt=rma`")
    run = Path(cfg.run)
    graph = load_robot(cfg.robot.name)
    oracle = Oracle.load(run / "teacher")
    result: dict = {"robot": graph.name, "targets": list(cfg.targets), "episodes": cfg.episodes,
                    "set": set_values(cfg)}
    pooled, tests = [], []
    rng = np.random.default_rng(cfg.seed)
    for name in cfg.targets:
        target = Target.from_config(target_config(graph.name, name)).with_set(set_values(cfg))
        command = (target.command_speed_cm_s / 100.0, 0.0)
        runs = {"adaptive": run, "dr": cfg.dr_run, "sysid": cfg.sysid_run, "none": cfg.none_run}
        policies = {m: from_run(Path(r), target).make_controller for m, r in runs.items() if r}
        target_rows = []
        for k, member in enumerate(target.members):
            one = dataclasses.replace(target, members=(member,))
            makers = {**policies, "oracle": oracle.factory(member.pset, command)}
            for method in METHODS:
                if method in makers:
                    target_rows += evaluate(graph, one, makers[method], method, cfg.episodes,
                                            cfg.seed * 1000 + k, cfg.nthread)
        report = write_report(target_rows, out / name, f"{graph.name} on {name}: adaptation", rng)
        pooled += [r for r in report["rows"] if r["pooled"]]
        tests += report["pairwise"]
        log.info("\n%s\n%s", format_table(report["rows"]), format_pairwise(report["pairwise"], method="adaptive"))
    result.update(pooled=pooled, tests=tests)
    result["calibration"] = _calibration(cfg, graph, run, out)
    result["latency"] = _latency(cfg, graph, run)
    (out / "adaptation.md").write_text(format_pairwise(tests, method="adaptive") + "\n\n" + format_estimator(result) + "\n")
    log.info("\n%s", format_estimator(result))
    return result


def format_estimator(result: dict) -> str:
    lines = ["online estimator: coverage of the 95 % intervals, open past the training support they reach and "
             "coupled through the estimator's error correlations (without coupling; plain μ ± 1.96 σ; share of "
             "open intervals; episodes)"]
    corr = result["calibration"].get("error_correlation", {})
    if corr:
        pairs = ", ".join(f"{a}~{b} {r:+.2f}" for a, b, r in corr["coupled"]) or "none"
        lines.append(f"  coupled (|r| >= {corr['threshold']:g}): {pairs}")
    for source, c in result["calibration"].items():
        if source == "error_correlation":
            continue
        per = "  ".join(f"{k} {100 * v['coverage']:.0f}%" for k, v in c["per_param"].items())
        cov = "-" if c["coverage"] is None else f"{100 * c['coverage']:.1f}%"
        gauss = "-" if c.get("coverage_gaussian") is None else f"{100 * c['coverage_gaussian']:.1f}%"
        if c.get("coverage_uncoupled") is not None:
            gauss = f"{100 * c['coverage_uncoupled']:.1f}%; {gauss}"
        opened = "-" if c.get("open_intervals") is None else f"{100 * c['open_intervals']:.0f}% open"
        lines.append(f"  {source:22s} {cov:>6s} ({gauss}; {opened}; {c['episodes']} ep)   {per}")
    lines.append("adaptation latency after a mid-episode jump (median settling time of the estimate / of ẑ)")
    for name, lat in result["latency"].items():
        if "error" in lat:
            lines.append(f"  {name:12s} {lat['param']:14s} {lat['error']}")
            continue
        e, z = lat["estimate"], lat["latent"]
        lines.append(f"  {name:12s} {lat['param']:14s} truth step {lat['truth_step']:+.2f}, estimate step "
                     f"{lat['estimate_step']:+.2f}: {_s(e['settle_s_median'])} ({e['followed']}/{e['episodes']} followed)"
                     f" / ẑ {_s(z['settle_s_median'])}")
    return "\n".join(lines)


def _s(v) -> str:
    return "-" if v is None else f"{v:.2f} s"


def _student(run: Path):
    from policies.controller import PolicyController, load_actor
    from policies.deploy import task_of

    actor, info = load_actor(run)
    return actor, info, lambda g, m, cmd: PolicyController(g, m, actor, task_of(info), cmd, int(info["history_len"]))


def _calibration(cfg: DictConfig, graph, run: Path, out: Path) -> dict:

    from transfer.dr import build_dr
    from transfer.privileged import PrivilegedParams
    from transfer.scale import RobotScale

    actor, info, make = _student(run)
    layout = PrivilegedParams.from_json(info["privileged"])
    c = cfg.calibration
    res = {}
    dr = build_dr(OmegaConf.load(run / "config.yaml").dr, scale=RobotScale.of(graph))
    pset = parameter_set(cfg)
    pin = [pinned(pset)] if pset else []

    def dr_trace(episodes: int, seed: int):
        sim = Sim(graph, episodes, seed=seed, step_hooks=dr.step_hooks(),
                  reset_hooks=[*dr.reset_hooks(), *pin, perturb_initial_state(Perturbation())])
        return estimates.estimate_trace(sim, make(graph, sim.model, (0.10, 0.0)), actor, float(c.duration_s)), sim

    # the estimator's error correlations, on training-DR episodes of their own
    trace, sim = dr_trace(int(c.correlation_episodes), cfg.seed + 555)
    corr = estimates.error_correlation(trace, layout.observe(sim), float(c.at_s))
    coupling = estimates.coupling_signs(corr, float(c.coupled))
    res["error_correlation"] = {"labels": layout.labels, "matrix": corr.round(3).tolist(), "threshold": float(c.coupled),
                                "coupled": [[layout.labels[i], layout.labels[j], float(corr[i, j])]
                                            for i, j in zip(*np.nonzero(np.triu(coupling)))]}
    trace, sim = dr_trace(int(c.dr_episodes), cfg.seed + 777)
    res["training DR (fresh)"] = estimates.calibration(trace, layout.observe(sim), float(c.at_s), layout.labels, 1.0,
                                                       coupling)
    for name in cfg.targets:
        target = Target.from_config(target_config(graph.name, name)).with_set(set_values(cfg))
        cover = []
        for k, member in enumerate(target.members):
            variant = member.robot_variant(graph)
            sim = Sim(variant, int(c.member_episodes), terrain=member.terrain, seed=cfg.seed * 1000 + k,
                      reset_hooks=[perturb_initial_state(target.perturbation)])
            if member.values:
                sim.apply(member.pset)
            trace = estimates.estimate_trace(sim, make(variant, sim.model, (target.command_speed_cm_s / 100, 0.0)),
                                             actor, float(c.duration_s))
            cover.append(estimates.calibration(trace, layout.of_parameter_set(sim.model, member.pset),
                                               float(c.at_s), layout.labels, 1.0, coupling))
        res[name] = _merge(cover, layout.labels)
    (out / "calibration.json").write_text(json.dumps(res, indent=1))
    return res


def _merge(parts: list[dict], labels: list[str]) -> dict:
    n = sum(p["episodes"] for p in parts)
    w = [p["episodes"] / max(n, 1) for p in parts]
    per = {lab: {key: float(sum(wi * p["per_param"][lab][key] for wi, p in zip(w, parts) if p["per_param"]))
                 for key in ("coverage", "coverage_gaussian", "mean_std")} for lab in labels}

    def pooled(key: str) -> float | None:
        return sum(wi * p[key] for wi, p in zip(w, parts) if p[key] is not None) if n else None

    return {"episodes": n, "coverage": pooled("coverage"), "coverage_gaussian": pooled("coverage_gaussian"),
            "coverage_uncoupled": pooled("coverage_uncoupled"), "open_intervals": pooled("open_intervals"),
            "per_param": per, "members": parts}


def _latency(cfg: DictConfig, graph, run: Path) -> dict:
    from transfer.privileged import PrivilegedParams

    actor, info, make = _student(run)
    layout = PrivilegedParams.from_json(info["privileged"])
    c = cfg.latency
    out: dict[str, dict] = {}
    jumps = OmegaConf.to_container(c.jumps, resolve=True)
    assert isinstance(jumps, dict)
    start = set_values(cfg)  # set=: the robot before the jump
    for name, raw in jumps.items():
        pset = ParameterSet.from_dict(raw, name=str(name))
        sim = Sim(graph, int(c.episodes), seed=cfg.seed + 4242, reset_hooks=[perturb_initial_state(Perturbation())])
        if start:
            sim.apply(ParameterSet.from_dict(start, name="set"))
        before = layout.of_parameter_set(sim.model, ParameterSet.from_dict(start, name="set"))
        after = layout.of_parameter_set(sim.model, ParameterSet.from_dict(overlay(start, raw), name=str(name)))
        k = int(np.argmax(np.abs(after - before)))
        jump_step = int(round(float(c.jump_s) / sim.dt))
        trace = estimates.estimate_trace(sim, make(graph, sim.model, (0.10, 0.0)), actor, float(c.duration_s),
                                         {jump_step: pset})
        ok = trace.alive[-1]
        if not ok.any():
            out[str(name)] = {"param": layout.labels[k], "error": "every episode fell"}
            continue
        est = trace.mean[:, ok, k]
        w = max(1, int(round(0.5 / sim.dt)))
        out[str(name)] = {
            "param": layout.labels[k], "truth_step": float(after[k] - before[k]),
            "estimate_step": float(est[-w:].mean() - est[jump_step - w : jump_step].mean()),
            "estimate": estimates.settling(est, trace.time_s, float(c.jump_s)),
            "latent": estimates.settling(trace.latent[:, ok], trace.time_s, float(c.jump_s)),
        }
    return out
