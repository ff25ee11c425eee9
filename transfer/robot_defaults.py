"""Defaults for a robot without files of its own: its held-out target and its training DR, from LittleDog's.

    target = target_for(graph, littledog_b_config, littledog)    # the config of target=<robot>_b
    dr = dr_for(graph, littledog_dr_config, littledog)            # the config of dr=<robot>

LittleDog's configs are the templates (`configs/target/littledog_<suffix>.yaml` for
`target=<robot>_<suffix>`, `_b` by default; `configs/dr/littledog.yaml`), carried to the
robot with `transfer.scale.RobotScale`:

- target: the same boards (classes and seeds) geometrically scaled by the robot's length
  (heights, board size, obstacles; members named by their scaled heights), the same
  relative Param changes (`*0.85` stays), absolute values × their unit's factor (a delay
  stays; actuator overrides too: `frictionloss` × mass · length, `kind: dcmotor` as it is),
  the LittleDog base body's addresses renamed to the robot's base, the start
  perturbation × length, and speed and duration × sqrt(length) (the same Froude number,
  so crossing a board takes the same number of strides).
- DR: LittleDog's entries with its base body and leg links renamed to the robot's
  (every moving body that is not the base); sizes are set when the DR is built
  (`build_dr(..., scale=...)`), as for every DR config.

The caller (the command line) reads the templates and writes the results where Hydra
finds them; nothing here reads or composes a config.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from robots.graph import BodyGraph
from robots.params import KINDS, split_address
from transfer.scale import REFERENCE_ROBOT, RobotScale
from transfer.terrain import TerrainSpec

TEMPLATE_TARGET = "littledog_b"
TEMPLATE_DR = REFERENCE_ROBOT
ACTUATOR_UNITS = {"kp": ("actuator", "kp"), "kd": ("actuator", "kd"), "torque_limit_nm": ("actuator", "torque_limit"),
                  "armature": ("joint", "armature"), "damping": ("joint", "damping"),
                  "frictionloss": ("joint", "frictionloss")}
"""robot.yaml actuator fields a target may override -> the Param (kind, attr) whose unit they have."""


def target_for(graph: BodyGraph, template: dict[str, Any], template_graph: BodyGraph,
               scale: RobotScale | None = None) -> dict[str, Any]:
    """The `<robot>_<suffix>` target config of graph from template, LittleDog's `littledog_<suffix>`."""
    s = RobotScale.of(graph) if scale is None else scale
    k = s.length
    out = copy.deepcopy(template)
    suffix = str(template.get("name", TEMPLATE_TARGET)).removeprefix(f"{template_graph.name}_")
    out["name"] = f"{graph.name}_{suffix}"
    out["robot"] = graph.name
    names = _Names(template_graph, graph)
    out["set"] = {names.rename(a): _scaled_value(a, v, s) for a, v in (template.get("set") or {}).items()}
    if template.get("board_size_m") is not None:
        out["board_size_m"] = [round(k * v, 4) for v in template["board_size_m"]]
    for key in ("duration_s", "command_speed_cm_s"):
        if template.get(key) is not None:
            out[key] = round(float(template[key]) * s.speed, 3)
    if template.get("success_distance_m") is not None:
        out["success_distance_m"] = round(float(template["success_distance_m"]) * k, 4)
    pert = dict(template.get("perturbation") or {})
    for key in ("xy_m", "slide_m"):
        if key in pert:
            pert[key] = round(float(pert[key]) * k, 5)
    out["perturbation"] = pert
    if template.get("actuators"):
        out["actuators"] = _scaled_actuators(template["actuators"], s)
    members = {}
    for name, member in (template.get("members") or {}).items():
        member = copy.deepcopy(member or {})
        terrain = member.get("terrain")
        if terrain:
            h = round(float(terrain.get("height_cm", 0.0)) * k, 1)
            terrain.update(height_cm=h, scale=round(k, 6), resolution_m=round(0.02 * k, 5))
            if "size_m" in terrain or template.get("board_size_m") is None:  # a default-sized board too
                terrain["size_m"] = [round(k * v, 4) for v in terrain.get("size_m", TerrainSpec.size_m)]
            name = f"{terrain['kind']}_{h:.1f}" if re.fullmatch(r"[a-z]+_[0-9.]+", str(name)) else name
        if member.get("set"):
            member["set"] = {names.rename(a): _scaled_value(a, v, s) for a, v in member["set"].items()}
        if member.get("actuators"):
            member["actuators"] = _scaled_actuators(member["actuators"], s)
        members[name] = member
    out["members"] = members
    return out


def dr_for(graph: BodyGraph, template: dict[str, Any], template_graph: BodyGraph) -> dict[str, Any]:
    """The training DR config of graph, from template (LittleDog's DR config)."""
    base, ref_base = str(graph.meta.base_body), str(template_graph.meta.base_body)
    names = _Names(template_graph, graph)
    links = "|".join(b.name for b in graph.bodies if b.name != base and _moves(graph, b.name))
    ref_links = [b.name for b in template_graph.bodies if b.name != ref_base]
    out = {}
    for name, entry in template.items():
        entry = copy.deepcopy(entry)
        if isinstance(entry, dict):
            if isinstance(entry.get("param"), str):
                entry["param"] = names.rename(entry["param"])
            body = entry.get("body")
            if isinstance(body, str) and body:
                if body == ref_base:
                    entry["body"] = base
                elif ref_links and all(re.fullmatch(body, b) for b in ref_links):
                    entry["body"] = links  # the template's leg links: the robot's
        out[_rename_key(name, template_graph, graph)] = entry
    return out


def _moves(graph: BodyGraph, name: str) -> bool:
    return any(j.child == name for j in graph.joints)


class _Names:
    """The template robot's base and feet in an address, renamed to the robot's."""

    def __init__(self, template_graph: BodyGraph, graph: BodyGraph):
        self.base = (str(template_graph.meta.base_body), str(graph.meta.base_body))
        self.feet = (set(template_graph.meta.feet), "|".join(graph.meta.feet))
        self.others = {b.name for b in template_graph.bodies}  # names a feet regex must not match

    def rename(self, address: str) -> str:
        kind, regex, attr = split_address(address)
        if kind == "body" and regex == self.base[0]:
            return f"body/{self.base[1]}/{attr}"
        feet, mine = self.feet
        if kind == "geom" and regex and mine and _matches_exactly(regex, feet, self.others):
            return f"geom/{mine}/{attr}"
        return address


def _matches_exactly(regex: str, names: set[str], others: set[str]) -> bool:
    """regex names these and (among names like them) no other: `.*_foot` for LittleDog's four feet."""
    try:
        return all(re.fullmatch(regex, n) for n in names) and not any(re.fullmatch(regex, n) for n in others)
    except re.error:
        return False


def _rename_key(name: str, template_graph: BodyGraph, graph: BodyGraph) -> str:
    """trunk_mass -> base_mass: an entry named after the template's base names the robot's."""
    ref = str(template_graph.meta.base_body)
    return "base" + name[len(ref):] if name.startswith(ref + "_") else name


def _scaled_actuators(fields: dict[str, Any], s: RobotScale) -> dict[str, Any]:
    """Actuator overrides for the robot: numbers × their unit's factor (a delay, a kind stay)."""
    out = dict(fields)
    for key, value in fields.items():
        if key in ACTUATOR_UNITS and isinstance(value, (int, float)) and not isinstance(value, bool):
            kind, attr = ACTUATOR_UNITS[key]
            out[key] = round(float(value) * s.factor(KINDS[kind][attr].dims), 6)
    return out


def _scaled_value(address: str, value: Any, s: RobotScale) -> Any:
    """A target's Param value for the robot: relative ('*0.85', '+0.1') as it is, absolute × its unit's factor."""
    if isinstance(value, str):
        return value
    kind, _, attr = split_address(address)
    factor = s.factor(KINDS[kind][attr].dims)
    if factor == 1.0:
        return value
    if isinstance(value, list):
        return [round(v * factor, 6) for v in value]
    return round(float(value) * factor, 6)
