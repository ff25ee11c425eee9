"""The small YAML beside a robot's model file: what MJCF/URDF files do not say.

A robot folder holds a model file (MJCF or URDF) and `robot.yaml`:

    name: littledog
    model: littledog.xml          # relative to robot.yaml
    floating_base: true           # add a free joint to base_body if it has none
    base_body: trunk
    timestep_s: 0.002             # physics step [s]
    control_decimation: 5         # physics steps per control step (500 Hz / 100 Hz)
    base_height_m: 0.19           # base height of the nominal pose [m]
    feet: [FL_foot, FR_foot, HL_foot, HR_foot]   # geom names
    nominal_pose: {".*_hip_abd": 0.0, ".*_hip_flex": 0.6, ".*_knee": -1.2}  # [rad]
    ground: {friction: 1.0}       # optional: stiffness_n_m, damping_n_s_m (direct solref)
    fall_height_m: 0.08           # base height over the ground under the feet that counts as a fall (default: half nominal)
    actuators:                    # first entry whose regex matches a joint wins
      - joints: ".*_knee"
        kind: pd                  # pd | dcmotor | motor
        kp: 6.0                   # [N·m/rad]
        kd: 0.1                   # [N·m·s/rad]
        torque_limit_nm: 1.02
        velocity_limit_rad_s: 20.0  # no-load speed of a dcmotor; informative for pd
        armature: 0.0005          # reflected rotor inertia [kg·m²]
        damping: 0.01             # joint viscous friction [N·m·s/rad]
        frictionloss: 0.0         # joint dry friction [N·m]
        gear: 1.0
        delay_s: 0.0              # native MuJoCo actuator delay
        max_delay_s: 0.04         # history buffer length, bounds delay randomization
        ctrl_range: [-1.0, 1.0]   # optional set-point range; default: the joint's range

Keys are checked: a typo is an error that names the close matches.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from robots.errors import UserError, check_keys

ACTUATOR_KINDS = ("pd", "dcmotor", "motor")


@dataclass(frozen=True)
class ActuatorSpec:
    """How the joints matching `joints` (a regex, full match) are driven."""

    joints: str
    kind: str = "pd"
    kp: float = 0.0  # position gain [N·m/rad]
    kd: float = 0.0  # velocity gain [N·m·s/rad]
    torque_limit_nm: float = 0.0  # peak (stall) torque; 0 means unlimited
    velocity_limit_rad_s: float = 0.0  # no-load speed; the dcmotor's torque-speed line
    armature: float = 0.0  # [kg·m²]
    damping: float = 0.0  # [N·m·s/rad]
    frictionloss: float = 0.0  # [N·m]
    gear: float = 1.0
    delay_s: float = 0.0
    max_delay_s: float = 0.04
    voltage_v: float = 24.0  # dcmotor supply voltage (sets K and R with the limits)
    ctrl_range: tuple[float, float] | None = None  # set-point range; default: the joint range

    def matches(self, joint: str) -> bool:
        return re.fullmatch(self.joints, joint) is not None


@dataclass(frozen=True)
class GroundSpec:
    """Ground contact: friction, and optionally a direct spring-damper [N/m, N·s/m]."""

    friction: float = 1.0
    stiffness_n_m: float | None = None
    damping_n_s_m: float | None = None


@dataclass(frozen=True)
class RobotMeta:
    """Everything robot.yaml says; see the module docstring for the format."""

    name: str
    model: Path
    floating_base: bool = True
    base_body: str | None = None
    timestep_s: float = 0.002
    control_decimation: int = 5
    base_height_m: float = 0.3
    feet: tuple[str, ...] = ()
    nominal_pose: dict[str, float] = field(default_factory=dict)
    ground: GroundSpec = GroundSpec()
    actuators: tuple[ActuatorSpec, ...] = ()
    fall_height_m: float | None = None  # base height counted as a fall; None: half nominal
    description: str = ""

    @property
    def control_dt_s(self) -> float:
        return self.timestep_s * self.control_decimation

    @property
    def fall_height(self) -> float:
        """Base height [m] above the ground under the feet that counts as a fall: fall_height_m, or half the nominal height."""
        return self.fall_height_m if self.fall_height_m is not None else 0.5 * self.base_height_m

    def actuator_for(self, joint: str) -> ActuatorSpec | None:
        return next((a for a in self.actuators if a.matches(joint)), None)

    def nominal_angle(self, joint: str) -> float:
        for pattern, value in self.nominal_pose.items():
            if re.fullmatch(pattern, joint):
                return float(value)
        return 0.0


# field -> (lower bound, strict) of the numbers robot.yaml gives; booleans and strings aside
_POSITIVE = (0.0, True)
_NONNEGATIVE = (0.0, False)
LIMITS: dict[type, dict[str, tuple[float, bool]]] = {}


def _from_dict(cls: type, data: dict[str, Any], where: str) -> Any:
    names = [f.name for f in dataclasses.fields(cls)]
    check_keys(data, names, where)
    for key, (low, strict) in LIMITS.get(cls, {}).items():
        value = data.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UserError(f"{where}: {key} = {value!r} is not a number")
        if key == "control_decimation" and not isinstance(value, int):
            raise UserError(f"{where}: control_decimation = {value!r} must be a whole number of physics steps")
        if value < low or (strict and value == low):
            raise UserError(f"{where}: {key} = {value!r} must be {'>' if strict else '>='} {low:g}")
    return cls(**data)


LIMITS.update({
    ActuatorSpec: {k: _NONNEGATIVE for k in ("kp", "kd", "torque_limit_nm", "velocity_limit_rad_s", "armature",
                                             "damping", "frictionloss", "delay_s", "max_delay_s")}
    | {"voltage_v": _POSITIVE},
    GroundSpec: {"friction": _NONNEGATIVE, "stiffness_n_m": _POSITIVE, "damping_n_s_m": _NONNEGATIVE},
    RobotMeta: {"timestep_s": _POSITIVE, "control_decimation": (1.0, False), "base_height_m": _NONNEGATIVE},
})


def load_meta(path: Path) -> RobotMeta:
    """Read robot.yaml at path; UserError on a missing file, bad YAML or unknown key."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such robot.yaml")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise UserError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
    if not isinstance(data, dict) or "name" not in data or "model" not in data:
        raise UserError(f"{path}: robot.yaml needs at least 'name' and 'model' keys")
    data = dict(data)
    for i, act in enumerate(data.get("actuators", [])):
        if not isinstance(act, dict) or "joints" not in act:
            raise UserError(f"{path}: actuators[{i}] needs a 'joints' regex")
        if act.get("kind", "pd") not in ACTUATOR_KINDS:
            raise UserError(
                f"{path}: actuators[{i}].kind {act.get('kind')!r} is not one of "
                f"{', '.join(ACTUATOR_KINDS)}"
            )
    data["actuators"] = tuple(
        _from_dict(ActuatorSpec, a, f"{path}: actuators[{i}]")
        for i, a in enumerate(data.get("actuators", []))
    )
    data["ground"] = _from_dict(GroundSpec, data.get("ground") or {}, f"{path}: ground")
    data["feet"] = tuple(data.get("feet", ()))
    data["nominal_pose"] = dict(data.get("nominal_pose") or {})
    data["model"] = (path.parent / data["model"]).resolve()
    meta = _from_dict(RobotMeta, data, str(path))
    for i, act in enumerate(meta.actuators):
        if act.delay_s > act.max_delay_s:
            raise UserError(f"{path}: actuators[{i}].delay_s = {act.delay_s:g} exceeds its max_delay_s = "
                            f"{act.max_delay_s:g}; raise max_delay_s (the delay buffer's length)")
    if not meta.model.is_file():
        raise UserError(f"{path}: model file {meta.model} does not exist")
    return meta
