"""`s2r dr show`: what a DR config randomizes on a robot, in absolute units.

    s2r dr show robot=littledog dr=wide
    s2r dr show robot=littledog dr=littledog dr.trunk_mass.high=1.3

Builds the `dr` config group's terms, checks them against the robot's compiled model
(unknown Params, negative values, delays past the history buffer are one-line errors)
and prints each term: its Param address, the elements it matches, distribution and mode,
the bounds as configured and in absolute units from the robot's nominal values (elements
with equal values share a line). Writes `results.json` with one entry per term and
`dr_samples.png`, a histogram of sampled values per Param (its first element).
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from robots.graph import load_robot
from robots.params import resolve
from transfer.apps.common import hydra_app
from transfer.dr import ParamTerm, build_dr
from transfer.scale import RobotScale
from transfer.terrain import compile_world

log = logging.getLogger(__name__)
_KIND_PLURAL = {"body": "bodies", "joint": "joints", "geom": "geoms", "actuator": "actuators",
                "terrain": "ground geom", "option": "option"}


@hydra_app("dr_show")
def main(cfg: DictConfig, out: Path) -> dict:
    graph = load_robot(cfg.robot.name)
    model = compile_world(graph)
    dr = build_dr(cfg.dr, model, RobotScale.of(graph))
    choice = HydraConfig.get().runtime.choices.get("dr", "?")
    print(f"{graph.name}, dr={choice}: {len(dr.terms)} term(s)" + ("" if dr.terms else " (no randomization)"))
    terms = {}
    for name, term in dr.terms.items():
        entry = describe(term, model, str(graph.meta.base_body))
        terms[name] = entry
        print(f"{name:20s} {_headline(entry)}")
        parts = list(entry.get("params", {}).values())
        for part in parts:
            lines = _param_lines(part)
            for line in lines[1:] if entry["type"] == "ParamTerm" else lines:
                print(f"    {line}")
    if dr.curriculum is not None:
        c = dr.curriculum
        which = "every term" if c.terms is None else ", ".join(c.terms)
        print(f"curriculum: width × {c.start:g} -> {c.end:g} over {c.steps} levels ({c.mode}) of {which}")
    marginals = dr.marginals(model)
    if marginals and cfg.plot:
        plot_samples(marginals, model, int(cfg.samples), int(cfg.seed), out / "dr_samples.png")
    return {"robot": graph.name, "dr": choice, "terms": terms,
            "curriculum": None if dr.curriculum is None else dataclasses.asdict(dr.curriculum)}


def describe(term: Any, model: mujoco.MjModel, base_body: str) -> dict[str, Any]:
    """A JSON-able description of a term; Param-writing terms list each Param's bounds."""
    fields = {f.name: getattr(term, f.name) for f in dataclasses.fields(term) if not f.name.startswith("_")}
    entry: dict[str, Any] = {"type": type(term).__name__, **fields}
    if hasattr(term, "marginals"):
        entry["params"] = {a: describe_param(m, model) for a, m in term.marginals(model).items()}
    if hasattr(term, "describe"):  # what a term adds about itself (Push: its body; boards: examples)
        entry.update(term.describe(model, base_body))
    return entry


def describe_param(term: ParamTerm, model: mujoco.MjModel) -> dict[str, Any]:
    """Address, matched elements, distribution, mode, relative and absolute bounds."""
    param = resolve(term.param, model)
    nominal = param.nominal(model)
    low_abs, high_abs = term.support(nominal)
    return {"param": term.param, "kind": param.kind, "attr": param.attr, "elements": list(param.names),
            "distribution": term.distribution, "mode": term.mode, "per_element": term.per_element,
            "low": term.low, "high": term.high, "nominal": nominal, "low_abs": low_abs, "high_abs": high_abs}


def _headline(entry: dict[str, Any]) -> str:
    kind = entry["type"]
    if kind == "ParamTerm":
        return f"ParamTerm     {_rel(entry['params'][entry['param']])}"
    if kind == "InertiaTerm":
        share = "per body" if entry["per_element"] else "one factor for all"
        return (f"InertiaTerm   body {entry['body']}: mass and inertia × {entry['distribution']} "
                f"[{entry['low']:g}, {entry['high']:g}], {share}")
    if kind == "Push":
        lo, hi = entry["interval_s"]
        return f"Push          {entry['impulse_n_s']:g} N·s on {entry['body']}, every {lo:g}-{hi:g} s, random heading"
    if kind == "GravityTilt":
        return f"GravityTilt   gravity tilted by up to {entry['max_deg']:g} deg, |g| kept"
    if kind == "ObservationNoise":
        return f"ObservationNoise  white std {entry['std']:g}, bias std {entry['bias_std']:g} per episode"
    if kind == "TerrainTerm":
        lo, hi = entry["heights_cm"]
        return (f"TerrainTerm   boards {', '.join(entry['classes'])}, {lo:g}-{hi:g} cm, "
                f"seeds {entry['seeds'][0]}-{entry['seeds'][1]} (drawn when the Sim is built)")
    return f"{kind:13s} {entry['summary']}" if "summary" in entry else kind


def _rel(p: dict[str, Any]) -> str:
    sign = {"scale": "×", "offset": "+", "absolute": "="}[p["mode"]]
    share = "" if p["per_element"] or len(p["elements"]) == 1 else ", one draw shared"
    n = len(p["elements"])
    what = _KIND_PLURAL[p["kind"]] if n > 1 else p["kind"]
    return (f"{p['param']}: {n} {what}, {p['mode']} {sign} {p['distribution']} "
            f"[{_fmt(p['low'])}, {_fmt(p['high'])}]{share}")


def _param_lines(p: dict[str, Any]) -> list[str]:
    """One line per group of elements with equal nominal and absolute bounds."""
    lines = [_rel(p)]
    groups: dict[tuple, list[str]] = {}
    for i, name in enumerate(p["elements"]):
        key = tuple(np.round(np.concatenate([p["nominal"][i], p["low_abs"][i], p["high_abs"][i]]), 12))
        groups.setdefault(key, []).append(name)
    for names in groups.values():
        i = p["elements"].index(names[0])
        label = ", ".join(names) if len(names) <= 4 else f"{names[0]} and {len(names) - 1} more"
        lines.append(f"    {label:38s} {_fmt(p['nominal'][i])} -> [{_fmt(p['low_abs'][i])}, {_fmt(p['high_abs'][i])}]")
    return lines


def _fmt(v: Any) -> str:
    a = np.asarray(v, float).ravel()
    return f"{a[0]:.4g}" if a.size == 1 else "(" + ", ".join(f"{x:.4g}" for x in a) + ")"


def plot_samples(marginals: dict[str, ParamTerm], model: mujoco.MjModel, count: int, seed: int, path: Path) -> None:
    """Histogram of `count` sampled absolute values of each Param's first element."""
    from matplotlib.figure import Figure  # no pyplot: the caller's backend is left as it is

    rng = np.random.default_rng(seed)
    ncols = min(4, len(marginals))
    nrows = -(-len(marginals) // ncols)
    fig = Figure(figsize=(3.2 * ncols, 2.4 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, (name, term) in zip(axes.ravel(), marginals.items()):
        param = resolve(term.param, model)
        values = term.sample(param.nominal(model), rng, count)[:, 0, :]
        for k in range(values.shape[1]):
            ax.hist(values[:, k], bins=40, alpha=0.6, label=f"[{k}]" if values.shape[1] > 1 else None)
        ax.axvline(param.nominal(model)[0, 0], color="k", lw=0.8, ls="--")
        ax.set_title(f"{name}\n{param.names[0]} {param.attr}", fontsize=8)
        ax.tick_params(labelsize=7)
        if values.shape[1] > 1:
            ax.legend(fontsize=6)
    for ax in axes.ravel()[len(marginals):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    log.info("samples in %s", path)

