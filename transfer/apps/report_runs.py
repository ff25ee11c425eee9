"""`s2r report DIR`: one per-body × target × method report over every run under DIR.

    s2r eval -m hydra/launcher=local robot=hopper,littledog hydra.sweep.dir=multirun/cmp
    s2r report multirun/cmp          # -> multirun/cmp/report/{report.md,report.html,results.json,...}

Collects the per-episode rows (`episodes.json`) of every finished run below DIR, lists
the runs that failed (their `error.txt`) without stopping, and writes the combined
report (`transfer.report.write_report`) and `results.json` (`rows`, `pairwise`,
`failed`) into DIR/report (or --out).
With `--tensorboard` the table also goes to DIR/tensorboard as TensorBoard hparams, one
session per row with the runs' Hydra overrides as hparams (`transfer.tb_hparams`).

Runs are told apart by their resolved config (`config.yaml`: every override, the seed
included, less where the run wrote its outputs): episodes of two runs with the same
config are the same episodes (a sweep re-run into another directory) and count once;
episodes of runs that differ in anything, a seed say, all count.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from robots.errors import UserError
from transfer.files import write_json
from transfer.report import format_table, write_report

log = logging.getLogger(__name__)


# keys of a resolved config that say where a run wrote, not what it ran
WHERE_KEYS = ("run_dir", "out", "hydra")


def run_key(run_dir: Path) -> str:
    """What a run ran: a digest of its config.yaml without WHERE_KEYS; its path if it has none."""
    import hashlib

    import yaml

    path = run_dir / "config.yaml"
    if not path.is_file():
        return str(run_dir.resolve())
    cfg = yaml.safe_load(path.read_text()) or {}
    what = {k: v for k, v in cfg.items() if k not in WHERE_KEYS} if isinstance(cfg, dict) else cfg
    return hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_overrides(run_dir: Path) -> dict[str, str]:
    """key -> value (as typed) of the run's Hydra overrides (`.hydra/overrides.yaml`) less WHERE_KEYS; {} without."""
    import yaml

    path = run_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return {}
    out = {}
    for item in yaml.safe_load(path.read_text()) or []:
        key, sep, value = str(item).partition("=")
        key = key.lstrip("+")
        if sep and not key.startswith("~") and key.split(".")[0] not in WHERE_KEYS:
            out[key] = value
    return out


def run_overrides_by_key(root: Path) -> dict[str, dict[str, str]]:
    """`run_overrides` of every finished run below root (as `collect` finds them), by `run_key`."""
    return {run_key(p.parent): run_overrides(p.parent) for p in sorted(root.rglob("episodes.json"))
            if "report" not in p.relative_to(root).parts[:1]}


def collect(root: Path) -> tuple[list[dict], list[dict]]:
    """(episode rows of finished runs, each with its `run_key`, [{run, error}] of failed ones) below root."""
    rows: list[dict] = []
    failed: list[dict] = []
    for path in sorted(root.rglob("episodes.json")):
        if "report" in path.relative_to(root).parts[:1]:
            continue
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as err:
            failed.append({"run": str(path.parent), "error": f"unreadable episodes.json: {err}"})
            continue
        key = run_key(path.parent)
        rows.extend({**r, "run_key": key} for r in (data if isinstance(data, list) else data.get("rows", [])))
    for path in sorted(root.rglob("error.txt")):
        lines = path.read_text().strip().splitlines()
        failed.append({"run": str(path.parent), "error": lines[-1] if lines else "failed"})
    return rows, failed


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="s2r report", description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path, help="a run or multirun directory")
    parser.add_argument("--out", type=Path, default=None, help="default: DIR/report")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap and permutation tests")
    parser.add_argument("--tensorboard", action="store_true",
                        help="also export the table as TensorBoard hparams into DIR/tensorboard")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    if not args.dir.is_dir():
        raise UserError(f"{args.dir}: no such directory (give a run or multirun directory)")
    rows, failed = collect(args.dir)
    if not rows:
        raise UserError(f"{args.dir}: no finished evaluation runs (episodes.json) below it")
    out = args.out or args.dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    # the same episode may come from two runs of one config (a re-run sweep): keep the first
    seen, unique = set(), []
    for r in rows:
        key = (r["run_key"], r["robot"], r["target"], r["member"], r["method"], r["episode"])
        if key not in seen:
            seen.add(key)
            unique.append(r)
    report = write_report(unique, out, f"report of {args.dir}", np.random.default_rng(args.seed))
    print(format_table(report["rows"]))
    for f in failed:
        print(f"FAILED {f['run']}: {f['error']}")
    results = {**report, "failed": failed}
    write_json(out / "results.json", results)
    print(f"report in {out / 'report.md'}; {len(unique)} episodes, {len(failed)} failed runs")
    if args.tensorboard:
        from transfer.tb_hparams import write_hparams

        tb = args.dir / "tensorboard"
        write_hparams(report["rows"], unique, run_overrides_by_key(args.dir), tb)
        print(f"TensorBoard hparams of {len(report['rows'])} rows in {tb}: tensorboard --logdir {tb}")
