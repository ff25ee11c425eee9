"""Plain values out of a composed config: a node as a dict, the terrain group, the `set=` override.

    to_dict(cfg.task)          # {} for None; a UserError for a non-mapping
    terrain_spec(cfg)          # None for flat ground
    parameter_set(cfg)         # the ParameterSet of set={addr: value}
    set_values(cfg)            # its raw entries, for Target.with_set
    instantiate(cfg.controller, graph=g, model=m)   # a target's UserError stays one line

Library code receives configs from the apps (which compose them) and reads them here.
"""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError


def parameter_set(cfg: DictConfig):
    """The ParameterSet of the `set={addr: value}` override (empty if none)."""
    from transfer.parameter_set import ParameterSet

    raw = cfg.get("set")
    if not raw:
        return ParameterSet()
    if not isinstance(raw, DictConfig):
        raise UserError(f"set={raw!r} is not a dict; write set={{body/trunk/mass:3.5}}")
    return ParameterSet.from_dict(to_dict(raw), name="set")


def set_values(cfg: DictConfig) -> dict[str, Any]:
    """The raw entries of `set={addr: value}` ({} if none), checked as a ParameterSet: for `Target.with_set`."""
    return to_dict(cfg.get("set")) if parameter_set(cfg) else {}


def to_dict(node) -> dict[str, Any]:
    """A DictConfig as a plain dict (resolved); {} for None."""
    if node is None:
        return {}
    out = OmegaConf.to_container(node, resolve=True)
    if not isinstance(out, dict):
        raise UserError(f"expected a mapping, got {out!r}")
    return {str(k): v for k, v in out.items()}


def terrain_spec(cfg: DictConfig):
    """The TerrainSpec of the `terrain` config group (None for flat ground)."""
    from transfer.terrain import TerrainSpec

    t = cfg.get("terrain")
    if t is None or t.kind == "flat":
        return None
    return TerrainSpec(kind=t.kind, height_cm=float(t.height_cm), seed=int(t.seed))


def instantiate(cfg: Any, **kwargs: Any) -> Any:
    """hydra.utils.instantiate, with a UserError raised by the target itself kept one line."""
    import hydra
    from hydra.errors import InstantiationException

    try:
        return hydra.utils.instantiate(cfg, **kwargs)
    except InstantiationException as err:
        if isinstance(err.__cause__, UserError):
            raise err.__cause__ from None
        raise
