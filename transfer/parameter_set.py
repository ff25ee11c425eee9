"""ParameterSet: values for Params, absolute or relative to the nominal model.

    ps = ParameterSet.from_dict({"body/trunk/mass": 3.5,          # absolute [kg]
                                 "actuator/.*/kp": "*0.8",        # scale nominal
                                 "joint/.*_knee/damping": "+0.02"})  # offset nominal
    sim.apply(ps)                      # every environment, or sim.apply(ps, ids)

A value is a number or list (absolute), or a string `*s` (scale the nominal value) or
`+d` / `-d` (offset it). Relative values are always taken from the nominal compiled
model, never from the current one, so applying a set twice, or resetting many times,
never compounds. On the command line every experiment takes
`set={body/trunk/mass:3.5,actuator/.*/kp:'*0.8'}`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from robots.errors import UserError
from robots.params import Param, check_physical, resolve


@dataclass(frozen=True)
class Value:
    """One entry: mode 'abs', 'scale' or 'offset', and its number(s)."""

    mode: str
    number: np.ndarray

    @staticmethod
    def parse(raw: Any, address: str) -> Value:
        if isinstance(raw, str):
            text = raw.strip()
            mode: str | None = {"*": "scale", "x": "scale", "+": "offset", "-": "offset"}.get(text[:1], "abs")
            body = text[1:] if text[:1] in "*x+" else text
            try:
                number = float(body)
            except ValueError:
                mode = None
            if mode is None:
                raise UserError(
                    f"{address}: value {raw!r} is not a number, '*scale' or '+offset' "
                    "(e.g. 3.5, '*1.2', '+0.01')"
                )
            assert mode is not None
            value = Value(mode, np.asarray(number))
        else:
            try:
                value = Value("abs", np.asarray(raw, dtype=float))
            except (TypeError, ValueError):
                raise UserError(f"{address}: value {raw!r} is not a number or list of numbers") from None
        if not np.isfinite(value.number).all():
            raise UserError(f"{address}: value {raw!r} is not finite (null, nan or inf); give a number")
        return value

    def apply(self, nominal: np.ndarray) -> np.ndarray:
        if self.mode == "scale":
            return nominal * self.number
        if self.mode == "offset":
            return nominal + self.number
        return np.broadcast_to(self.number, nominal.shape).copy()


@dataclass(frozen=True)
class ParameterSet:
    """A named assignment of values to Param addresses."""

    values: Mapping[str, Value] = field(default_factory=dict)
    name: str = ""

    @staticmethod
    def from_dict(raw: Mapping[str, Any] | None, name: str = "") -> ParameterSet:
        raw = dict(raw or {})
        return ParameterSet({k: Value.parse(v, k) for k, v in raw.items()}, name)

    def resolved(self, model: mujoco.MjModel) -> list[tuple[Param, np.ndarray]]:
        """(Param, (n, width) absolute values) for each entry, against a nominal model."""
        out = []
        for address, value in self.values.items():
            param = resolve(address, model)
            nominal = param.nominal(model)
            try:
                values = value.apply(nominal)
            except ValueError:
                raise UserError(
                    f"{address}: value of shape {value.number.shape} does not fit "
                    f"{len(param.names)} element(s) of width {param.width}"
                ) from None
            check_physical(param, values, f"{self.name or 'set'}: {address}")
            out.append((param, values))
        return out

    def __bool__(self) -> bool:
        return bool(self.values)


def overlay(under: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """Raw entries of under, then over's: entries apply in order, so over wins where both reach an element.

    A target member's values with the user's `set=` on top: `overlay(member.values, set_values)`.
    """
    return {**{k: v for k, v in under.items() if k not in over}, **over}
