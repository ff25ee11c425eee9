"""`s2r target show NAME dr=...`: a target's members and values, and its coverage by a DR.

    s2r target show littledog_b dr=wide
    s2r target show hopper_heldout dr=none

Prints each member's board and the Params it sets (nominal -> target), then the
coverage diagnostic against the DR config (`transfer.coverage`): values outside the
training support, target effects the DR never varies, and a binned total-variation
estimate per randomized Param with bounds on the joint TV. `results.json` holds it all.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from robots.graph import load_robot
from robots.params import resolve
from transfer.apps.common import hydra_app
from transfer.coverage import coverage, member_models
from transfer.dr import build_dr
from transfer.scale import RobotScale
from transfer.targets import Target
from transfer.terrain import compile_world


def _fmt(v) -> str:
    flat = [float(x) for x in v.ravel()]
    return f"{flat[0]:.4g}" if len(flat) == 1 else "(" + ", ".join(f"{x:.4g}" for x in flat) + ")"


@hydra_app("target_show")
def main(cfg: DictConfig, out: Path) -> dict:
    target = Target.from_config(cfg.target)
    graph = load_robot(cfg.robot.name if target.robot is None else target.robot)
    nominal = compile_world(graph, None)
    dr = build_dr(cfg.dr, model=nominal, scale=RobotScale.of(graph))
    members = []
    print(f"target {target.name} ({graph.name}): {len(target.members)} members, {target.duration_s:g} s episodes")
    for member, model in zip(target.members, member_models(graph, target), strict=True):
        values = {}
        for address in member.values:
            p = resolve(address, nominal)
            values[address] = {n: [_fmt(a), _fmt(b)] for n, a, b in zip(p.names, p.nominal(nominal), p.nominal(model))}
        board = "flat" if member.terrain is None else f"{member.terrain.kind} {member.terrain.height_cm:g} cm seed {member.terrain.seed}"
        print(f"  {member.name:18s} {board}" + (f"  actuators {member.actuators}" if member.actuators else ""))
        for address, per in values.items():
            shown = list(per.items())
            name, (a, b) = shown[0]
            more = f" (+{len(shown) - 1} more)" if len(shown) > 1 else ""
            print(f"      {address:34s} {name}{more}: {a} -> {b}")
        members.append({"member": member.name, "board": board, "actuators": member.actuators, "values": values})
    cov = coverage(graph, target, dr)
    print(f"\ncoverage by dr={cfg.dr_name}: {len(dr.terms)} terms")
    for address, tv in cov.tv_per_param.items():
        print(f"  TV {tv:5.2f}  {address}")
    print(f"  joint TV between {cov.tv_bounds[0]:.2f} and {cov.tv_bounds[1]:.2f} (max and sum of the per-Param TVs)")
    print(f"outside the training support: {len(cov.outside)} value(s)")
    for who, address, element, value, (lo, hi) in cov.outside[:20]:
        print(f"  {who:18s} {address} [{element}] = {value:.4g} not in [{lo:.4g}, {hi:.4g}]")
    if len(cov.outside) > 20:
        print(f"  ... and {len(cov.outside) - 20} more (results.json)")
    print(f"never randomized by this DR: {len(cov.not_randomized)}")
    for who, what in cov.not_randomized[:20]:
        print(f"  {who:18s} {what}")
    return {
        "target": target.name, "robot": graph.name, "dr": cfg.dr_name, "members": members,
        "coverage": {
            "outside": [dict(zip(("member", "param", "element", "value", "support"), o)) for o in cov.outside],
            "not_randomized": [{"member": m, "what": w} for m, w in cov.not_randomized],
            "tv_per_param": cov.tv_per_param, "tv_joint_bounds": list(cov.tv_bounds),
        },
    }
