"""A report's per-body table as TensorBoard hparams: one session per summary row.

    paths = write_hparams(summary_rows, episodes, {run_key: {"seed": "1"}}, Path("sweep/tensorboard"))
    tensorboard --logdir sweep/tensorboard     # HPARAMS tab: robot, target, member, method, overrides

`summary_rows` are `transfer.report.summarize_rows` rows, `episodes` the episode rows
they summarize, each with its run's `run_key` (`transfer.apps.report_runs`), and
`overrides` the Hydra overrides of each run (key -> value as typed). A row's hparams are
its `IDENTITY` (robot, target, member, method), `pooled`, and every override key of the
sweep: the values the row's runs gave it, comma-joined as in Hydra's sweep syntax ("" if
none of them set it). Every row carries the same hparam names with the values of all
rows as their discrete domain, so TensorBoard's table and filters cover the sweep. The
metrics are `METRICS` (success rate in [0, 1], speed [cm/s]; a row without speed logs NaN).

Each row is a run directory `<index>_<robot>_<target>_<member>_<method>` of out_dir; the
event files of an earlier export in out_dir are deleted first, so a re-export replaces it.
"""

from __future__ import annotations

import re
from pathlib import Path

from transfer.report import IDENTITY, POOLED

METRICS = {"success_rate": "s2r/success_rate", "speed_cm_s": "s2r/speed_cm_s"}
"""Summary row key -> metric tag."""


def row_hparams(summary_rows: list[dict], episodes: list[dict], overrides: dict[str, dict[str, str]]) -> list[dict]:
    """The hparams of each summary row (see module docstring), in row order."""
    keys = sorted({k for o in overrides.values() for k in o} - set(IDENTITY) - {"pooled"})
    out = []
    for row in summary_rows:
        runs = {e.get("run_key") for e in episodes if _in_row(e, row)}
        hp: dict = {k: row[k] for k in IDENTITY}
        hp["pooled"] = bool(row.get("pooled", False))
        for k in keys:
            hp[k] = ",".join(sorted({overrides[r][k] for r in runs if r in overrides and k in overrides[r]}))
        out.append(hp)
    return out


def write_hparams(summary_rows: list[dict], episodes: list[dict], overrides: dict[str, dict[str, str]],
                  out_dir: Path) -> list[Path]:
    """One hparams session per summary row under out_dir; the run directories written."""
    from torch.utils.tensorboard import SummaryWriter
    from torch.utils.tensorboard.summary import hparams

    out_dir = Path(out_dir)
    for old in out_dir.rglob("events.out.tfevents.*"):
        old.unlink()
    rows_hp = row_hparams(summary_rows, episodes, overrides)
    domains = {k: sorted({hp[k] for hp in rows_hp}) for k, v in (rows_hp[0].items() if rows_hp else ())
               if isinstance(v, str)}
    paths = []
    for i, (row, hp) in enumerate(zip(summary_rows, rows_hp)):
        metrics = {tag: float("nan") if row.get(key) is None else float(row[key]) for key, tag in METRICS.items()}
        exp, ssi, sei = hparams(hp, metrics, domains)
        name = "_".join([f"{i:03d}", *(str(row[k]) for k in IDENTITY)])
        path = out_dir / re.sub(r"[^A-Za-z0-9_.=+-]", "_", name)
        with SummaryWriter(log_dir=str(path)) as w:
            for summary in (exp, ssi, sei):
                w.file_writer.add_summary(summary)
            for tag, value in metrics.items():
                w.add_scalar(tag, value, 0)
        paths.append(path)
    return paths


def _in_row(episode: dict, row: dict) -> bool:
    """Whether the summary row counts the episode (a pooled row: every member)."""
    return all(episode[k] == row[k] for k in IDENTITY if not (k == "member" and row[k] == POOLED))
