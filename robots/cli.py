"""`s2r robot ...`: list, show, check and import robots (plain flags, not Hydra).

    s2r robot list
    s2r robot show littledog [--json]
    s2r robot check littledog            # MuJoCo vs Pinocchio, limits; exit 1 on failure
    s2r robot add path/to/solo12.urdf --name solo12 [--feet FL_FOOT,...] [--dest DIR]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

import numpy as np

from robots.errors import UserError
from robots.graph import BodyGraph, load_robot
from robots.params import ATTRS, resolve
from robots.registry import SHIPPED_DIR, list_robots, user_dir

log = logging.getLogger(__name__)


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="s2r robot", description="inspect, check and import robots")
    sub = parser.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="shipped robots and those in the user robot directory")
    show = sub.add_parser("show", help="bodies, joints, actuators, feet and Params of a robot")
    show.add_argument("name")
    show.add_argument("--json", action="store_true", help="machine-readable, with nominal Param values")
    check = sub.add_parser("check", help="MuJoCo vs Pinocchio dynamics, joint and actuator limits")
    check.add_argument("name", metavar="NAME_OR_PATH")
    check.add_argument("--states", type=int, default=20)
    check.add_argument("--tol", type=float, default=1e-6)
    check.add_argument("--seed", type=int, default=0)
    add = sub.add_parser("add", help="import a URDF or MJCF into the user robot directory")
    add.add_argument("path")
    add.add_argument("--name", required=True)
    add.add_argument("--feet", default=None, help="comma-separated foot link or geom names")
    add.add_argument("--dest", default=None, help=f"user robot directory (default {user_dir()})")
    add.add_argument("--fixed-base", action="store_true", help="do not add a floating base")
    add.add_argument("--overwrite", action="store_true")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    {"list": _list, "show": _show, "check": _check, "add": _add}[args.cmd](args)


def _list(args) -> None:
    for name, path in list_robots().items():
        where = "shipped" if path.is_relative_to(SHIPPED_DIR) else f"user ({path.parent})"
        try:
            graph = load_robot(path)
            info = f"{len(graph.bodies)} bodies, {len(graph.actuated_joints)} actuated joints"
            desc = graph.meta.description
        except UserError as err:
            info, desc = f"BROKEN: {err}", ""
        print(f"{name:14s} {where:10s} {info}{'  ' + desc if desc else ''}")


def param_table(graph: BodyGraph) -> dict[str, float | list[float]]:
    """Every Param of the robot, by full address, with its nominal value."""
    model = graph.compile()
    addresses = [f"body/{b.name}/{a}" for b in graph.bodies for a in ATTRS["body"]]
    for j in graph.joints:
        if j.type in ("hinge", "slide"):
            jattrs = ATTRS["joint"] if j.range is not None else ATTRS["joint"][:-1]
            addresses += [f"joint/{j.name}/{a}" for a in jattrs]
    for b in graph.bodies:
        addresses += [f"geom/{g}/friction" for g in b.geoms if g and b.is_foot]
    for j in graph.actuated_joints:
        a = j.actuator
        assert a is not None
        attrs: list[str] = [x for x in ATTRS["actuator"] if a.kind != "motor" or x not in ("kp", "kd")]
        if a.kind != "dcmotor" and a.torque_limit_nm <= 0:
            attrs.remove("torque_limit")
        if max(a.max_delay_s, a.delay_s) <= 0:
            attrs.remove("delay")
        addresses += [f"actuator/{j.name}/{x}" for x in attrs]
    addresses += ["terrain/friction", "option/gravity", "option/timestep"]
    if graph.meta.ground.stiffness_n_m is not None:
        addresses += ["terrain/stiffness", "terrain/damping"]
    table: dict[str, float | list[float]] = {}
    for address in addresses:
        value = resolve(address, model).nominal(model)[0]
        table[address] = float(value[0]) if value.size == 1 else [float(v) for v in value]
    return table


def _show(args) -> None:
    graph = load_robot(args.name)
    params = param_table(graph)
    if args.json:
        out = {
            "name": graph.name,
            "model": str(graph.meta.model),
            "bodies": [b.__dict__ for b in graph.bodies],
            "joints": [{**j.__dict__, "actuator": j.actuator and j.actuator.__dict__} for j in graph.joints],
            "feet": list(graph.meta.feet),
            "timestep_s": graph.meta.timestep_s,
            "control_decimation": graph.meta.control_decimation,
            "params": params,
        }
        print(json.dumps(out, indent=2))
        return
    m = graph.meta
    total = sum(b.mass for b in graph.bodies)
    print(f"{graph.name}: {m.model.name}, {total:.3f} kg, dt {m.timestep_s * 1e3:g} ms, "
          f"control every {m.control_decimation} steps ({1 / m.control_dt_s:g} Hz)")
    print("bodies:")
    for b in graph.bodies:
        foot = "  [foot]" if b.is_foot else ""
        print(f"  {b.name:16s} <- {b.parent:14s} {b.mass:8.4f} kg  com {np.round(b.com, 4).tolist()}{foot}")
    print("joints:")
    for j in graph.joints:
        rng = "" if j.range is None else f" range [{j.range[0]:+.2f}, {j.range[1]:+.2f}]"
        act = ""
        if j.actuator is not None:
            a = j.actuator
            act = f"  {a.kind} kp {a.kp:g} kd {a.kd:g} |tau| <= {a.torque_limit_nm:g}"
        print(f"  {j.name:16s} {j.type:6s} {j.parent} -> {j.child}{rng}{act}")
    print(f"feet: {', '.join(m.feet) or 'none'}")
    print(f"params ({len(params)}):")
    for address, value in params.items():
        print(f"  {address:40s} {value}")


def _check(args) -> None:
    from robots.dynamics_check import check_dynamics, check_limits

    graph = load_robot(args.name)
    report = check_dynamics(graph.robot_spec(), args.states, rng=np.random.default_rng(args.seed))
    model = graph.compile()
    problems = check_limits(model, graph.nominal_qpos(model)) + graph.mass_problems()
    for line in report.summary_lines(args.tol):
        print(line)
    for p in problems:
        print(f"FAIL {p}")
    if not report.ok(args.tol):
        worst = max(report.mass_matrix_rel_error, report.bias_rel_error, report.mass_rel_error)
        raise UserError(f"{graph.name}: MuJoCo and Pinocchio disagree (relative error {worst:.2e} > {args.tol:g})")
    if problems:
        raise UserError(f"{graph.name}: {problems[0]}")
    print(f"{graph.name}: ok")


def _add(args) -> None:
    from pathlib import Path

    from robots.importer import import_robot

    feet = args.feet.split(",") if args.feet else None
    dest = Path(args.dest) if args.dest else None
    path = import_robot(Path(args.path), args.name, dest_root=dest, feet=feet,
                        floating=False if args.fixed_base else None, overwrite=args.overwrite)
    print(f"imported {args.name} into {path}; check it with `s2r robot check {args.name}`")


if __name__ == "__main__":
    main(sys.argv[1:])
