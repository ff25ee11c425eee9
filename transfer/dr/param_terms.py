"""ParamTerm: randomize one Param per environment at reset, relative to its nominal value.

    kp = ParamTerm("actuator/.*/kp", 0.8, 1.2)                         # kp × U[0.8, 1.2]
    com = ParamTerm("body/trunk/com", [-0.01, -0.01, 0], [0.01, 0.01, 0], mode="offset")
    delay = ParamTerm("actuator/.*/delay", 0.0, 0.02, mode="absolute", per_element=False)
    sim = Sim(graph, num_envs=512, reset_hooks=[kp, com, delay])      # drawn at every reset
    kp.support(sim.nominal(kp.param))                                  # absolute bounds

A draw x from `distribution` on [low, high] becomes the value `nominal · x` (mode
"scale"), `nominal + x` ("offset") or `x` ("absolute"). The nominal is always the
compiled model's (`Param.nominal`), never the current value, so resets never compound.
low and high are numbers, or lists of one bound per component of a wide Param (com,
inertia, solref: e.g. scale a timeconst but keep the damping ratio with low [0.5, 1],
high [2, 1]). Elements (the bodies, joints... the regex matches) and components draw
independently; `per_element=False` draws one x shared by every element (one friction for
all four feet, one delay for the whole control bus).

MuJoCo combines two geoms' friction as the larger of the two, so randomize the ground's
and the robot's together (`geom/.*/friction`, shared) for the effective friction to be
the drawn one. Actuator delays are read from the control history at time − delay, so
they are effectively whole physics steps (at least one), and bounded by the history
buffer (`max_delay_s` in robot.yaml); `check` says so when a term asks for more.

For comparing a term with a target's values: `cdf(nominal, values)` (per element and
component, for every distribution and mode) and `tv_distance(nominal, target_values)`,
a binned total-variation distance per element.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robots.errors import UserError, did_you_mean
from robots.params import LOWER_BOUNDS, Param, resolve, split_address
from transfer.dr import distributions as dist

if TYPE_CHECKING:
    from transfer.sim import Sim

log = logging.getLogger(__name__)

MODES = ("scale", "offset", "absolute")
NONNEGATIVE: dict[str, tuple[str, ...]] = {
    kind: tuple(a for k, a in LOWER_BOUNDS if k == kind) for kind in dict.fromkeys(k for k, _ in LOWER_BOUNDS)
}
"""Attributes whose values must stay >= 0 (robots.params.LOWER_BOUNDS): a term whose support goes below is an error."""

Bound = float | Sequence[float]


@dataclass(frozen=True)
class ParamTerm:
    """A reset hook drawing the Param at `param` per environment.

    Contract: `term(sim, ids, rng)` writes `len(ids)` fresh draws through `sim.write`
    (before `Sim.reset` runs set_const); `sample`, `support` and `cdf` describe the
    distribution of absolute values without a Sim.
    """

    param: str
    """Param address, `kind/name_regex/attr` (robots.params)."""
    low: Bound
    """Lower bound of the draw: a factor (scale), an offset [Param units] or a value."""
    high: Bound
    """Upper bound, like low."""
    mode: str = "scale"
    """scale | offset | absolute."""
    distribution: str = "uniform"
    """uniform | loguniform | truncnormal (transfer.dr.distributions)."""
    per_element: bool = True
    """False: one draw shared by every matched element."""

    def __post_init__(self) -> None:
        split_address(self.param)
        if self.mode not in MODES:
            raise UserError(
                f"{self.where}: unknown mode {self.mode!r}{did_you_mean(self.mode, MODES)}; "
                f"valid: {', '.join(MODES)}"
            )
        dist.check(self.distribution, *self.bounds(), where=self.where)

    @property
    def where(self) -> str:
        return f"ParamTerm {self.param}"

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the draw, as float arrays (scalars or (width,))."""
        return np.asarray(self.low, float), np.asarray(self.high, float)

    def __call__(self, sim: Sim, ids: np.ndarray, rng: np.random.Generator) -> None:
        nominal = sim.nominal(self.param)
        if split_address(self.param)[2] == "delay":
            check_delay(sim.model, sim.param(self.param), self.support(nominal)[1], self.where)
        sim.write(self.param, self.sample(nominal, rng, len(ids)), ids)

    def sample(self, nominal: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
        """(count, n, width) absolute values for a Param whose nominal is (n, width)."""
        nominal = np.asarray(nominal, float)
        n, width = nominal.shape
        x = dist.draw(self.distribution, *self.bounds(), rng, (count, n if self.per_element else 1, width))
        return np.broadcast_to(self._value(nominal, x), (count, n, width)).copy()

    def scaled(self, scale) -> ParamTerm:
        """The term for a robot of `transfer.scale.RobotScale` scale: offset and absolute bounds × the
        factor of the Param's unit (`robots.params.KINDS` dims); relative ("scale") bounds as they are."""
        from robots.params import KINDS

        kind, _, attr = split_address(self.param)
        factor = scale.factor(KINDS[kind][attr].dims)
        if self.mode == "scale" or factor == 1.0:
            return self
        low, high = self.bounds()
        return dataclasses.replace(self, low=(low * factor).tolist(), high=(high * factor).tolist())

    def support(self, nominal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(low_abs, high_abs), each (n, width): the interval the values stay in."""
        nominal = np.asarray(nominal, float)
        a, b = (np.broadcast_to(self._value(nominal, x), nominal.shape) for x in self.bounds())
        return np.minimum(a, b), np.maximum(a, b)

    def cdf(self, nominal: np.ndarray, values: np.ndarray) -> np.ndarray:
        """P(value <= values), elementwise; values (..., n, width) absolute, nominal (n, width)."""
        nominal = np.asarray(nominal, float)
        values = np.asarray(values, float)
        low, high = self.bounds()
        if self.mode == "offset":
            return dist.cdf(self.distribution, low, high, values - nominal)
        if self.mode == "absolute":
            return dist.cdf(self.distribution, low, high, values)
        safe = np.where(nominal == 0, 1.0, nominal)
        f = dist.cdf(self.distribution, low, high, values / safe)
        # nominal < 0 flips the order: P(nominal · x <= v) = P(x >= v / nominal)
        out = np.where(nominal > 0, f, 1.0 - f)
        return np.where(nominal == 0, (values >= 0).astype(float), out)

    def tv_distance(self, nominal: np.ndarray, target: np.ndarray, nbins: int = 20) -> np.ndarray:
        """(n, width) binned total-variation distance to target values (m, n, width).

        Bins span the union of this term's support and the targets' range, per element
        and component; 0 means the same binned distribution, 1 disjoint ones.
        """
        nominal = np.asarray(nominal, float)
        target = np.asarray(target, float).reshape(-1, *nominal.shape)
        lo, hi = self.support(nominal)
        lo, hi = np.minimum(lo, target.min(0)), np.maximum(hi, target.max(0))
        pad = np.where(hi > lo, 0.0, 1e-9 + 1e-6 * np.abs(lo))
        edges = np.linspace(lo - pad, hi + pad, nbins + 1)  # (nbins + 1, n, width)
        cdfs = self.cdf(nominal, edges)
        out = np.zeros(nominal.shape)
        for i, k in np.ndindex(*nominal.shape):
            out[i, k] = dist.binned_tv(cdfs[:, i, k], target[:, i, k], edges[:, i, k])
        return out

    def check(self, model: mujoco.MjModel) -> None:
        """UserError if the Param names nothing in model or the values would be invalid."""
        param = resolve(self.param, model)
        for bound in self.bounds():
            if bound.size not in (1, param.width):
                raise UserError(
                    f"{self.where}: bounds of {bound.size} values for a Param of width {param.width}; "
                    f"give one number or {param.width}"
                )
        nominal = param.nominal(model)
        lo, hi = self.support(nominal)
        check_nonnegative(param, lo, self.where)
        if param.attr == "delay":
            check_delay(model, param, hi, self.where)
        if self.mode == "scale" and not nominal.any():
            log.warning("%s: every nominal value is 0, so scaling changes nothing; use mode=absolute", self.where)

    def marginals(self, model: mujoco.MjModel | None = None) -> dict[str, ParamTerm]:
        """{address: ParamTerm} of every Param this term writes: itself."""
        return {self.param: self}

    def _value(self, nominal: np.ndarray, x: np.ndarray) -> np.ndarray:
        if self.mode == "scale":
            return nominal * x
        if self.mode == "offset":
            return nominal + x
        return x


def check_nonnegative(param: Param, low_abs: np.ndarray, where: str) -> None:
    """UserError if a quantity that must be >= 0 (NONNEGATIVE) could be drawn below 0."""
    if param.attr not in NONNEGATIVE.get(param.kind, ()):
        return
    bad = np.flatnonzero((low_abs < 0).any(axis=1))
    if len(bad):
        name = param.names[bad[0]]
        raise UserError(
            f"{where}: {param.kind} {name!r} {param.attr} could be drawn as {low_abs[bad[0]].min():g} < 0; "
            "narrow the bounds (scale factors and values must keep it >= 0)"
        )


def max_delay_s(model: mujoco.MjModel, actuator_ids: np.ndarray) -> np.ndarray:
    """Longest delay [s] each actuator's control history holds: (nsample - 1) · timestep."""
    nsample = model.actuator_history[np.asarray(actuator_ids), 0]
    return np.maximum(nsample - 1, 0) * model.opt.timestep


def check_delay(model: mujoco.MjModel, param: Param, high_abs: np.ndarray, where: str) -> None:
    """UserError if a delay exceeds an actuator's history buffer."""
    ids = np.array([model.actuator(name).id for name in param.names])
    limit = max_delay_s(model, ids)
    over = np.flatnonzero(high_abs[:, 0] > limit + 1e-9)
    if len(over):
        i = over[0]
        raise UserError(
            f"{where}: delay up to {high_abs[i, 0] * 1e3:g} ms, but actuator {param.names[i]!r} keeps "
            f"only {limit[i] * 1e3:g} ms of control history; raise max_delay_s of its actuators "
            "entry in the robot's robot.yaml, or lower the bound"
        )
