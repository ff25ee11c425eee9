"""Targets: named held-out parameter sets that stand in for the real robot.

    target = Target.from_config(cfg.target)        # configs/target/littledog_b.yaml
    for member in target.members:                 # e.g. rocks_6.4: a board + Params
        graph = member.robot_variant(load_robot(target.robot))
        member.terrain, member.pset

A target is a small family of members. Each member is a terrain board (or flat ground)
plus a ParameterSet (the target's `set`, overridden by the member's own), and may switch
on effects that no training distribution varies: `actuators:` overrides fields of every
actuator of robot.yaml (e.g. `kind: dcmotor` for MuJoCo's DC-motor torque–speed line,
`delay_s: 0.02`), so the member's robot is compiled anew. Episodes of a member differ by
a seeded perturbation of the initial state (`perturbation`), so that N episodes are N
real trials, not N copies. `target.with_set(values)` puts an app's `set=` on top of
every member's values (it wins where both name a Param).

Config (all keys checked; a typo is a one-line error):

    name: littledog_b
    robot: littledog            # the body this target is for (null: any robot)
    duration_s: 30.0            # episode length [s]
    success_distance_m: null    # progress that counts as success [m]; null: cross the board
    board_size_m: [2.5, 1.0]    # default board size of members [m]
    command_speed_cm_s: 10.0    # the commanded forward speed, for the tracking error
    perturbation: {xy_m: 0.02, yaw_rad: 0.1, joint_rad: 0.05}
    set: {body/trunk/mass: '*1.15', terrain/friction: 0.7}
    actuators: {kind: dcmotor}  # optional
    map_error: [0.02, 0.0, 0.0, 0.0]  # optional: how wrong a perceptive policy's map is (dx, dy, dz [m], dyaw [rad])
    scan_latency_s: 0.02        # optional: a perceptive policy sees the scan of this long ago (whole control steps)
    members:
      rocks_6.4: {terrain: {kind: rocks, height_cm: 6.4, seed: 1001}}
      flat_heavy: {set: {body/trunk/mass: '*1.4'}}
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, check_keys
from robots.graph import BodyGraph
from robots.meta import ActuatorSpec
from transfer.parameter_set import ParameterSet, overlay
from transfer.terrain import TerrainSpec

_TARGET_KEYS = ("name", "robot", "duration_s", "success_distance_m", "command_speed_cm_s",
                "perturbation", "set", "actuators", "members", "description", "board_size_m", "map_error",
                "scan_latency_s")
_MEMBER_KEYS = ("terrain", "set", "actuators", "description", "map_error")
_TERRAIN_KEYS = ("kind", "height_cm", "seed", "size_m", "resolution_m", "scale")
_PERTURBATION_KEYS = ("xy_m", "yaw_rad", "joint_rad", "slide_m")


@dataclass(frozen=True)
class Perturbation:
    """Initial-state noise per episode: uniform ±xy_m, ±yaw_rad, ±joint_rad, ±slide_m."""

    xy_m: float = 0.02  # base position [m]
    yaw_rad: float = 0.1  # base heading [rad]
    joint_rad: float = 0.05  # hinge joints [rad]
    slide_m: float = 0.0  # slide joints [m]


def _map_error(raw: Any, where: str) -> tuple[float, float, float, float] | None:
    if raw is None:
        return None
    try:
        values = tuple(float(v) for v in raw)
    except (TypeError, ValueError):
        values = ()
    if len(values) != 4:
        raise UserError(f"{where}: {raw!r}; give [dx, dy, dz, dyaw] in m and rad, e.g. [0.02, 0, 0, 0]")
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class Member:
    """One held-out condition: a board, Param values, and actuator overrides."""

    name: str
    terrain: TerrainSpec | None
    values: dict[str, Any]
    actuators: dict[str, Any]
    map_error: tuple[float, float, float, float] | None = None
    """The registration error of a perceptive policy's map on this member (dx, dy, dz [m], dyaw [rad])."""

    @property
    def pset(self) -> ParameterSet:
        return ParameterSet.from_dict(self.values, name=self.name)

    @property
    def board(self) -> str:
        return "flat" if self.terrain is None else self.terrain.kind

    @property
    def height_cm(self) -> float:
        return 0.0 if self.terrain is None else self.terrain.height_cm

    def success_distance(self, default_m: float | None) -> float:
        """Forward progress [m] that counts as success: default_m, else crossing the board."""
        if default_m is not None:
            return default_m
        if self.terrain is None:
            return 1.5
        return self.terrain.cross_distance_m

    def robot_variant(self, graph: BodyGraph) -> BodyGraph:
        """graph, with this member's actuator overrides applied to every actuator."""
        if not self.actuators:
            return graph
        names = [f.name for f in dataclasses.fields(ActuatorSpec)]
        check_keys(self.actuators, names, f"target member {self.name}: actuators")
        acts = tuple(dataclasses.replace(a, **self.actuators) for a in graph.meta.actuators)
        return BodyGraph(dataclasses.replace(graph.meta, actuators=acts))


@dataclass(frozen=True)
class Target:
    """A named family of held-out members, with the episode protocol."""

    name: str
    robot: str | None
    members: tuple[Member, ...]
    duration_s: float = 30.0
    success_distance_m: float | None = None
    command_speed_cm_s: float = 10.0
    perturbation: Perturbation = field(default_factory=Perturbation)
    description: str = ""
    scan_latency_s: float = 0.0
    """A perceptive policy sees the scan of this long ago (rounded to whole control steps)."""

    @staticmethod
    def from_config(cfg: DictConfig | dict) -> Target:
        raw: dict[str, Any] = (OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig)  # type: ignore[assignment]
                               else dict(cfg))
        where = f"target {raw.get('name', '?')}"
        check_keys(raw, _TARGET_KEYS, where)
        shared_set = dict(raw.get("set") or {})
        shared_act = dict(raw.get("actuators") or {})
        size = raw.get("board_size_m")
        members = []
        for name, m in (raw.get("members") or {"nominal": {}}).items():
            m = dict(m or {})
            check_keys(m, _MEMBER_KEYS, f"{where}: member {name}")
            members.append(Member(
                name=str(name),
                terrain=_terrain(m.get("terrain"), f"{where}: member {name}: terrain", size),
                values={**shared_set, **dict(m.get("set") or {})},
                actuators={**shared_act, **dict(m.get("actuators") or {})},
                map_error=_map_error(m.get("map_error", raw.get("map_error")), f"{where}: member {name}: map_error"),
            ))
        pert = dict(raw.get("perturbation") or {})
        check_keys(pert, _PERTURBATION_KEYS, f"{where}: perturbation")
        return Target(
            name=str(raw.get("name", "target")),
            robot=raw.get("robot"),
            members=tuple(members),
            duration_s=float(raw.get("duration_s", 30.0)),
            success_distance_m=None if raw.get("success_distance_m") is None else float(raw["success_distance_m"]),
            command_speed_cm_s=float(raw.get("command_speed_cm_s", 10.0)),
            perturbation=Perturbation(**pert),
            description=str(raw.get("description", "")),
            scan_latency_s=_latency(raw.get("scan_latency_s", 0.0), where),
        )

    def with_perception(self, map_error=None, scan_latency_s: float | None = None) -> Target:
        """Every member's map displaced by map_error (dx, dy, dz [m], dyaw [rad]) and/or the scan
        delayed by scan_latency_s: a robustness condition (`s2r robustness`); None keeps the target's."""
        out = self
        if map_error is not None:
            error = _map_error(list(map_error), f"target {self.name}: map_error")
            out = dataclasses.replace(out, members=tuple(dataclasses.replace(m, map_error=error) for m in out.members))
        if scan_latency_s is not None:
            out = dataclasses.replace(out, scan_latency_s=_latency(scan_latency_s, f"target {self.name}"))
        return out

    def with_set(self, values: Mapping[str, Any]) -> Target:
        """Every member with values (raw ParameterSet entries) applied after its own: an app's `set=`, which wins."""
        if not values:
            return self
        members = tuple(dataclasses.replace(m, values=overlay(m.values, values)) for m in self.members)
        return dataclasses.replace(self, members=members)

    def check_robot(self, robot: str) -> None:
        if self.robot is not None and self.robot != robot:
            raise UserError(
                f"target {self.name} is for robot {self.robot!r}, not {robot!r}; "
                f"pick a target of {robot} or robot={self.robot}"
            )


def _terrain(raw: dict | None, where: str, size_m=None) -> TerrainSpec | None:
    if not raw:
        return None
    check_keys(raw, _TERRAIN_KEYS, where)
    raw = dict(raw)
    if "size_m" not in raw and size_m is not None:
        raw["size_m"] = size_m
    if "size_m" in raw:
        raw["size_m"] = tuple(float(v) for v in raw["size_m"])
    if raw.get("kind", "flat") == "flat":
        return None
    return TerrainSpec(**raw)


def perturb_initial_state(p: Perturbation):
    """A Sim reset hook drawing each episode's initial-state perturbation."""
    import mujoco

    def hook(sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        m = sim.model
        for j in range(m.njnt):
            adr = m.jnt_qposadr[j]
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE.value:
                sim.qpos[ids, adr : adr + 2] += rng.uniform(-p.xy_m, p.xy_m, (len(ids), 2))
                half = 0.5 * rng.uniform(-p.yaw_rad, p.yaw_rad, len(ids))
                # yaw about world z composed with the keyframe's orientation (wxyz)
                q0 = sim.qpos[ids, adr + 3 : adr + 7].copy()
                qz = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)
                for k in range(len(ids)):
                    out = np.zeros(4)
                    mujoco.mju_mulQuat(out, qz[k], q0[k])
                    sim.qpos[ids[k], adr + 3 : adr + 7] = out
            elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE.value:
                sim.qpos[ids, adr] += rng.uniform(-p.joint_rad, p.joint_rad, len(ids))
            elif m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE.value:
                sim.qpos[ids, adr] += rng.uniform(-p.slide_m, p.slide_m, len(ids))

    return hook


def _latency(value: Any, where: str) -> float:
    try:
        latency = float(value)
    except (TypeError, ValueError):
        latency = -1.0
    if not latency >= 0:
        raise UserError(f"{where}: scan_latency_s={value!r} must be a number of seconds >= 0")
    return latency
