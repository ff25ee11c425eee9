"""InertiaTerm: scale a body's mass and principal inertia by one factor, so it stays valid.

    links = InertiaTerm(".*_(hip|thigh|shin)", 0.8, 1.2)   # each link ×U[0.8, 1.2]
    sim = Sim(graph, num_envs=512, reset_hooks=[links])

Scaling mass m and the principal moments (I1, I2, I3) by the same factor s > 0 is a
body of the same shape and CoM with density × s: the moments stay positive and keep
the triangle inequality (I1 + I2 >= I3 and permutations), which independent draws of
the three moments would break, and mass and inertia stay consistent with each other.
Randomizing `body/.*/mass` alone (a ParamTerm) is also a valid body, but one whose mass
and inertia no longer match its geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robots.errors import UserError
from robots.params import resolve
from transfer.dr import distributions as dist
from transfer.dr.param_terms import ParamTerm

if TYPE_CHECKING:
    from transfer.sim import Sim


@dataclass(frozen=True)
class InertiaTerm:
    """A reset hook scaling mass and inertia of the bodies matching `body` together.

    Contract: `term(sim, ids, rng)` writes body/<body>/mass and body/<body>/inertia
    from nominal · s, one factor s per body (or one shared, `per_element=False`).
    """

    body: str
    """Regex of body names (full match), as in a Param address."""
    low: float
    """Smallest factor, > 0."""
    high: float
    """Largest factor."""
    distribution: str = "uniform"
    per_element: bool = True

    def __post_init__(self) -> None:
        dist.check(self.distribution, self.low, self.high, where=self.where)
        if self.low <= 0:
            raise UserError(f"{self.where}: low={self.low:g}: mass and inertia factors must be > 0")

    @property
    def where(self) -> str:
        return f"InertiaTerm {self.body}"

    @property
    def addresses(self) -> tuple[str, str]:
        return f"body/{self.body}/mass", f"body/{self.body}/inertia"

    def __call__(self, sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        mass, inertia = self.addresses
        factor = self.factors(len(sim.param(mass).names), rng, len(ids))
        sim.write(mass, sim.nominal(mass) * factor, ids)
        sim.write(inertia, sim.nominal(inertia) * factor, ids)

    def factors(self, n: int, rng: np.random.Generator, count: int) -> np.ndarray:
        """(count, n, 1) factors, one per body and environment."""
        x = dist.draw(self.distribution, self.low, self.high, rng, (count, n if self.per_element else 1, 1))
        return np.broadcast_to(x, (count, n, 1))

    def check(self, model: mujoco.MjModel) -> None:
        """UserError if `body` matches no body, or a matched body has no mass or inertia."""
        mass, inertia = (resolve(a, model) for a in self.addresses)
        m, inertia_nom = mass.nominal(model), inertia.nominal(model)
        empty = np.flatnonzero((m[:, 0] <= 0) | (inertia_nom <= 0).any(axis=1))
        if len(empty):
            raise UserError(
                f"{self.where}: body {mass.names[empty[0]]!r} has zero mass or inertia; "
                "scaling leaves it so, narrow the regex"
            )

    def marginals(self, model: mujoco.MjModel | None = None) -> dict[str, ParamTerm]:
        """{address: ParamTerm} with this term's distribution of factors, per Param.

        Each marginal is exact; jointly, mass and inertia share the factor.
        """
        return {a: ParamTerm(a, self.low, self.high, "scale", self.distribution, self.per_element)
                for a in self.addresses}
