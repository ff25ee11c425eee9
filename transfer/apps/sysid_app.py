"""`s2r sysid`: identify Params from logs, with intervals, flags and a DR around them.

    s2r sysid robot=littledog logs=[target.mcap] \\
        params=[joint/.*/damping,joint/.*/frictionloss,joint/.*/armature,actuator/.*/kp,actuator/.*/delay,body/trunk/mass,geom/.*_foot/friction]
    s2r sysid robot=littledog logs=[hung.mcap] params=[joint/.*/armature,joint/.*/damping] method=regressor
    s2r dr show dr=from_sysid sysid_result=outputs/sysid/<run>/identified.yaml

Reads the logs (`transfer.logs.read_log`), checks them and the Params against the robot
(`sysid.problem.build_problem`: a log of another robot, a missing signal, a Param that
names nothing are one-line errors), fits with `method`:

- trajectory: window replays matched to the logs through mujoco.sysid
  (`sysid.methods.trajectory`; delays searched over whole physics steps);
- delay: only the delay Params, the others nominal (`sysid.methods.delay`);
- regressor: Pinocchio's torque regressor, for logs of the robot hung from its base
  with actuator_force (`sysid.methods.regressor`): base parameters, consistency;
- all: the regressor where the logs allow it (its identified values start the
  trajectory fit, its report is kept), then trajectory matching of every Param.

`set={addr: value}` is written into the model the windows replay in before the fit
(`build_problem(values=...)`): the nominal a fitted Param starts from, and the value of
every Param not fitted; `results.json` records it (`set`) as that model holds it.

Prints one line per Param (estimate, 95 % interval, truth and error when the logs record
the values in force, identifiable); a Param the logs cannot determine is printed as
"not identified" with the reason, never as a number. Writes `identified.yaml` (the
estimate), `dr.yaml` (the DR config centred on it, as `dr=from_sysid` builds it),
`report.md` and a self-contained `report.html` (the table above and a plot, `sysid.report`),
`sysid_report/report.html` (mujoco.sysid's report on a few windows, with `report=true`)
and `results.json`: `runtime_s` and, per Param address, `estimate`, `ci`,
`identifiable` and `truth` when known.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, check_keys
from transfer.apps.common import hydra_app
from transfer.config_nodes import parameter_set

log = logging.getLogger(__name__)
METHODS = ("trajectory", "delay", "regressor", "all")


@hydra_app("sysid")
def main(cfg: DictConfig, out: Path) -> dict:
    from robots.graph import load_robot
    from sysid.backend import mujoco_sysid
    from sysid.problem import Noise, build_problem

    t0 = time.perf_counter()
    mujoco_sysid()  # a one-line error naming the extra, before any work
    method = str(cfg.method)
    if method not in METHODS:
        from robots.errors import did_you_mean

        raise UserError(f"method={method}: unknown{did_you_mean(method, METHODS)}; methods: {', '.join(METHODS)}")
    graph = load_robot(cfg.robot.name)
    needs = ["actuator_force"] if method == "regressor" else []
    episodes = read_logs(list(cfg.logs or []), graph.name, needs)
    params = [str(p) for p in (cfg.params or [])]
    bounds = _mapping(cfg.get("bounds"), "bounds")
    noise_cfg = _mapping(cfg.get("noise"), "noise")
    check_keys(noise_cfg, [f.name for f in dataclasses.fields(Noise)], "noise")
    noise = Noise(**noise_cfg)
    pset = parameter_set(cfg)  # set=: written into the replay model, the nominal the fit starts from
    problem = build_problem(graph, episodes, params, cfg.window_s, bounds, noise, cfg.max_windows, needs, pset)
    rng = np.random.default_rng(cfg.seed)
    estimate = fit(problem, method, cfg, rng)
    runtime = time.perf_counter() - t0
    print(table(estimate, problem.duration_s, runtime))
    estimate.to_yaml(out / "identified.yaml")
    to_dr = _mapping(cfg.get("to_dr"), "to_dr")
    check_keys(to_dr, ["width", "floor", "unidentified"], "to_dr")
    (out / "dr.yaml").write_text(yaml.safe_dump(estimate.to_dr(**to_dr), sort_keys=False))
    if cfg.get("report") and method != "regressor":
        _report(problem, estimate, out, cfg)
    from sysid.report import write_summary

    write_summary(estimate, out, runtime, problem.duration_s)
    log.info("identified values in %s; DR: dr=from_sysid sysid_result=%s", out / "identified.yaml",
             out / "identified.yaml")
    return {**results(estimate, runtime, problem.duration_s), "set": _in_model(pset, problem.model)}


def _in_model(pset, model) -> dict:
    """{address: values} of pset's Params as the replay model holds them."""
    from robots.params import resolve

    return {address: resolve(address, model).nominal(model).tolist() for address in pset.values}


def _mapping(node, name: str) -> dict:
    """A config mapping as a plain dict ({} for null); UserError naming the key otherwise."""
    if node is None:
        return {}
    raw = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    if not isinstance(raw, dict):
        raise UserError(f"{name}={raw!r} is not a mapping; e.g. {name}={{key: value}}")
    return {str(k): v for k, v in raw.items()}


def read_logs(paths: list[str], robot: str, needs: list[str]) -> list:
    """Episodes of every log, through transfer.logs (the only log reader)."""
    if not paths:
        raise UserError("no logs given; logs=[target.mcap, ...] (recorded by s2r rollout)")
    for i, p in enumerate(paths):
        if not Path(p).is_file():
            raise UserError(f"logs[{i}]={p}: no such file")
    try:
        from transfer.logs import read_log
    except ImportError:
        raise UserError("reading logs needs transfer.logs (s2r rollout's reader), which this checkout lacks") from None
    episodes = []
    for p in paths:
        contents = read_log(p, robot=robot, require=needs, signals=["actuator_force"])
        episodes.extend(contents.episodes)
        boards = sorted({str(t.get("kind")) for t in (i.recording.get("terrain") for i in contents.info)
                         if isinstance(t, dict) and t.get("kind") not in (None, "flat")})
        if boards:
            log.warning("%s was recorded on %s board(s); sysid replays it on the robot's flat floor, so contacts "
                        "will not match (record with `s2r rollout ... floor=flat`)", p, ", ".join(boards))
    if not episodes:
        raise UserError(f"the logs {paths} hold no episodes")
    return episodes


def fit(problem, method: str, cfg: DictConfig, rng: np.random.Generator):
    """Run the method(s) on the problem; an Estimate."""
    from sysid.methods.delay import estimate_delay
    from sysid.methods.regressor import SUPPORTED, fit_regressor
    from sysid.methods.trajectory import fit_trajectory

    nthread = None if cfg.get("nthread") is None else int(cfg.nthread)
    rel_ci = float(cfg.rel_ci)
    if method == "delay":
        return estimate_delay(problem, rng, nthread)
    if method == "regressor":
        return fit_regressor(problem, rng, rel_ci=rel_ci)
    start, first = {}, None
    if method == "all" and problem.fixed_base and all("actuator_force" in ep.signals for ep in problem.episodes):
        inertial = tuple(p for p in problem.params if p.param.attr in SUPPORTED.get(p.param.kind, ()))
        if inertial:
            first = fit_regressor(dataclasses.replace(problem, params=inertial), rng, rel_ci=rel_ci)
            start = {a: p.value for a, p in first.params.items()
                     if p.identifiable and problem.param(a).lower <= p.value <= problem.param(a).upper}
    est = fit_trajectory(problem, rng, int(cfg.max_iters), nthread, rel_ci, start, int(cfg.rounds))
    if first is not None:  # keep the regressor's base parameters and consistency check
        est = dataclasses.replace(est, report={**est.report, "regressor": first.report.get("regressor")})
    return est


def table(estimate, data_s: float, runtime_s: float) -> str:
    """The printed result: one line per Param."""
    head = f"{'Param':28s} {'estimate':>12s} {'95% interval':>26s} {'truth':>10s} {'error':>8s}  identifiable"
    lines = [f"{estimate.robot}: {len(estimate.params)} Param(s) from {data_s:.4g} s of logs in {runtime_s:.1f} s", head]
    for address, p in estimate.params.items():
        truth = "" if p.truth is None else f"{p.truth:.4g}"
        if p.identifiable:
            value, ci = f"{p.value:.4g}", f"[{p.ci[0]:.4g}, {p.ci[1]:.4g}]"
            err = "" if p.error_pct is None else f"{p.error_pct:.2f}%"
            flag = "yes"
        else:
            value, ci, err = "not identified", f"(prior {p.prior[0]:.3g}..{p.prior[1]:.3g})", ""
            flag = f"no: {p.note}"
        lines.append(f"{address:28s} {value:>12s} {ci:>26s} {truth:>10s} {err:>8s}  {flag}")
    if estimate.report.get("misfit"):
        lines.append(f"verdict: {estimate.report['verdict']}")
    return "\n".join(lines)


def results(estimate, runtime_s: float, data_s: float) -> dict:
    """results.json: runtime and, per address, estimate, ci, identifiable, truth when known."""
    params = {}
    for address, p in estimate.params.items():
        entry = {"estimate": p.value, "ci": list(p.ci), "identifiable": p.identifiable, "note": p.note,
                 "shared": p.shared, "method": p.method}
        if p.truth is not None:
            entry["truth"] = p.truth
            entry["error_pct"] = p.error_pct
            entry["ci_contains_truth"] = p.covers_truth()
        params[address] = entry
    report = {k: v for k, v in estimate.report.items() if k not in ("rounds", "delay")}
    verdict = "misfit" if estimate.report.get("misfit") else "fit"
    return {"robot": estimate.robot, "runtime_s": runtime_s, "data_s": data_s, "verdict": verdict,
            "misfit": bool(estimate.report.get("misfit")), "params": params, "report": report}


def _report(problem, estimate, out: Path, cfg: DictConfig) -> None:
    """mujoco.sysid's HTML report on a few windows; a failure there is logged, not fatal."""
    from sysid.report import sysid_report

    try:
        path = sysid_report(problem, estimate, out / "sysid_report")
        log.info("mujoco.sysid report in %s", path)
    except Exception as err:  # the report is a convenience: never lose the estimate over it
        log.warning("mujoco.sysid report failed (%s: %s); the estimate is in identified.yaml", type(err).__name__, err)
