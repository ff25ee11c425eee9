"""What every experiment app shares: Hydra wiring, run directory, results, errors.

    @hydra_app("run")
    def main(cfg: DictConfig, out: Path) -> dict:
        ...                       # build, run, print
        return {"speed_cm_s": 9.1}   # written to out/results.json

Each run writes `config.yaml` (the resolved config) and `provenance.json` (the code
revision and the installed versions) before it starts and `results.json` (every figure it
printed) when it ends, all in Hydra's run directory.
A `UserError` becomes one line on stderr and exit status 1. In a multirun a failed job
(any exception) is recorded in its `error.txt` and the sweep goes on; re-running the
sweep into the same `hydra.sweep.dir` skips the jobs that already wrote `results.json`.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from robots.errors import UserError
from transfer.apps.config_checks import check_config
from transfer.files import RunDirLock, atomic_write_text, provenance, write_json

CONFIG_DIR = str(Path(__file__).resolve().parents[2] / "configs")
log = logging.getLogger(__name__)
# default run directories are <app>/<second>_<pid>: two runs started in the same second get two
OmegaConf.register_new_resolver("pid", lambda: str(os.getpid()), use_cache=True, replace=True)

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
            if hc.mode == RunMode.MULTIRUN:
                exit_with_parent()
            lock = RunDirLock(out)
            try:
                lock.acquire()
            except UserError as err:
                print(f"s2r: error: {err}", file=sys.stderr)  # the directory is another run's: write nothing
                if hc.mode != RunMode.MULTIRUN:
                    sys.exit(1)
                return
            try:
                _run(fn, cfg, out, hc.mode, config_name)
            finally:
                lock.release()

        return task

    return decorate


def _run(fn: App, cfg: DictConfig, out: Path, mode: RunMode | None, app: str) -> None:
    try:
        resolved = OmegaConf.to_container(cfg, resolve=True)
    except Exception as err:  # omegaconf raises many types for bad interpolations
        _fail(out, f"bad config: {err}", mode)
        return
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(resolved))
    write_json(out / "provenance.json", provenance())
    try:
        check_config(cfg, app)
        results = fn(cfg, out)
    except UserError as err:
        _fail(out, str(err), mode)
        return
    except Exception:  # a bug, not a user's mistake: re-raised, except inside a sweep
        if mode != RunMode.MULTIRUN:
            raise
        # one broken job must not stop the sweep: its traceback goes to its error.txt, the others run
        _fail(out, traceback.format_exc(), mode)
        return
    (out / "error.txt").unlink(missing_ok=True)
    write_results(out, results)


def _fail(out: Path, message: str, mode: RunMode | None) -> None:
    (out / "error.txt").write_text(message + "\n")
    print(f"s2r: error: {message}", file=sys.stderr)
    if mode != RunMode.MULTIRUN:
        sys.exit(1)


def compose(config_name: str, overrides: list[str]):
    """hydra.compose inside a running app, on the app's own search path (user and generated configs)."""
    from hydra import compose as hydra_compose

    search = list(HydraConfig.get().searchpath) if HydraConfig.initialized() else []
    extra = [f"hydra.searchpath=[{','.join(search)}]"] if search else []
    return hydra_compose(config_name=config_name, overrides=[*overrides, *extra])


def target_config(robot: str, name: str):
    """The composed config of target `name` for robot (its own file, a user's, or a generated one)."""
    return compose("eval", [f"robot={robot}", f"target={name}"]).target


def write_results(out: Path, results: dict[str, Any]) -> None:
    """results.json, atomically; NaN and infinities become null (JSON has no such numbers)."""
    write_json(out / "results.json", results)
    log.info("results in %s", out / "results.json")


_PARENT_WATCH: list[int] = []


def exit_with_parent(poll_s: float = 0.5) -> None:
    """In a sweep's worker process: exit as soon as the process that started it is gone.

    joblib's loky workers outlive a `kill -9` of the sweep and would go on running (and
    later race a re-run of) its jobs. A daemon thread per worker polls the parent PID; when
    the worker is re-parented it ends the process at once. No-op in the main process.
    """
    import multiprocessing
    import threading
    import time

    parent_process = multiprocessing.parent_process()
    if parent_process is None or parent_process.pid is None or _PARENT_WATCH:
        return
    parent = parent_process.pid
    _PARENT_WATCH.append(parent)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        os._exit(1)

    threading.Thread(target=watch, name="s2r-exit-with-parent", daemon=True).start()
