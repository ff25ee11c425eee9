"""Estimate: identified values with 95 % intervals and identifiability flags, per Param.

    est = fit_trajectory(problem, rng)
    est.params["body/trunk/mass"].value, .ci, .identifiable
    est.to_yaml(out / "identified.yaml"); Estimate.from_yaml(path)
    est.to_dr(width=2.0)       # a `dr` config: ParamTerms centred on the estimate
    est.parameter_set()        # the identified values as a transfer ParameterSet

One entry per Param address: the fitted number (the shared value in Param units, or a
factor on the nominals when `shared == "scale"`, see `sysid.params`), its 95 % interval
`ci`, and `identifiable`: whether the logs determine it (interval narrow relative to the
value, no confounding with other Params, not stuck at a bound of its prior range;
`sysid.identifiability`). A Param the logs do not determine keeps the optimizer's last
value for the record, but it is printed as "not identified", never as a number with a
precise-looking interval, and a DR built from the estimate gives it its prior range.

`to_dr` maps every identified Param to a `transfer.dr.ParamTerm`, uniform and shared by
the address's elements, centred on the estimate, half-width `width` times the interval's
half-width and at least `floor` times the value: absolute values for `shared: value`,
factors for `shared: scale`. Quantities that must stay >= 0 are clipped at 0 and delays at
the top of their prior range, the actuators' history (`transfer.dr.param_terms`). `unidentified="prior"` (default)
randomizes undetermined Params over their prior range, "nominal" leaves them out.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robots.errors import UserError
from robots.params import split_address
from transfer.dr.param_terms import NONNEGATIVE
from transfer.files import atomic_write_text

UNIDENTIFIED = ("prior", "nominal")


@dataclass(frozen=True)
class ParamEstimate:
    """One address: value, 95 % interval, flag, and what the value is measured against."""

    address: str
    value: float
    """The fitted number: [Param units] (shared 'value') or a factor on the nominals ('scale')."""
    ci: tuple[float, float]
    """95 % interval of value, within the prior range."""
    identifiable: bool
    shared: str = "value"
    nominal: float = 0.0
    """The number in the nominal model."""
    prior: tuple[float, float] = (-math.inf, math.inf)
    """Range the fit explored."""
    elements: tuple[str, ...] = ()
    method: str = ""
    truth: float | None = None
    """The number in force when the logs were recorded, if they say."""
    note: str = ""
    """Why it is not identifiable, or how it was found."""

    @property
    def half_width(self) -> float:
        return 0.5 * (self.ci[1] - self.ci[0])

    @property
    def error_pct(self) -> float | None:
        """100 |value - truth| / |truth|, when the truth is known and not 0."""
        if self.truth is None or self.truth == 0:
            return None
        return 100.0 * abs(self.value - self.truth) / abs(self.truth)

    def covers_truth(self) -> bool | None:
        return None if self.truth is None else bool(self.ci[0] <= self.truth <= self.ci[1])


@dataclass(frozen=True)
class Estimate:
    """The result of a sysid method: per-address ParamEstimates and a report."""

    robot: str
    params: Mapping[str, ParamEstimate]
    report: Mapping[str, Any] = field(default_factory=dict)
    """Method, data, fit statistics (residual RMS, iterations, runtime_s...), JSON-able."""

    def merged(self, other: Estimate) -> Estimate:
        """self with other's entries added (other wins for addresses in both)."""
        report = {**self.report, **other.report}
        return Estimate(self.robot, {**self.params, **other.params}, report)

    def numbers(self) -> dict[str, float]:
        return {a: p.value for a, p in self.params.items()}

    def parameter_set(self, identified_only: bool = True) -> dict[str, Any]:
        """{address: value or '*factor'}: for `ParameterSet.from_dict` or `set=` overrides."""
        out: dict[str, Any] = {}
        for a, p in self.params.items():
            if p.identifiable or not identified_only:
                out[a] = p.value if p.shared == "value" else f"*{p.value:.6g}"
        return out

    def to_yaml(self, path: str | Path) -> Path:
        path = Path(path)
        doc = {"robot": self.robot, "params": {a: _entry(p) for a, p in self.params.items()},
               "report": _plain(dict(self.report))}
        atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False))
        return path

    @staticmethod
    def from_yaml(path: str | Path) -> Estimate:
        path = Path(path)
        if not path.is_file():
            raise UserError(f"sysid_result={path}: no such file; give the identified.yaml that s2r sysid wrote")
        try:
            doc = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise UserError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
        if not isinstance(doc, dict) or not isinstance(doc.get("params"), dict):
            raise UserError(f"{path}: not an identified.yaml of s2r sysid (no 'params' mapping)")
        names = {f.name for f in dataclasses.fields(ParamEstimate)}
        params = {}
        for address, raw in doc["params"].items():
            if not isinstance(raw, dict) or not {"value", "ci", "identifiable"} <= set(raw):
                raise UserError(f"{path}: params.{address} needs value, ci and identifiable")
            raw = {k: v for k, v in raw.items() if k in names}
            raw["ci"] = tuple(float(c) for c in raw["ci"])
            raw["prior"] = tuple(float(c) for c in raw.get("prior", (-math.inf, math.inf)))
            raw["elements"] = tuple(raw.get("elements", ()))
            params[address] = ParamEstimate(address=address, **{k: v for k, v in raw.items() if k != "address"})
        return Estimate(str(doc.get("robot", "")), params, doc.get("report") or {})

    def to_dr(self, width: float = 2.0, floor: float = 0.01, unidentified: str = "prior") -> dict[str, dict[str, Any]]:
        """A `dr` config {entry: ParamTerm fields} centred on the estimate (module docstring)."""
        if unidentified not in UNIDENTIFIED:
            raise UserError(f"unidentified={unidentified!r}: one of {', '.join(UNIDENTIFIED)}")
        if width < 0 or floor < 0:
            raise UserError(f"width={width:g} and floor={floor:g} must be >= 0")
        out: dict[str, dict[str, Any]] = {}
        for address, p in self.params.items():
            if p.identifiable:
                half = max(width * p.half_width, floor * abs(p.value))
                low, high = p.value - half, p.value + half
            elif unidentified == "prior" and all(map(math.isfinite, p.prior)):
                low, high = p.prior
            else:
                continue
            kind, _, attr = split_address(address)
            if attr in NONNEGATIVE.get(kind, ()):
                low = max(low, 0.0)
            if attr == "delay" and math.isfinite(p.prior[1]):
                high = min(high, p.prior[1])  # the actuators' history buffer
            if high <= low:  # a Param identified as exactly 0
                high = low + max(floor * abs(p.value), 1e-12)
            out[_entry_name(address, out)] = {
                "_target_": "transfer.dr.ParamTerm", "param": address, "low": float(low), "high": float(high),
                "mode": "absolute" if p.shared == "value" else "scale",
                "distribution": "uniform", "per_element": False,
            }
        return out


def _entry(p: ParamEstimate) -> dict[str, Any]:
    d = dataclasses.asdict(p)
    d.pop("address")
    d["ci"] = [float(c) for c in p.ci]
    d["prior"] = [float(c) for c in p.prior]
    d["elements"] = list(p.elements)
    return _plain(d)


def _plain(x: Any) -> Any:
    """numpy scalars/arrays and tuples -> plain YAML/JSON types."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


def _entry_name(address: str, taken: Mapping[str, Any]) -> str:
    """A DR entry name for an address: 'joint/.*/damping' -> 'joint_damping'."""
    base = re.sub(r"[^0-9A-Za-z]+", "_", address).strip("_") or "param"
    name, i = base, 2
    while name in taken:
        name, i = f"{base}_{i}", i + 1
    return name
