"""The compact privileged vector: the DR'd Params of each environment, one number per kind.

    priv = PrivilegedParams.from_dr(dr, model)          # one entry per DR Param term
    u = priv.observe(sim, ids)                           # (len(ids), priv.width), in [-1, 1] inside the DR
    u_target = priv.of_parameter_set(model, member.pset) # (width,) what an oracle is told
    x = priv.to_draws(u)                                 # back in the terms' own units (factor, offset, value)

For each Param term of the DR (`DR.marginals`; an `InertiaTerm` counts once, by its
first address, since its mass and inertia share one factor) and each component whose
bounds differ, the value of every element is turned back into the term's draw x (value /
nominal for `scale`, value − nominal for `offset`, the value for `absolute`), mapped
linearly so that the term's [low, high] becomes [−1, 1], and averaged over the elements:
u = mean_e (2 (x_e − low) / (high − low) − 1). Inside the training DR |u| ≤ 1; a held-out
target beyond it gives |u| > 1 (extrapolation). Draws shared by all elements
(`per_element: false`) make u an exact description of the Params; independent draws make
it their mean.

Terms that are not Params (pushes, gravity tilt, observation noise) are not in the vector.
A DR without Param terms gives width 0; the adaptive pipeline refuses it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from robots.params import resolve
from transfer.parameter_set import ParameterSet


@dataclass(frozen=True)
class PrivilegedEntry:
    """One kind of Param in the vector: `components` of the Param at `address`."""

    name: str  # DR entry name
    address: str
    mode: str  # scale | offset | absolute
    components: tuple[int, ...]  # value components with low != high
    low: np.ndarray  # (len(components),) draw bounds, in the term's units
    high: np.ndarray

    @property
    def labels(self) -> list[str]:
        return [self.name if len(self.components) == 1 else f"{self.name}[{c}]" for c in self.components]


@dataclass(frozen=True)
class PrivilegedParams:
    """The layout of the compact privileged vector (see the module docstring)."""

    entries: tuple[PrivilegedEntry, ...]

    @staticmethod
    def from_dr(dr, model: mujoco.MjModel) -> PrivilegedParams:
        """One entry per DR Param term; DR entries with several Params keep their first."""
        entries, seen = [], set()
        for key, term in dr.marginals(model).items():
            name = key.split(":", 1)[0]
            if name in seen:
                continue
            seen.add(name)
            width = resolve(term.param, model).width
            low, high = (np.broadcast_to(b, (width,)) for b in term.bounds())
            comps = tuple(int(c) for c in np.flatnonzero(high != low))
            if comps:
                entries.append(PrivilegedEntry(name, term.param, term.mode, comps,
                                               low[list(comps)].copy(), high[list(comps)].copy()))
        return PrivilegedParams(tuple(entries))

    @staticmethod
    def from_json(raw: list[dict]) -> PrivilegedParams:
        return PrivilegedParams(tuple(
            PrivilegedEntry(e["name"], e["address"], e["mode"], tuple(e["components"]),
                            np.asarray(e["low"], float), np.asarray(e["high"], float)) for e in raw))

    def to_json(self) -> list[dict]:
        return [{"name": e.name, "address": e.address, "mode": e.mode, "components": list(e.components),
                 "low": e.low.tolist(), "high": e.high.tolist()} for e in self.entries]

    @property
    def width(self) -> int:
        return sum(len(e.components) for e in self.entries)

    @property
    def labels(self) -> list[str]:
        return [label for e in self.entries for label in e.labels]

    def normalize(self, entry: PrivilegedEntry, values: np.ndarray, nominal: np.ndarray) -> np.ndarray:
        """(m, len(components)) u of absolute values (m, n, width) against nominal (n, width)."""
        if entry.mode == "scale":
            x = values / np.where(nominal == 0, 1.0, nominal)[None]
            x = np.where(nominal[None] == 0, 1.0, x)
        elif entry.mode == "offset":
            x = values - nominal[None]
        else:
            x = values
        x = x[..., list(entry.components)]
        return (2.0 * (x - entry.low) / (entry.high - entry.low) - 1.0).mean(axis=1)

    def observe(self, sim, ids: np.ndarray | None = None) -> np.ndarray:
        """(len(ids), width) u of each environment, from the values it simulates."""
        cols = [self.normalize(e, sim.read(e.address, ids), sim.nominal(e.address)) for e in self.entries]
        n = sim.num_envs if ids is None else len(ids)
        return np.concatenate(cols, axis=1) if cols else np.zeros((n, 0))

    def of_parameter_set(self, model: mujoco.MjModel, pset: ParameterSet) -> np.ndarray:
        """(width,) u of the nominal model with pset applied (Params not in pset stay nominal)."""
        values = {}
        for param, v in pset.resolved(model):
            values[param.address] = (param, v)
        cols = []
        for e in self.entries:
            param = resolve(e.address, model)
            current = param.nominal(model)
            for p, v in values.values():
                # a set entry may address a superset or subset of the entry's elements
                common = [i for i, name in enumerate(param.names) if name in p.names and p.attr == param.attr
                          and p.kind == param.kind]
                for i in common:
                    current[i] = v[p.names.index(param.names[i])]
            cols.append(self.normalize(e, current[None], param.nominal(model))[0])
        return np.concatenate(cols) if cols else np.zeros(0)

    def to_draws(self, u: np.ndarray) -> np.ndarray:
        """u (..., width) back in the terms' units: factor, offset or value, per component."""
        low = np.concatenate([e.low for e in self.entries])
        high = np.concatenate([e.high for e in self.entries])
        return low + (np.asarray(u) + 1.0) / 2.0 * (high - low)

    def draw_scale(self) -> np.ndarray:
        """(width,) (high − low) / 2: one unit of u in the terms' units."""
        return np.concatenate([(e.high - e.low) / 2.0 for e in self.entries])
