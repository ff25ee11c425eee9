"""Params: one physical quantity of a robot, addressed by name as `kind/name_regex/attr`.

    p = resolve("joint/.*_knee/damping", model)   # once: regex -> element ids, fields
    p.names                  # ('FL_knee', 'FR_knee', 'HL_knee', 'HR_knee')
    p.nominal(model)         # (4, 1) values in the compiled model
    p.write(batch, values, ids)   # per-simulation values into batch.expand(field)
    p.read(batch)            # (nsim, 4, 1)

Kinds and attributes (`ATTRS`): body mass/com/inertia, joint damping/frictionloss/
armature/range, geom friction (sliding, torsional, rolling)/solref/solimp, actuator
kp/kd/torque_limit/delay/gear, terrain friction/stiffness/damping (the ground geom), and
option gravity/timestep (`option/gravity`, no name part). The regex is matched in full
against element names; joint attributes skip the free joint. `body/@base/mass` names the
robot's base (the root body) whatever it is called, so one config fits every robot. A Param resolves once, at
construction, to the MuJoCo fields and rows it writes, so nothing on the hot path parses
or searches. Unknown kinds, attributes and names are `UserError`s listing the valid
ones, with close matches.

Some attributes write several fields: a position servo's kp is gainprm[0] and
-biasprm[1]; a torque limit is forcerange [-v, v]; a DC motor's kp/kd live in its
controller block of gainprm, and its torque limit is the drive voltage (stall torque
= K·Vmax/R).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean


@dataclass(frozen=True)
class AttrKind:
    """What the project knows of one attribute of a kind: its physical lower bound, whether sysid fits it."""

    lower: float | None = None  # values below it (at it, if strict) are not physical; None: no bound
    strict: bool = False
    fittable: bool = False  # a scalar that `s2r sysid` can fit by trajectory matching
    dims: tuple[int, int] = (0, 0)
    """(mass, length) exponents of its unit, time left out: how an absolute amount of it scales to a
    robot of another size (`transfer.scale`); torques are mass · length, a delay (0, 0)."""


_NONNEG = AttrKind(0.0)
_FIT = AttrKind(0.0, fittable=True)
_TORQUE = AttrKind(0.0, fittable=True, dims=(1, 1))  # N·m, N·m/rad, N·m·s/rad
KINDS: dict[str, dict[str, AttrKind]] = {
    "body": {"mass": AttrKind(0.0, fittable=True, dims=(1, 0)), "com": AttrKind(dims=(0, 1)),
             "inertia": AttrKind(0.0, dims=(1, 2))},
    "joint": {"damping": _TORQUE, "frictionloss": _TORQUE, "armature": AttrKind(0.0, fittable=True, dims=(1, 2)),
              "range": AttrKind()},
    "geom": {"friction": _FIT, "torsional_friction": AttrKind(0.0, fittable=True, dims=(0, 1)),
             "rolling_friction": AttrKind(0.0, fittable=True, dims=(0, 1)), "solref": AttrKind(),
             "solimp": AttrKind()},
    "actuator": {"kp": _TORQUE, "kd": _TORQUE, "torque_limit": _TORQUE, "delay": _FIT,
                 "gear": AttrKind(fittable=True)},
    "terrain": {"friction": _FIT, "stiffness": AttrKind(0.0, fittable=True, dims=(1, 0)),
                "damping": AttrKind(0.0, fittable=True, dims=(1, 0))},
    "option": {"gravity": AttrKind(), "timestep": AttrKind(0.0, strict=True)},
}
"""The one table of Param kinds: every attribute an address may name, its bounds and whether sysid
fits it. Robots (`resolve`), DR (`transfer.dr.param_terms.NONNEGATIVE`), `set=` and targets
(`check_physical`) and sysid (`sysid.params.FITTABLE`) all read it."""
ATTRS: dict[str, tuple[str, ...]] = {kind: tuple(attrs) for kind, attrs in KINDS.items()}
LOWER_BOUNDS: dict[tuple[str, str], tuple[float, bool]] = {
    (kind, attr): (k.lower, k.strict) for kind, attrs in KINDS.items() for attr, k in attrs.items()
    if k.lower is not None
}
"""(kind, attr) -> (lower bound, strict): the physically valid values of a Param. Every
value written from `set=`, a target, robot.yaml or a DR's support is checked against it."""
TERRAIN_GEOM = "terrain"
BASE_ALIAS = "@base"
"""The name part of an address that means the robot's base body (`body/@base/mass`)."""
_GAIN = {"fixed": 0, "dcmotor": 3}  # mjtGain values
_DCMOTOR = 3
_RIGID_TYPES = (mujoco.mjtJoint.mjJNT_HINGE.value, mujoco.mjtJoint.mjJNT_SLIDE.value)


@dataclass(frozen=True)
class FieldWrite:
    """Elements `elems` of a Param live at `field[rows, cols]`, as value · scale.

    scale is per element, (len(elems), 1), so one write serves actuators of one type
    whose constants differ.
    """

    field: str
    elems: np.ndarray  # indices into Param.names
    rows: np.ndarray | None  # model rows; None for option fields
    cols: np.ndarray | None  # columns, one per value component; None for 1-D fields
    scale: np.ndarray


@dataclass(frozen=True)
class Param:
    """A resolved address: element names, value width, and where values are written."""

    address: str
    kind: str
    attr: str
    names: tuple[str, ...]
    width: int
    writes: tuple[FieldWrite, ...]

    def nominal(self, model: mujoco.MjModel) -> np.ndarray:
        """(n, width) values of this Param in a compiled model."""
        out = np.zeros((len(self.names), self.width))
        for w in self._readers():
            out[w.elems] = _take(_model_field(model, w.field)[None], w)[0] / w.scale
        return out

    def read(self, batch, ids: np.ndarray | None = None) -> np.ndarray:
        """(len(ids), n, width) per-simulation values, as the batch simulates them."""
        sel = np.arange(batch.nsim) if ids is None else np.asarray(ids)
        out = np.zeros((len(sel), len(self.names), self.width))
        for w in self._readers():
            arr = batch.expanded(w.field)
            if arr is None:
                arr = _model_field(batch.model, w.field)[None]
                arr = np.broadcast_to(arr, (batch.nsim, *arr.shape[1:]))
            out[:, w.elems] = _take(arr[sel], w) / w.scale
        return out

    def write(self, batch, values: np.ndarray, ids: np.ndarray | None = None) -> None:
        """Write values, broadcastable to (len(ids), n, width), into the batch.

        Fields that mj_setConst reads (masses, inertias, armature, timestep...) need
        `batch.set_const(ids)` afterwards; `transfer.sim.Sim` does that on reset.
        """
        sel = np.arange(batch.nsim) if ids is None else np.asarray(ids)
        values = np.broadcast_to(np.asarray(values, float), (len(sel), len(self.names), self.width))
        for w in self.writes:
            _put(batch.expand(w.field), sel, w, values[:, w.elems] * w.scale)

    def write_model(self, model: mujoco.MjModel, values: np.ndarray) -> None:
        """Write (n, width) values into a plain MjModel (then call mj_setConst)."""
        values = np.broadcast_to(np.asarray(values, float), (len(self.names), self.width))
        for w in self.writes:
            arr = _model_field(model, w.field)
            if w.field.startswith("opt."):
                value = values[0] * w.scale[0]
                setattr(model.opt, w.field[4:], value[0] if arr.size == 1 else value)
            else:
                _put(arr[None], np.zeros(1, int), w, (values[w.elems] * w.scale)[None])

    def _readers(self) -> list[FieldWrite]:
        """One write per element group: the first of each, enough to read values."""
        seen: set[int] = set()
        out = []
        for w in self.writes:
            key = int(w.elems[0])
            if key not in seen:
                seen.add(key)
                out.append(w)
        return out


def check_physical(param: Param, values: np.ndarray, where: str) -> None:
    """UserError if any of values, (n, width) for param's elements, is physically invalid (LOWER_BOUNDS)."""
    bound = LOWER_BOUNDS.get((param.kind, param.attr))
    if bound is None:
        return
    low, strict = bound
    values = np.asarray(values, float).reshape(len(param.names), -1)
    bad = np.flatnonzero((values <= low if strict else values < low).any(axis=1))
    if len(bad):
        rel = ">" if strict else ">="
        raise UserError(f"{where}: {param.kind} {param.names[bad[0]]!r} {param.attr} = {values[bad[0]].min():g} "
                        f"is not physical; it must be {rel} {low:g}")


def _take(arr: np.ndarray, w: FieldWrite) -> np.ndarray:
    """(nsim, len(w.elems), ncols) values at w from a field with a leading sim axis."""
    if arr.ndim == 1:  # a scalar option field, (nsim,)
        arr = arr[:, None]
    if w.rows is None:  # option field: (nsim, ncomp)
        return arr[:, w.cols][:, None, :]
    if w.cols is None:  # 1-D model field: (nsim, nrow)
        return arr[:, w.rows][:, :, None]
    return arr[:, w.rows][:, :, w.cols]


def _put(arr: np.ndarray, sel: np.ndarray, w: FieldWrite, v: np.ndarray) -> None:
    """Write v, (len(sel), len(w.elems), ncols), at w into a field with a sim axis."""
    if arr.ndim == 1:
        arr = arr[:, None]
    if w.rows is None:
        assert w.cols is not None  # option fields always name their components
        arr[np.ix_(sel, w.cols)] = v[:, 0]
    elif w.cols is None:
        arr[np.ix_(sel, w.rows)] = v[:, :, 0]
    else:
        arr[np.ix_(sel, w.rows, w.cols)] = v


def _model_field(model: mujoco.MjModel, field: str) -> np.ndarray:
    if field.startswith("opt."):
        return np.atleast_1d(getattr(model.opt, field[4:]))
    return getattr(model, field)


def split_address(address: str) -> tuple[str, str, str]:
    """'kind/regex/attr' -> parts; 'terrain/attr' and 'option/attr' have no regex."""
    if not isinstance(address, str) or "/" not in address:
        raise UserError(
            f"Param {address!r} is not of the form kind/name_regex/attr "
            f"(kinds: {', '.join(ATTRS)}), e.g. body/trunk/mass"
        )
    kind, rest = address.split("/", 1)
    if kind not in ATTRS:
        raise UserError(
            f"Param {address!r}: unknown kind {kind!r}{did_you_mean(kind, ATTRS)}; "
            f"valid kinds: {', '.join(ATTRS)}"
        )
    if kind in ("terrain", "option"):
        pattern, attr = "", rest
    elif "/" not in rest:
        raise UserError(f"Param {address!r}: missing attribute; {kind} has {', '.join(ATTRS[kind])}")
    else:
        pattern, attr = rest.rsplit("/", 1)
    if attr not in ATTRS[kind]:
        raise UserError(
            f"Param {address!r}: {kind} has no attribute {attr!r}{did_you_mean(attr, ATTRS[kind])}; "
            f"valid: {', '.join(ATTRS[kind])}"
        )
    return kind, pattern, attr


def _elements(model: mujoco.MjModel, kind: str) -> list[tuple[str, int]]:
    """(name, id) of every addressable element of a kind."""
    if kind == "body":
        return [(model.body(i).name, i) for i in range(1, model.nbody)]
    if kind == "joint":
        return [(model.joint(i).name, i) for i in range(model.njnt) if model.jnt_type[i] in _RIGID_TYPES]
    if kind == "geom":
        return [(model.geom(i).name, i) for i in range(model.ngeom) if model.geom(i).name]
    if kind == "actuator":
        return [(model.actuator(i).name, i) for i in range(model.nu)]
    return []


def _match(model: mujoco.MjModel, kind: str, pattern: str, address: str) -> tuple[list[str], np.ndarray]:
    if kind == "terrain":
        names = [model.geom(i).name for i in range(model.ngeom)]
        if TERRAIN_GEOM not in names:
            raise UserError(f"Param {address!r}: the model has no ground geom named {TERRAIN_GEOM!r}")
        return [TERRAIN_GEOM], np.array([model.geom(TERRAIN_GEOM).id])
    if kind == "option":
        return ["option"], np.zeros(1, int)
    elements = _elements(model, kind)
    if kind == "body" and pattern == BASE_ALIAS and model.nbody > 1:
        pattern = re.escape(model.body(1).name)
    try:
        regex = re.compile(pattern)
    except re.error as err:
        raise UserError(f"Param {address!r}: bad regex {pattern!r} ({err})") from None
    hits = [(n, i) for n, i in elements if regex.fullmatch(n)]
    if not elements and kind == "actuator":
        raise UserError(f"Param {address!r}: the robot has no actuators; add an `actuators:` entry to its "
                        f"robot.yaml (robots/meta.py)")
    if not hits:
        names = [n for n, _ in elements]
        raise UserError(
            f"Param {address!r}: no {kind} matches {pattern!r}{did_you_mean(pattern, names)}; "
            f"{'bodies' if kind == 'body' else kind + 's'}: {', '.join(names[:12])}{' ...' if len(names) > 12 else ''}"
        )
    return [n for n, _ in hits], np.array([i for _, i in hits])


def resolve(address: str, model: mujoco.MjModel) -> Param:
    """Resolve an address against a compiled model; UserError if it names nothing."""
    kind, pattern, attr = split_address(address)
    names, ids = _match(model, kind, pattern, address)
    n = len(names)
    every = np.arange(n)
    one = np.ones((n, 1))

    def fw(field, cols, scale=one, elems=every, rows=ids):
        return FieldWrite(field, np.asarray(elems), None if rows is None else np.asarray(rows), np.atleast_1d(cols), scale)

    if kind == "body":
        field, cols = {"mass": ("body_mass", None), "com": ("body_ipos", [0, 1, 2]), "inertia": ("body_inertia", [0, 1, 2])}[attr]
        if field == "body_mass":
            return Param(address, kind, attr, tuple(names), 1, (_flat(field, ids),))
        return Param(address, kind, attr, tuple(names), 3, (fw(field, cols),))
    if kind == "joint":
        if attr == "range":
            _refuse(address, names, model.jnt_limited[ids] == 0, "has no limits (limited=false), so a range does nothing")
            return Param(address, kind, attr, tuple(names), 2, (fw("jnt_range", [0, 1]),))
        dofs = model.jnt_dofadr[ids]
        return Param(address, kind, attr, tuple(names), 1, (_flat(f"dof_{attr}", dofs),))
    if kind in ("geom", "terrain"):
        return _geom_param(address, kind, attr, names, ids, model, fw)
    if kind == "option":
        if attr == "gravity":
            return Param(address, kind, attr, ("option",), 3, (fw("opt.gravity", [0, 1, 2], rows=None),))
        return Param(address, kind, attr, ("option",), 1, (fw("opt.timestep", [0], rows=None),))
    return _actuator_param(address, attr, names, ids, model, fw)


def _refuse(address: str, names, bad: np.ndarray, why: str) -> None:
    """A Param that MuJoCo would silently ignore is an error, not a no-op."""
    if np.any(bad):
        first = [n for n, b in zip(names, np.atleast_1d(bad)) if b][0]
        raise UserError(f"Param {address!r}: {first!r} {why}; narrow the regex to elements that have it")


def _flat(field: str, rows: np.ndarray) -> FieldWrite:
    """A 1-D model field (body_mass, dof_damping): rows index it, a dummy column."""
    return FieldWrite(field, np.arange(len(rows)), np.asarray(rows), None, np.ones((len(rows), 1)))


def _geom_param(address, kind, attr, names, ids, model, fw) -> Param:
    col = {"friction": 0, "torsional_friction": 1, "rolling_friction": 2}
    if attr in col:
        return Param(address, kind, attr, tuple(names), 1, (fw("geom_friction", [col[attr]]),))
    if attr in ("solref", "solimp"):
        width = 2 if attr == "solref" else 5
        return Param(address, kind, attr, tuple(names), width, (fw(f"geom_{attr}", list(range(width))),))
    # terrain stiffness/damping: MuJoCo's direct solref (-k, -b)
    if model.geom_solref[ids[0], 0] >= 0:
        raise UserError(
            f"Param {address!r}: the ground uses MuJoCo's (timeconst, dampratio) contact; set "
            "ground.stiffness_n_m and ground.damping_n_s_m in robot.yaml, or use geom/terrain/solref"
        )
    c = 0 if attr == "stiffness" else 1
    return Param(address, kind, attr, tuple(names), 1, (fw("geom_solref", [c], scale=-np.ones((1, 1))),))


def _actuator_param(address, attr, names, ids, model, fw) -> Param:
    gain = model.actuator_gaintype[ids]
    dc = np.flatnonzero(gain == _DCMOTOR)
    pd = np.flatnonzero((gain == 0) & (model.actuator_biastype[ids] == 1))
    if attr == "delay":
        _refuse(address, names, model.actuator_history[ids, 0] == 0,
                "has no control history; set max_delay_s > 0 in robot.yaml to make its delay a Param")
        return Param(address, "actuator", attr, tuple(names), 1, (_flat("actuator_delay", ids),))
    if attr == "gear":
        return Param(address, "actuator", attr, tuple(names), 1, (fw("actuator_gear", [0]),))
    writes: list[FieldWrite] = []
    if attr in ("kp", "kd"):
        other = sorted(set(range(len(ids))) - set(pd) - set(dc))
        if other:
            raise UserError(
                f"Param {address!r}: actuator {names[other[0]]!r} is not a servo (pd or dcmotor) "
                "and has no gains; narrow the regex"
            )
        bias_col = 1 if attr == "kp" else 2
        if len(pd):
            if attr == "kp":
                writes.append(fw("actuator_gainprm", [0], np.ones((len(pd), 1)), pd, ids[pd]))
            writes.append(fw("actuator_biasprm", [bias_col], -np.ones((len(pd), 1)), pd, ids[pd]))
        if len(dc):
            writes.append(fw("actuator_gainprm", [4 if attr == "kp" else 6], np.ones((len(dc), 1)), dc, ids[dc]))
        return Param(address, "actuator", attr, tuple(names), 1, tuple(writes))
    # torque_limit: forcerange [-v, v]; a DC motor's stall torque K·Vmax/R
    rest = np.setdiff1d(np.arange(len(ids)), dc)
    _refuse(address, [names[i] for i in rest], model.actuator_forcelimited[ids[rest]] == 0,
            "has no torque limit (torque_limit_nm: 0 in robot.yaml), so writing one does nothing")
    if len(rest):
        writes.append(fw("actuator_forcerange", [0], -np.ones((len(rest), 1)), rest, ids[rest]))
        writes.append(fw("actuator_forcerange", [1], np.ones((len(rest), 1)), rest, ids[rest]))
    if len(dc):
        r, k = model.actuator_gainprm[ids[dc], 0], model.actuator_gainprm[ids[dc], 1]
        writes.append(fw("actuator_gainprm", [7], (r / k)[:, None], dc, ids[dc]))
    return Param(address, "actuator", attr, tuple(names), 1, tuple(writes))
