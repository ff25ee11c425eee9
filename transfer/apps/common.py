"""What every experiment app shares: Hydra wiring, run directory, results, errors.

    @hydra_app("run")
    def main(cfg: DictConfig, out: Path) -> dict:
        ...                       # build, run, print
        return {"speed_cm_s": 9.1}   # written to out/results.json

Each run writes `config.yaml` (the resolved config) before it starts and
`results.json` (every figure it printed) when it ends, both in Hydra's run directory.
A `UserError` becomes one line on stderr and exit status 1. In a multirun a failed job
(any exception) is recorded in its `error.txt` and the sweep goes on; re-running the
sweep into the same `hydra.sweep.dir` skips the jobs that already wrote `results.json`.
"""

from __future__ import annotations

import functools
import json
import logging
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError

CONFIG_DIR = str(Path(__file__).resolve().parents[2] / "configs")
log = logging.getLogger(__name__)

App = Callable[[DictConfig, Path], dict[str, Any]]


def hydra_app(config_name: str) -> Callable[[App], Callable[[], None]]:
    """Turn fn(cfg, out_dir) -> results into a Hydra main that writes its outputs."""

    def decorate(fn: App) -> Callable[[], None]:
        @hydra.main(version_base=None, config_path=CONFIG_DIR, config_name=config_name)
        @functools.wraps(fn)
        def task(cfg: DictConfig) -> None:
            hc = HydraConfig.get()
            out = Path(hc.runtime.output_dir)
            if hc.mode == RunMode.MULTIRUN and (out / "results.json").is_file():
                log.info("skipping %s: it finished in an earlier run of this sweep", out)
                return
            try:
                resolved = OmegaConf.to_container(cfg, resolve=True)
            except Exception as err:  # omegaconf raises many types for bad interpolations
                _fail(out, f"bad config: {err}", hc.mode)
                return
            (out / "config.yaml").write_text(OmegaConf.to_yaml(resolved))
            try:
                results = fn(cfg, out)
            except UserError as err:
                _fail(out, str(err), hc.mode)
                return
            except Exception:
                if hc.mode != RunMode.MULTIRUN:
                    raise
                # one broken job must not stop the sweep: record it, let the others run
                _fail(out, traceback.format_exc(), hc.mode)
                return
            (out / "error.txt").unlink(missing_ok=True)
            write_results(out, results)

        return task

    return decorate


def _fail(out: Path, message: str, mode: RunMode | None) -> None:
    (out / "error.txt").write_text(message + "\n")
    print(f"s2r: error: {message}", file=sys.stderr)
    if mode != RunMode.MULTIRUN:
        sys.exit(1)


def write_results(out: Path, results: dict[str, Any]) -> None:
    (out / "results.json").write_text(json.dumps(_jsonable(results), indent=2) + "\n")
    log.info("results in %s", out / "results.json")


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x


def parameter_set(cfg: DictConfig):
    """The ParameterSet of the `set={addr: value}` override (empty if none)."""
    from transfer.parameter_set import ParameterSet

    raw = cfg.get("set")
    if not raw:
        return ParameterSet()
    if not isinstance(raw, DictConfig):
        raise UserError(f"set={raw!r} is not a dict; write set={{body/trunk/mass:3.5}}")
    return ParameterSet.from_dict(to_dict(raw), name="set")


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
