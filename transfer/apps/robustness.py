"""`s2r robustness`: a perceptive policy's success against map offset and scan latency.

    s2r robustness run=outputs/train/P target=littledog_b                 # 0/1/2/4 cm, 0/20/40 ms
    s2r robustness 'runs={perceptive: P, blind: B}' map_offsets_cm=[0,2] latencies_ms=[0,40]

Every condition is the whole target (`transfer.evaluate`, `episodes` per member, the same
seeded episodes): the map displaced along the walking direction (+x, where a misplaced
step edge is stubbed) by each of `map_offsets_cm` with no latency, and the scan of each
of `latencies_ms` ago (rounded to whole control steps) with no offset; a member's own
map error is replaced. The condition without either error is evaluated once and is the
first point of both sweeps. Rows carry `sweep_param` (`map_offset_cm`, `scan_latency_ms`)
and `sweep_value`; the per-body report (`transfer.report`) goes into the run directory,
with `robustness_map_offset.png` and `robustness_latency.png` (success, 95 % Wilson band,
one line per method). results.json: `map_offset` and `latency`, per method and value, the
pooled success with its interval and the success per board class, and the report rows.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from robots.errors import UserError
from robots.graph import load_robot
from transfer import report_plots
from transfer.apps.common import hydra_app
from transfer.config_nodes import to_dict
from transfer.evaluate import evaluate
from transfer.report import write_report
from transfer.stats import wilson_interval
from transfer.targets import Target

log = logging.getLogger(__name__)
SWEEPS = {"map_offset": "map_offset_cm", "latency": "scan_latency_ms"}


def conditions(offsets_cm, latencies_ms) -> list[tuple[str, float, tuple, float]]:
    """(sweep, value, map_error, latency_s) of every condition; the error-free one once, first."""
    out = [("both", 0.0, (0.0, 0.0, 0.0, 0.0), 0.0)]
    out += [("map_offset", float(d), (float(d) / 100.0, 0.0, 0.0, 0.0), 0.0) for d in offsets_cm if float(d) != 0]
    out += [("latency", float(ms), (0.0, 0.0, 0.0, 0.0), float(ms) / 1000.0) for ms in latencies_ms if float(ms) != 0]
    return out


def _methods(cfg: DictConfig, target: Target):
    from policies.deploy import from_run, run_of_robot

    robot = str(cfg.robot.name)
    runs = dict(to_dict(cfg.runs))
    if cfg.run:
        runs.setdefault("policy", cfg.run)
    if not runs:
        raise UserError("nothing to evaluate: give run=DIR (a perceptive training run) or runs={name: DIR}")
    return [from_run(run_of_robot(Path(d), robot), target, name) for name, d in runs.items()]


def _tagged(rows: list[dict], sweep: str, value: float) -> list[dict]:
    param = SWEEPS[sweep]
    return [{**r, "target": f"{r['target']} {param}={value:g}", "sweep_param": param, "sweep_value": value}
            for r in rows]


def _curve(summary: list[dict], param: str) -> list[dict]:
    """Per method and value: pooled success with its interval, and per board class."""
    out = []
    rows = [r for r in summary if not r["pooled"] and r.get("sweep_param") == param]
    for method in dict.fromkeys(r["method"] for r in rows):
        for value in sorted({float(r["sweep_value"]) for r in rows if r["method"] == method}):
            mine = [r for r in rows if r["method"] == method and float(r["sweep_value"]) == value]
            s, n = sum(r["successes"] for r in mine), sum(r["episodes"] for r in mine)
            classes: dict[str, list[int]] = {}
            for r in mine:
                c = classes.setdefault(str(r.get("board")), [0, 0])
                c[0] += r["successes"]
                c[1] += r["episodes"]
            out.append({"method": method, "value": value, "successes": s, "episodes": n, "success_rate": s / n,
                        "success_ci": list(wilson_interval(s, n)),
                        "per_class": {k: a / b for k, (a, b) in classes.items()}})
    return out


@hydra_app("robustness")
def main(cfg: DictConfig, out: Path) -> dict:
    if cfg.get("torch_threads"):
        import torch

        torch.set_num_threads(cfg.torch_threads)
    graph = load_robot(cfg.robot.name)
    target = Target.from_config(cfg.target)
    methods = _methods(cfg, target)
    rows: list[dict] = []
    todo = conditions(cfg.map_offsets_cm, cfg.latencies_ms)
    for i, (sweep, value, error, latency) in enumerate(todo):
        cond = target.with_perception(map_error=error, scan_latency_s=latency)
        for method in methods:
            log.info("[%d/%d] %s: map offset %.3g cm, latency %.3g ms", i + 1, len(todo), method.name,
                     100 * error[0], 1000 * latency)
            got = evaluate(graph, cond, method.make_controller, method.name, cfg.episodes, cfg.seed, cfg.nthread)
            for s in (SWEEPS if sweep == "both" else (sweep,)):
                rows += _tagged(got, s, value)
    report = write_report(rows, out, f"{graph.name} on {target.name}: robustness", np.random.default_rng(cfg.seed))
    summary = report["rows"]
    curves = {sweep: _curve(summary, param) for sweep, param in SWEEPS.items()}
    for sweep, param in SWEEPS.items():
        report_plots.plot_robustness(summary, out / f"robustness_{sweep}.png", param=param)
        for c in curves[sweep]:
            print(f"{c['method']:>12s}  {param} {c['value']:5.3g}: success {c['success_rate']:6.1%} "
                  f"[{c['success_ci'][0]:.1%}, {c['success_ci'][1]:.1%}] of {c['episodes']}")
    return {"robot": graph.name, "target": target.name, "episodes": cfg.episodes,
            "methods": [m.name for m in methods], **curves, "rows": report["rows"]}
