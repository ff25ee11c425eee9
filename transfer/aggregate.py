"""`s2r report DIR`: one per-body × target × method report over every run under DIR.

    s2r eval -m hydra/launcher=local robot=hopper,littledog hydra.sweep.dir=multirun/cmp
    s2r report multirun/cmp          # -> multirun/cmp/report/{report.md,results.json,...}

Collects the per-episode rows (`episodes.json`) of every finished run below DIR, lists
the runs that failed (their `error.txt`) without stopping, and writes the combined
report (`transfer.report.write_report`) and `results.json` (`rows`, `pairwise`,
`failed`) into DIR/report (or --out).
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from robots.errors import UserError
from transfer.report import format_table, write_report

log = logging.getLogger(__name__)


def collect(root: Path) -> tuple[list[dict], list[dict]]:
    """(episode rows of finished runs, [{run, error}] of failed ones) below root."""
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
        rows.extend(data if isinstance(data, list) else data.get("rows", []))
    for path in sorted(root.rglob("error.txt")):
        lines = path.read_text().strip().splitlines()
        failed.append({"run": str(path.parent), "error": lines[-1] if lines else "failed"})
    return rows, failed


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="s2r report", description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path, help="a run or multirun directory")
    parser.add_argument("--out", type=Path, default=None, help="default: DIR/report")
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap and permutation tests")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")
    if not args.dir.is_dir():
        raise UserError(f"{args.dir}: no such directory (give a run or multirun directory)")
    rows, failed = collect(args.dir)
    if not rows:
        raise UserError(f"{args.dir}: no finished evaluation runs (episodes.json) below it")
    out = args.out or args.dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    # the same episode may come from two runs (a re-run sweep): keep the first
    seen, unique = set(), []
    for r in rows:
        key = (r["robot"], r["target"], r["member"], r["method"], r["episode"])
        if key not in seen:
            seen.add(key)
            unique.append(r)
    report = write_report(unique, out, f"report of {args.dir}", np.random.default_rng(args.seed))
    print(format_table(report["rows"]))
    for f in failed:
        print(f"FAILED {f['run']}: {f['error']}")
    results = {**report, "failed": failed}
    (out / "results.json").write_text(json.dumps(results, indent=2, default=float) + "\n")
    print(f"report in {out / 'report.md'}; {len(unique)} episodes, {len(failed)} failed runs")
