"""IdentifiedTerm: a DR term that randomizes around an s2r sysid estimate.

    s2r dr show robot=littledog dr=from_sysid sysid_result=outputs/sysid/<run>/identified.yaml
    s2r train dr=from_sysid sysid_result=PATH dr.identified.width=3
    term = IdentifiedTerm("identified.yaml"); term.terms()     # {address: ParamTerm}

`configs/dr/from_sysid.yaml` is a `dr` config with one entry, `identified`, of this
term; it reads the `identified.yaml` that `s2r sysid` wrote (`sysid.estimate.Estimate`)
and becomes one `transfer.dr.ParamTerm` per Param it holds (`Estimate.to_dr`): uniform,
shared by the address's elements, centred on the estimate, half-width `width` times the
95 % interval's and at least `floor` times the value; a Param the logs did not determine
gets its prior range (`unidentified: prior`) or is left out (`nominal`). It is a reset
hook like any term (it runs its ParamTerms), and `marginals` lists them, so `s2r dr show`,
`DR.check` and coverage see every Param it writes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from robots.errors import UserError
from sysid.estimate import UNIDENTIFIED, Estimate
from transfer.dr.param_terms import ParamTerm

if TYPE_CHECKING:
    from transfer.sim import Sim


@dataclass(frozen=True)
class IdentifiedTerm:
    """ParamTerms centred on the estimate in `path` (see the module docstring).

    Contract: a reset hook `(sim, ids, rng) -> None` and `marginals(model)`, `check(model)`,
    like `transfer.dr.InertiaTerm`.
    """

    path: str | None
    """The identified.yaml of an s2r sysid run (`sysid_result=PATH`)."""
    width: float = 2.0
    """Half-width of each draw, in 95 % interval half-widths."""
    floor: float = 0.01
    """Smallest half-width, as a fraction of the value."""
    unidentified: str = "prior"
    """prior: Params the logs did not determine get their prior range; nominal: left out."""
    _cache: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.path:
            raise UserError("dr=from_sysid needs sysid_result=PATH, the identified.yaml that s2r sysid wrote")
        if self.unidentified not in UNIDENTIFIED:
            raise UserError(f"unidentified={self.unidentified!r}: one of {', '.join(UNIDENTIFIED)}")
        self.terms()  # read and check the file now: a bad path fails at config time

    @property
    def estimate(self) -> Estimate:
        if "estimate" not in self._cache:
            self._cache["estimate"] = Estimate.from_yaml(str(self.path))
        return self._cache["estimate"]

    def terms(self) -> dict[str, ParamTerm]:
        """{address: ParamTerm} this term draws."""
        if "terms" not in self._cache:
            config = self.estimate.to_dr(self.width, self.floor, self.unidentified)
            self._cache["terms"] = {
                e["param"]: ParamTerm(**{k: v for k, v in e.items() if k != "_target_"}) for e in config.values()
            }
        return self._cache["terms"]

    def __call__(self, sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        for term in self.terms().values():
            term(sim, ids, rng)

    def marginals(self, model: mujoco.MjModel | None = None) -> dict[str, ParamTerm]:
        return dict(self.terms())

    def check(self, model: mujoco.MjModel) -> None:
        """UserError if an identified Param names nothing in model or draws invalid values."""
        for term in self.terms().values():
            term.check(model)
