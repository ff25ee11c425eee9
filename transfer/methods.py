"""Method: what a results table compares, a name and a controller factory.

    trot = Method.from_controller_config(cfg.controller)             # a baseline: 'trot'
    toy = Method.from_controller_config({"_target_": "mymod.Toy"}, name="toy")
    rows = evaluate_methods(graph, target, [trot, toy], episodes=10, seed=0)

A method's controller factory is `(graph, model) -> controller`, the controller being
`(time_s, qpos, qvel) -> set-points` over all environments (`transfer.episodes.Controller`).
A baseline comes from a controller config (`_target_` and its arguments; the factory
calls it with `graph=` and `model=`); a trained policy from its run's own metadata
(`policies.deploy.from_run`: the run records its method, `dr`, `none`, `sysid`,
`adaptive`). A new transfer method is therefore one module (its controller) and one
config, given to `s2r eval methods={name: {_target_: ...}}` or as a file in
`configs/controller/`, and shows up as a row of every table.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError
from transfer.config_nodes import instantiate

log = logging.getLogger(__name__)

ControllerFactory = Callable[[Any, Any], Any]
"""(graph, model) -> controller; see the module docstring."""


@dataclass(frozen=True)
class Method:
    """One row of a results table: its name, and how to build its controller for a robot and model."""

    name: str
    make_controller: ControllerFactory

    @staticmethod
    def from_controller_config(node: Mapping | DictConfig, name: str | None = None) -> Method:
        """A method from a controller config; its name defaults to the class's, less 'Controller' ('trot'),
        and less 'terrain' for a blind one (`blind: true`: 'crawl')."""
        cfg = node if isinstance(node, DictConfig) else OmegaConf.create(dict(node))
        target = cfg.get("_target_")
        if not isinstance(target, str) or not target:
            raise UserError(f"method {name or '?'}: a controller config needs _target_ (module.Class or module.function)")
        label = name or target.rsplit(".", 1)[-1].removesuffix("Controller").lower()
        if name is None and cfg.get("blind"):
            label = label.removeprefix("terrain")
        return Method(label, lambda graph, model: instantiate(cfg, graph=graph, model=model))


def unique(methods: Iterable[Method]) -> list[Method]:
    """methods, refusing two of one name (they would be merged in every table)."""
    out: list[Method] = []
    for m in methods:
        if any(o.name == m.name for o in out):
            raise UserError(f"two methods are named {m.name!r}; name them apart (runs={{a: ..., b: ...}})")
        out.append(m)
    return out
