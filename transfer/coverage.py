"""How far a held-out target lies from a training distribution: support and TV distance.

    cov = coverage(graph, target, dr)       # dr = transfer.dr.build_dr(cfg.dr)
    cov.outside          # [(member, address, element, value, (low, high))] outside the support
    cov.not_randomized   # target Params/effects that the DR never varies
    cov.tv_per_param     # {address: binned TV between DR and the target's members}
    cov.tv_bounds        # (max_i TV_i, min(1, sum_i TV_i)): bounds on the joint TV

Each member is compiled (its robot variant and board) and its Params applied, then every
Param the DR randomizes is read back from the member's model, so regexes need not
match between the two configs. The joint total-variation distance between two product
distributions lies between the largest per-Param TV and their sum; the target is the
empirical distribution of its members. TV over bins (`ParamTerm.tv_distance`) is an
estimate: a point target inside the support still has TV < 1 only through binning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robots.graph import BodyGraph
from robots.params import resolve
from transfer.targets import Target
from transfer.terrain import compile_world


@dataclass(frozen=True)
class Coverage:
    outside: list[tuple[str, str, str, float, tuple[float, float]]] = field(default_factory=list)
    not_randomized: list[tuple[str, str]] = field(default_factory=list)
    tv_per_param: dict[str, float] = field(default_factory=dict)
    tv_bounds: tuple[float, float] = (0.0, 0.0)


def member_models(graph: BodyGraph, target: Target) -> list[mujoco.MjModel]:
    """Each member's compiled model with its Params written in (as the Sim would)."""
    from transfer.evaluate import member_model

    return [member_model(member.robot_variant(graph), member) for member in target.members]


def coverage(graph: BodyGraph, target: Target, dr) -> Coverage:
    nominal_model = compile_world(graph, None)
    models = member_models(graph, target)
    marginals = dr.marginals(nominal_model)
    outside, tv = [], {}
    covered: set[tuple[str, str]] = set()
    for key, term in marginals.items():
        address = term.param  # keys are DR entry names; the term knows its address
        param = resolve(address, nominal_model)
        covered |= {(param.kind, n) for n in param.names}
        nominal = param.nominal(nominal_model)
        values = np.stack([resolve(address, m).nominal(m) for m in models])  # (members, n, w)
        low, high = term.support(nominal)
        tol = 1e-9 * (1 + np.abs(nominal))
        for k, member in enumerate(target.members):
            bad = (values[k] < low - tol) | (values[k] > high + tol)
            for e, c in zip(*np.nonzero(bad)):
                outside.append((member.name, address, param.names[e], float(values[k, e, c]),
                                (float(low[e, c]), float(high[e, c]))))
        tv[f"{key} ({address})" if key != address else address] = float(np.max(term.tv_distance(nominal, values)))
    not_randomized = []
    for member in target.members:
        if member.actuators:
            not_randomized.append((member.name, f"actuators {member.actuators} (a different actuator model)"))
        for address in member.values:
            p = resolve(address, nominal_model)
            if not all((p.kind, n) in covered for n in p.names):
                not_randomized.append((member.name, address))
    values_tv = list(tv.values())
    bounds = (max(values_tv, default=0.0), min(1.0, float(sum(values_tv))))
    return Coverage(outside, sorted(set(not_randomized)), tv, bounds)
