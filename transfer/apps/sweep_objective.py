"""A sweep job's return value: one figure of its results.json, for sweepers that optimize.

    s2r experiment hopper_dr -m hydra/sweeper=search hydra.callbacks.objective.key=wide_error_m \\
        'source.vz0_m_s.0=interval(1.5,4.5)'

Hydra's Optuna sweeper scores a trial by what the job's task function returns. Every
`s2r` app returns nothing and writes its figures to `results.json` instead; this Hydra
callback (`hydra.callbacks.objective`, set by configs/hydra/sweeper/search.yaml) reads
`key` from there after each job and makes it the job's return value. `key` is a dotted
path into results.json (`wide_error_m`, `wide_error_m_ci.1`, `rows.0.speed_cm_s`).

It runs where the job runs (this process, a joblib or Ray worker, a Slurm node) and
changes nothing on disk. A job skipped by a re-run of the sweep (its results.json was
there) is scored from that file like a fresh one. A job that wrote no results.json (its
`error.txt` says why), a key results.json lacks, and a value that is no finite number
(NaN is written as null) become a failed job whose error says which: Optuna records the
trial as failed and the sweep stops unless `hydra.sweeper.max_failure_rate` allows it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from robots.errors import UserError, did_you_mean


class Objective(Callback):
    """Set each finished job's return value to the number at `key` in its results.json."""

    def __init__(self, key: str) -> None:
        self.key = str(key)

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        if job_return.status != JobStatus.COMPLETED or job_return.hydra_cfg is None:
            return  # an exception the app let through: Hydra reports it already
        out = Path(job_return.hydra_cfg.hydra.runtime.output_dir)
        try:
            job_return.return_value = objective_value(out, self.key)
        except UserError as err:
            job_return.status = JobStatus.FAILED
            job_return.return_value = err


def objective_value(out: Path, key: str) -> float:
    """The finite number at dotted `key` in out/results.json.

    Raises:
        UserError: no results.json (with the last line of error.txt), no such key (with
            the keys there), or a value that is not a finite number.
    """
    path = out / "results.json"
    if not path.is_file():
        error = out / "error.txt"
        why = error.read_text().strip().splitlines()[-1:] if error.is_file() else []
        raise UserError(f"{out}: no results.json, so no objective" + (f" (error.txt: {why[0]})" if why else ""))
    node: Any = json.loads(path.read_text())
    walked: list[str] = []
    for part in key.split("."):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            node = node[int(part)]
        else:
            where = ".".join(walked) or "results.json"
            options = [str(k) for k in node] if isinstance(node, dict) else []
            shown = f"; keys: {', '.join(options)}" if options else f" (a {type(node).__name__})"
            raise UserError(f"objective key {key!r}: {where} has no {part!r}{did_you_mean(part, options)}{shown}")
        walked.append(part)
    if isinstance(node, bool) or not isinstance(node, int | float) or not math.isfinite(node):
        raise UserError(f"objective key {key!r} in {path} is {node!r}: an objective is a finite number")
    return float(node)
