"""FitParam: one Param address as one unknown number, with its prior range.

    fp = fit_param("joint/.*/damping", model)      # 12 joints, one shared value
    fp.values(0.02)                                 # (12, 1) values to write
    fp.nominal_value, fp.lower, fp.upper            # 0.01, 0.0025, 0.04

Each address is one number, shared by every element its regex matches: the value
itself when the elements' nominal values agree (`shared="value"`), else one factor on
their nominals (`shared="scale"`, as when hips and knees have different gains). To fit
elements separately, name them separately (`actuator/FL_knee/kp`, `actuator/FR_knee/kp`).

Prior ranges (what the fit may explore, and what a DR gets for a Param the data cannot
determine) are [nominal / 4, 4 nominal] for positive nominals; a zero nominal has no
scale, so: delays [0, the actuator's history buffer], dry friction [0, 10 % of the
joint's torque limit], and anything else must be given (`bounds={address: [lo, hi]}`).
MuJoCo takes the larger friction of two touching geoms, so a foot's friction below the
ground's changes nothing: the range of a friction Param starts at the largest friction
of the geoms it can touch (the fit starts there if the nominal is lower), and a value
at that bound is reported as such. Only scalar attributes are fitted by trajectory matching (a CoM or an inertia is three
numbers; the regressor method reports those).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from robots.errors import UserError
from robots.params import KINDS, Param, resolve

FITTABLE: dict[str, tuple[str, ...]] = {
    kind: fit for kind, attrs in KINDS.items() if (fit := tuple(a for a, k in attrs.items() if k.fittable))
}
"""Scalar attributes, by kind, that sysid can fit (`robots.params.KINDS`)."""
PRIOR_FACTOR = 4.0


@dataclass(frozen=True)
class FitParam:
    """One address fitted as one number (see the module docstring)."""

    address: str
    param: Param
    nominal: np.ndarray
    """(n, 1) nominal values of the matched elements [Param units]."""
    shared: str
    """'value': one value for every element; 'scale': one factor on the nominals."""
    lower: float
    upper: float
    """Prior range of the fitted number (a value, or a factor)."""
    start: float
    """Where a fit starts: the nominal number, or the lowest one that has an effect."""

    @property
    def nominal_value(self) -> float:
        """The fitted number at the nominal model: the value, or factor 1."""
        return float(self.nominal[0, 0]) if self.shared == "value" else 1.0

    @property
    def scale(self) -> float:
        """Typical magnitude of the fitted number, to put every unknown near 1."""
        return abs(self.nominal_value) or (self.upper - self.lower) / 10.0

    def values(self, number: float) -> np.ndarray:
        """(n, 1) element values for a fitted number."""
        if self.shared == "value":
            return np.full_like(self.nominal, float(number))
        return self.nominal * float(number)

    def number(self, values: Sequence[float]) -> float | None:
        """The fitted number that element values correspond to, or None if they are not one."""
        v = np.asarray(values, float).reshape(-1)
        if v.size != len(self.nominal):
            return None
        n = v if self.shared == "value" else v / self.nominal[:, 0]
        return float(n[0]) if np.allclose(n, n[0], rtol=1e-9, atol=1e-12) else None


def fit_params(
    addresses: Sequence[str], model: mujoco.MjModel, bounds: Mapping[str, Sequence[float]] | None = None
) -> tuple[FitParam, ...]:
    """Resolve addresses against model; UserError for a bad address, overlap or range."""
    bounds = dict(bounds or {})
    unknown = sorted(set(bounds) - set(addresses))
    if unknown:
        raise UserError(f"bounds for {unknown[0]!r}, which is not in params={list(addresses)}")
    out: list[FitParam] = []
    owner: dict[tuple[str, str, str], str] = {}
    for address in addresses:
        fp = fit_param(address, model, bounds.get(address))
        for name in fp.param.names:
            key = (fp.param.kind, name, fp.param.attr)
            if key in owner:
                raise UserError(
                    f"params {owner[key]!r} and {address!r} both name {fp.param.kind} {name!r} "
                    f"{fp.param.attr}; each element may be fitted once: narrow one regex"
                )
            owner[key] = address
        out.append(fp)
    if not out:
        raise UserError("no params to identify; e.g. params=[joint/.*/damping,body/trunk/mass]")
    return tuple(out)


def fit_param(address: str, model: mujoco.MjModel, bounds: Sequence[float] | None = None) -> FitParam:
    """One address as a FitParam (see the module docstring)."""
    param = resolve(address, model)
    fittable = FITTABLE.get(param.kind, ())
    if param.attr not in fittable:
        valid = ", ".join(f"{k}/*/{a}" for k, attrs in FITTABLE.items() for a in attrs)
        raise UserError(
            f"Param {address!r}: {param.kind} {param.attr} is not a scalar sysid can fit; "
            f"fittable: {valid} (inertial tensors: method=regressor)"
        )
    nominal = param.nominal(model)
    same = np.allclose(nominal, nominal[0, 0], rtol=1e-9, atol=0.0)
    if not same and np.any(nominal == 0):
        raise UserError(
            f"Param {address!r}: its elements' nominal values differ and some are 0, so they "
            "share neither a value nor a factor; split the regex"
        )
    shared = "value" if same else "scale"
    lower, upper = _prior(param, nominal, model, shared) if bounds is None else _given(address, bounds)
    start = float(nominal[0, 0]) if shared == "value" else 1.0
    floor = _friction_floor(param, model) if shared == "value" else None
    if floor is not None and floor > lower:
        # MuJoCo takes the larger friction of two geoms: below the partner's, nothing changes
        lower, start = floor, max(start, floor)
        if upper <= lower:
            raise UserError(
                f"Param {address!r}: the geoms it touches have friction {floor:g} >= its range's top "
                f"{upper:g}, and MuJoCo uses the larger one; fit their friction instead (or both)"
            )
    if not lower <= start <= upper:
        raise UserError(
            f"bounds of {address!r}: [{lower:g}, {upper:g}] exclude the nominal {start:g}, "
            "where the fit starts; widen them"
        )
    return FitParam(address, param, nominal, shared, lower, upper, start)


def _friction_floor(param: Param, model: mujoco.MjModel) -> float | None:
    """Largest friction of the geoms the Param's geoms can touch, for friction Params."""
    col = {"friction": 0, "torsional_friction": 1, "rolling_friction": 2}.get(param.attr)
    if param.kind not in ("geom", "terrain") or col is None:
        return None
    ids = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in param.names}
    partners = [
        g for g in range(model.ngeom) if g not in ids and any(
            (model.geom_contype[g] & model.geom_conaffinity[i]) or (model.geom_contype[i] & model.geom_conaffinity[g])
            for i in ids)
    ]
    return float(model.geom_friction[partners, col].max()) if partners else None


def _given(address: str, bounds: Sequence[float]) -> tuple[float, float]:
    try:
        lower, upper = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise UserError(f"bounds of {address!r}: {bounds!r} is not [low, high]") from None
    if not lower < upper:
        raise UserError(f"bounds of {address!r}: low {lower:g} must be below high {upper:g}")
    return lower, upper


def _prior(param: Param, nominal: np.ndarray, model: mujoco.MjModel, shared: str) -> tuple[float, float]:
    if shared == "scale":
        return 1.0 / PRIOR_FACTOR, PRIOR_FACTOR
    value = float(nominal[0, 0])
    if param.attr == "delay":
        ids = np.array([model.actuator(n).id for n in param.names])
        return 0.0, float(np.min(np.maximum(model.actuator_history[ids, 0] - 1, 0)) * model.opt.timestep)
    if value > 0:
        return value / PRIOR_FACTOR, value * PRIOR_FACTOR
    if param.attr == "frictionloss":
        return 0.0, 0.1 * _torque_scale(param, model)
    raise UserError(
        f"Param {param.address!r} is {value:g} in the nominal model, so it has no scale to set a "
        f"prior range from; give one: bounds={{{param.address}: [low, high]}}"
    )


def _torque_scale(param: Param, model: mujoco.MjModel) -> float:
    """Largest torque limit of the actuators on the Param's joints [N·m], else 1."""
    joints = {model.joint(n).id for n in param.names}
    limits = [model.actuator_forcerange[i, 1] for i in range(model.nu)
              if model.actuator_trnid[i, 0] in joints and model.actuator_forcelimited[i]]
    return float(max(limits)) if limits else 1.0
