"""build_dr: the `dr` config group -> a DR, a frozen set of named terms.

    dr = build_dr(cfg.dr, model=sim_model, scale=RobotScale.of(graph))  # entries -> terms, sized, checked
    sim = Sim(graph, num_envs, terrain=dr.terrain().sample_boards(num_envs, rng) if dr.terrain() else None,
              reset_hooks=dr.reset_hooks(), step_hooks=dr.step_hooks(), seed=cfg.seed)
    noise = dr.observation_noise()            # for the policy env, or None

A `dr` config maps entry names to terms, each a `_target_` and its fields:

    trunk_mass: {_target_: transfer.dr.ParamTerm, param: body/trunk/mass, low: 0.9, high: 1.25}

so the command line reaches every field (`dr.trunk_mass.high=1.3`) and drops an entry
with `dr.trunk_mass=null`. The caller's config is not modified. Mistakes are one-line
`UserError`s that start with the entry (`dr.trunk_mass: ...`): an unknown or missing
field (with close matches and the valid fields), an unknown `_target_`, bad bounds, and,
with a model, a Param that names nothing, invalid values (negative masses, delays past
the history buffer) and two entries writing the same Param element (the later would
silently win). At most one entry may be a `Curriculum`; it is `DR.curriculum`.

A term is a reset hook `(sim, ids, rng) -> None` (callable), and may have a step hook
`step(sim, rng)`, a `check(model)` and `marginals(model) -> {address: ParamTerm}`; the
observation noise, the perception terms and the terrain terms (`TerrainTerm`, the per-environment
curriculum `TerrainLevels`; at most one of them) are neither hook, see their modules.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import mujoco
from hydra.errors import InstantiationException
from hydra.utils import get_object, instantiate
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError, check_keys, did_you_mean
from robots.params import resolve
from transfer.dr.boards import TerrainTerm
from transfer.dr.curriculum import Curriculum, widen
from transfer.dr.disturbances import ObservationNoise
from transfer.dr.param_terms import ParamTerm
from transfer.dr.perception import Perception
from transfer.dr.terrain_levels import TerrainLevels

TERMS = ("ParamTerm", "InertiaTerm", "Push", "GravityTilt", "ObservationNoise", "ScanNoise", "MapOffset",
         "ScanLatency", "ScanDropout", "TerrainTerm", "TerrainLevels", "Curriculum")
"""Term classes of `transfer.dr`, named in `_target_: transfer.dr.<name>`."""


@dataclass(frozen=True)
class DR:
    """Named DR terms, in config order, and an optional curriculum."""

    terms: Mapping[str, Any] = field(default_factory=dict)
    curriculum: Curriculum | None = None

    def reset_hooks(self) -> tuple:
        """Terms to run on reset, `(sim, ids, rng) -> None`, for `Sim(reset_hooks=...)`."""
        return tuple(t for t in self.terms.values() if callable(t))

    def step_hooks(self) -> tuple:
        """`(sim, rng) -> None` hooks to run before each control step (pushes)."""
        return tuple(t.step for t in self.terms.values() if callable(getattr(t, "step", None)))

    def param_terms(self) -> dict[str, Any]:
        """Entries that write Params (ParamTerm, InertiaTerm), by entry name."""
        return {k: t for k, t in self.terms.items() if hasattr(t, "marginals")}

    def marginals(self, model: mujoco.MjModel) -> dict[str, ParamTerm]:
        """{'entry' or 'entry:address': ParamTerm} per Param address written, for listings and TV."""
        out = {}
        for name, term in self.param_terms().items():
            parts = term.marginals(model)
            for address, marginal in parts.items():
                out[name if len(parts) == 1 else f"{name}:{address}"] = marginal
        return out

    def observation_noise(self) -> ObservationNoise | None:
        return next((t for t in self.terms.values() if isinstance(t, ObservationNoise)), None)

    def perception(self) -> Perception | None:
        """The perception terms' state for one env (`transfer.dr.perception`), or None without any."""
        perception = Perception.of(self)
        return perception if perception.active else None

    def terrain(self) -> TerrainTerm | None:
        return next((t for t in self.terms.values() if isinstance(t, TerrainTerm)), None)

    def terrain_levels(self) -> TerrainLevels | None:
        """The per-environment terrain curriculum (`transfer.dr.terrain_levels`), or None."""
        return next((t for t in self.terms.values() if isinstance(t, TerrainLevels)), None)

    def widened(self, factor: float, only: Sequence[str] | None = None) -> DR:
        """Every term (or those named in only) widened by factor (`transfer.dr.curriculum.widen`)."""
        return dataclasses.replace(self, terms={k: widen(t, factor) if only is None or k in only else t
                                                for k, t in self.terms.items()})

    def scaled(self, scale) -> DR:
        """Every term that has `scaled` carried to a robot of `transfer.scale.RobotScale` scale (LittleDog: itself)."""
        return dataclasses.replace(self, terms={k: t.scaled(scale) if hasattr(t, "scaled") else t
                                                for k, t in self.terms.items()})

    def check(self, model: mujoco.MjModel) -> None:
        """UserError naming the entry if a term does not fit model, or two write one element."""
        owner: dict[tuple[str, str, str], str] = {}
        for name, term in self.terms.items():
            with _entry(name):
                if hasattr(term, "check"):
                    term.check(model)
                for address in getattr(term, "marginals", lambda m: {})(model):
                    param = resolve(address, model)
                    for elem in param.names:
                        key = (param.kind, elem, param.attr)
                        if key in owner and owner[key] != name:
                            raise UserError(
                                f"both dr.{owner[key]} and dr.{name} randomize {param.kind} {elem!r} "
                                f"{param.attr}; the later would overwrite the earlier: narrow one regex"
                            )
                        owner[key] = name


def build_dr(cfg_dr: DictConfig | Mapping[str, Any] | None, model: mujoco.MjModel | None = None,
             scale: Any = None) -> DR:
    """Instantiate every entry of a `dr` config, carried to a robot's `scale` (`transfer.scale.RobotScale`,
    `DR.scaled`) if given; with a model, also `DR.check` it."""
    if cfg_dr is None:
        return DR()
    raw = OmegaConf.to_container(cfg_dr, resolve=True) if isinstance(cfg_dr, DictConfig) else dict(cfg_dr)
    if not isinstance(raw, dict):
        raise UserError(f"dr={raw!r} is not a mapping of entry names to terms")
    terms: dict[str, Any] = {}
    curriculum = None
    for key, entry in raw.items():
        name = str(key)
        if entry is None:
            continue
        with _entry(name):
            term = _instantiate(entry)
        if isinstance(term, Curriculum):
            if curriculum is not None:
                raise UserError(f"dr.{name}: a second Curriculum; a DR has at most one")
            curriculum = term
        else:
            terms[name] = term
    boards = [k for k, t in terms.items() if isinstance(t, (TerrainTerm, TerrainLevels))]
    if len(boards) > 1:
        raise UserError(f"dr.{boards[1]}: a second terrain entry beside dr.{boards[0]}; keep one "
                        f"(drop the other with dr.{boards[0]}=null)")
    dr = DR(terms, curriculum)
    if scale is not None:
        dr = dr.scaled(scale)
    if model is not None:
        dr.check(model)
    return dr


def _instantiate(entry: Any) -> Any:
    if not isinstance(entry, Mapping):
        raise UserError(f"{entry!r} is not a term; write {{_target_: transfer.dr.ParamTerm, param: ..., low: ..., high: ...}}")
    target = entry.get("_target_")
    if not target:
        raise UserError(f"no _target_; one of {', '.join('transfer.dr.' + t for t in TERMS)}")
    cls = _locate(str(target))
    params = inspect.signature(cls).parameters
    given = [k for k in entry if not k.startswith("_")]
    check_keys(given, list(params), f"{cls.__name__}")
    missing = [p for p, v in params.items() if v.default is inspect.Parameter.empty and p not in given]
    if missing:
        raise UserError(f"{cls.__name__}: missing {', '.join(map(repr, missing))}; fields: {', '.join(params)}")
    try:
        return instantiate(dict(entry), _convert_="all")
    except InstantiationException as err:
        cause = err.__cause__
        if isinstance(cause, UserError):
            raise cause from None
        if isinstance(cause, (TypeError, ValueError)):  # e.g. low: abc
            raise UserError(f"{cls.__name__}: bad value in {dict(entry)} ({cause})") from None
        raise


def _locate(target: str) -> Any:
    try:
        return get_object(target)
    except Exception:  # hydra raises ImportError or ValueError, wrapped differently by version
        options = [f"transfer.dr.{t}" for t in TERMS]
        raise UserError(f"cannot import _target_ {target!r}{did_you_mean(target, options)}; terms: {', '.join(options)}") from None


@contextmanager
def _entry(name: str) -> Iterator[None]:
    """Prefix UserErrors raised inside with `dr.<name>: `."""
    try:
        yield
    except UserError as err:
        if str(err).startswith("both dr."):
            raise
        raise UserError(f"dr.{name}: {err}") from None
