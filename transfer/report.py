"""Per-body evaluation reports: summaries with intervals, pairwise tests, files and plots.

    rng = np.random.default_rng(0)
    summary = summarize_rows(rows, rng)          # one row per robot × target × member × method
    tests = pairwise_tests(rows, rng)            # every method pair on every member
    log.info("\\n%s", format_table(summary))     # terminal table, one block per body
    out = write_report(rows, Path("out"), "Trot vs DR on LittleDog boards", rng)

Input is one dict per episode with at least `REQUIRED` keys, optionally the member
metadata `MEMBER_META` (`board` class, obstacle `height_cm`, `sweep_param`/`sweep_value`).
Results are reported per body and per member (e.g. one board), never only pooled: a
pooled score hides body-specific failures. Pooled rows (member = "all", `pooled: True`)
are added per robot × target × method; they treat episodes of all members as one sample.

Success rates carry 95 % Wilson intervals; means (speed, return) percentile-bootstrap
intervals. Pairwise tests compare every two methods on one robot × target × member:
Fisher's exact test on success and a permutation test on speed and on return (see
`transfer.stats`; the return tests draw after all speed tests).
Holm's correction runs over the method pairs of that member, separately for success and
speed: the family is "which methods differ on this board", as in the LittleDog reports.
The pooled tests (member "all", after the per-member ones) treat the episodes of all
members of a target as one sample, like the pooled rows. `class_rows` and `class_tests`
do the same per board class (member `class <board>`: e.g. every steps board of the
target), Holm over the pairs of one class, from draws after all the others.
`better` names the method with the higher success rate when that difference is
significant (Holm p < 0.05), else the faster one when speed differs significantly, else
None. `write_report` writes report.md and report.html, one page with the plots inlined
and sortable tables, from the same blocks (`transfer.html_report`).
All outputs are JSON-ready: NaN becomes None. Bootstrap and permutation draws come
from the given rng in input order, so the same rows and seed give the same report.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import logging
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from robots.errors import UserError, did_you_mean
from transfer import report_plots
from transfer.html_report import Block, Heading, Image, Items, Paragraph, Table, write_documents
from transfer.stats import bootstrap_mean_interval, compare_means, compare_rates, holm, wilson_interval

logger = logging.getLogger(__name__)

IDENTITY = ("robot", "target", "member", "method")
REQUIRED = IDENTITY + ("episode", "success", "speed_cm_s", "distance_m", "fell", "time_to_fall_s",
                       "tracking_error_cm_s", "return", "energy_j")
MEMBER_META = ("board", "height_cm", "sweep_param", "sweep_value")
POOLED = "all"
"""Member name of the pooled rows."""
ALPHA = 0.05


class ReportError(UserError, ValueError):
    """Malformed episode rows; a ValueError, and a one-line UserError for the CLI."""


@dataclasses.dataclass(frozen=True)
class PairTest:
    """Methods a and b on one robot × target × member; rates in [0, 1], speeds [cm/s]."""

    robot: str
    target: str
    member: str
    method_a: str
    method_b: str
    episodes_a: int
    episodes_b: int
    success_a: float
    success_b: float
    success_p: float
    success_p_holm: float
    speed_a: float | None
    speed_b: float | None
    speed_p: float | None
    speed_p_holm: float | None
    better_success: str | None
    better_speed: str | None
    better: str | None
    return_a: float | None = None
    return_b: float | None = None
    return_p: float | None = None
    return_p_holm: float | None = None


def _clean(v):
    """JSON-ready scalar: numpy scalars to Python, NaN and inf to None."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, tuple | list):
        return [_clean(x) for x in v]
    return v


def _check(rows: list[dict]) -> None:
    if not rows:
        raise ReportError("no episode rows to report")
    seen = set()
    for i, row in enumerate(rows):
        for key in REQUIRED:
            if key not in row:
                raise ReportError(f"episode row {i}: missing key {key!r}{did_you_mean(key, row)}; "
                                  f"required keys: {', '.join(REQUIRED)}")
        # rows of several runs (seeds of a sweep) carry their run's `run_key` (transfer.apps.report_runs)
        ident = tuple(row[k] for k in IDENTITY) + (row["episode"], row.get("run_key"))
        if ident in seen:
            raise ReportError(f"episode row {i}: duplicate episode {dict(zip(IDENTITY + ('episode', 'run_key'), ident))}")
        seen.add(ident)


def _group(rows: Iterable[dict], keys: tuple[str, ...]) -> dict[tuple, list[dict]]:
    """Rows by the values of keys, in order of first appearance."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in keys), []).append(row)
    return groups


def _values(group: list[dict], key: str) -> np.ndarray:
    return np.asarray([np.nan if r[key] is None else r[key] for r in group], dtype=float)


def _mean(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else None


def _summarize(key: tuple, group: list[dict], rng: np.random.Generator) -> dict:
    n = len(group)
    successes = sum(bool(r["success"]) for r in group)
    fell = np.asarray([bool(r["fell"]) for r in group])
    speed, ret = _values(group, "speed_cm_s"), _values(group, "return")
    row = dict(zip(IDENTITY, key))
    row.update(
        pooled=row["member"] == POOLED, episodes=n, successes=successes, success_rate=successes / n,
        success_ci=list(wilson_interval(successes, n)),
        speed_cm_s=_mean(speed), speed_ci=_clean(bootstrap_mean_interval(speed, rng)),
        distance_m=_mean(_values(group, "distance_m")), falls=int(fell.sum()),
        time_to_fall_s=_mean(_values(group, "time_to_fall_s")[fell]),
        tracking_error_cm_s=_mean(_values(group, "tracking_error_cm_s")),
        **{"return": _mean(ret)}, return_ci=_clean(bootstrap_mean_interval(ret, rng)),
        energy_j=_mean(_values(group, "energy_j")),
    )
    if row["pooled"]:
        row["members"] = list(dict.fromkeys(r["member"] for r in group))
        return row
    for meta in MEMBER_META:
        found = {_clean(r[meta]) for r in group if r.get(meta) is not None}
        if len(found) == 1:
            row[meta] = found.pop()
        elif found:
            logger.warning("%s: %s differs between episodes (%s); left out", key, meta, sorted(found, key=str))
    if row.get("height_cm") is not None and row.get("board") not in (None, "flat"):
        row["obstacle_height_cm"] = row["height_cm"]  # the LittleDog metric's x axis: a board's obstacle height
    return row


def summarize_rows(rows: list[dict], rng: np.random.Generator) -> list[dict]:
    """One summary per robot × target × member × method, then pooled rows (member "all").

    Raises:
        ReportError: if a row lacks a `REQUIRED` key or an episode appears twice.
    """
    _check(rows)
    if any(r["member"] == POOLED for r in rows):
        raise ReportError(f"member name {POOLED!r} is reserved for pooled rows; rename that member")
    out = [_summarize(k, g, rng) for k, g in _group(rows, IDENTITY).items()]
    by_method = _group(rows, ("robot", "target", "method"))
    out += [_summarize((r, t, POOLED, m), g, rng) for (r, t, m), g in by_method.items()]
    return out


CLASS_PREFIX = "class "
"""Member name prefix of the per-board-class rows and tests (`class steps`)."""


def _class_groups(rows: list[dict]) -> list[tuple[tuple, list[dict]]]:
    """((robot, target, 'class <board>'), episodes) for every board class of a target with a board."""
    keyed = [r for r in rows if r.get("board") not in (None, "flat")]
    return [((r, t, CLASS_PREFIX + str(b)), g) for (r, t, b), g in _group(keyed, ("robot", "target", "board")).items()]


def class_rows(rows: list[dict], rng: np.random.Generator) -> list[dict]:
    """One summary per robot × target × board class × method: that class's members pooled."""
    out = []
    for (robot, target, member), group in _class_groups(rows):
        for (method,), g in _group(group, ("method",)).items():
            row = _summarize((robot, target, POOLED, method), g, rng)
            row.update(member=member, board=member[len(CLASS_PREFIX):])
            out.append(row)
    return out


def class_tests(rows: list[dict], rng: np.random.Generator, alpha: float = ALPHA) -> list[dict]:
    """Every pair of methods on every board class of a target (its members pooled), Holm over one class's pairs."""
    _check(rows)
    return _tests(_class_groups(rows), rng, alpha)


def pairwise_tests(rows: list[dict], rng: np.random.Generator, alpha: float = ALPHA) -> list[dict]:
    """Every pair of methods on every robot × target × member, then pooled (member "all"), Holm-adjusted."""
    _check(rows)
    groups = list(_group(rows, IDENTITY[:3]).items())
    groups += [((r, t, POOLED), g) for (r, t), g in _group(rows, ("robot", "target")).items()]
    return _tests(groups, rng, alpha)


def _tests(groups: list, rng: np.random.Generator, alpha: float) -> list[dict]:
    out: list[dict] = []
    for (robot, target, member), group in groups:
        by_method = _group(group, ("method",))
        pairs = list(itertools.combinations(by_method, 2))
        raw = []
        for (a,), (b,) in pairs:
            ga, gb = by_method[(a,)], by_method[(b,)]
            sa, sb = (sum(bool(r["success"]) for r in g) for g in (ga, gb))
            xa, xb = _values(ga, "speed_cm_s"), _values(gb, "speed_cm_s")
            raw.append((a, b, len(ga), len(gb), sa / len(ga), sb / len(gb), compare_rates(sa, len(ga), sb, len(gb)),
                        _mean(xa), _mean(xb), compare_means(xa, xb, rng)))
        success_holm, speed_holm = holm([r[6] for r in raw]), holm([r[9] for r in raw])
        for (a, b, na, nb, ra, rb, ps, va, vb, pv), hs, hv in zip(raw, success_holm, speed_holm):
            better_success = (a if ra > rb else b) if hs < alpha else None
            better_speed = None
            if va is not None and vb is not None and hv < alpha:  # hv is NaN without speeds
                better_speed = a if va > vb else b
            test = PairTest(robot, target, member, a, b, na, nb, ra, rb, ps, hs, va, vb, _clean(pv), _clean(hv),
                            better_success, better_speed, better_success or better_speed)
            out.append(dataclasses.asdict(test))
    by_key = _group(out, ("robot", "target", "member"))
    for (robot, target, member), group in groups:
        by_method = _group(group, ("method",))
        tests = by_key.get((robot, target, member), [])
        raw_p = []
        for t in tests:
            xa, xb = _values(by_method[(t["method_a"],)], "return"), _values(by_method[(t["method_b"],)], "return")
            t.update(return_a=_mean(xa), return_b=_mean(xb), return_p=_clean(compare_means(xa, xb, rng)))
            raw_p.append(np.nan if t["return_p"] is None else t["return_p"])
        for t, h in zip(tests, holm(raw_p)):
            t["return_p_holm"] = _clean(h)
    return out


def format_pairwise(tests: list[dict], member: str = POOLED, method: str | None = None) -> str:
    """One line per test of member (default the pooled ones), optionally only those involving method."""
    lines = []
    for t in tests:
        if t["member"] != member or (method is not None and method not in (t["method_a"], t["method_b"])):
            continue
        lines.append(f"{t['robot']} / {t['target']} / {member}: {t['method_a']} vs {t['method_b']}   success "
                     f"{100 * t['success_a']:.1f}% vs {100 * t['success_b']:.1f}% (Fisher p={_fmt(t['success_p'], '.3g')}, "
                     f"Holm {_fmt(t['success_p_holm'], '.3g')})   return {_fmt(t['return_a'], '.2f')} vs "
                     f"{_fmt(t['return_b'], '.2f')} (permutation p={_fmt(t['return_p'], '.3g')})")
    return "\n".join(lines)


def format_classes(classes: list[dict], class_pairs: list[dict]) -> str:
    """One line per robot × target × board class: every method's pooled success, then its pairwise tests."""
    lines = []
    for (robot, target, member), group in _group(classes, ("robot", "target", "member")).items():
        cells = "   ".join(f"{r['method']} {_rate(r)}" for r in group)
        tests = [t for t in class_pairs if (t["robot"], t["target"], t["member"]) == (robot, target, member)]
        ps = "; ".join(f"{t['method_a']} vs {t['method_b']} Fisher p={_fmt(t['success_p'], '.3g')}" for t in tests)
        lines.append(f"{robot} / {target} / {member[len(CLASS_PREFIX):]}: {cells}" + (f"   ({ps})" if ps else ""))
    return "\n".join(lines)


def _fmt(v, spec: str = ".1f") -> str:
    return "-" if v is None else format(v, spec)


def _rate(row: dict) -> str:
    lo, hi = row["success_ci"]
    return f"{100 * row['success_rate']:.0f}% [{100 * lo:.0f}–{100 * hi:.0f}]"


def _with_ci(mean, ci) -> str:
    return "-" if mean is None else f"{mean:.1f} [{_fmt(ci[0])}–{_fmt(ci[1])}]"


def format_table(summary_rows: list[dict]) -> str:
    """Fixed-width table per robot × target: member rows × method columns, `rate [lo–hi]  speed`."""
    blocks = []
    for (robot, target), group in _group(summary_rows, ("robot", "target")).items():
        methods = list(dict.fromkeys(r["method"] for r in group))
        members = list(dict.fromkeys(r["member"] for r in group if not r["pooled"])) + [POOLED]
        parts = {(r["member"], r["method"]): (_rate(r), _fmt(r["speed_cm_s"])) for r in group}
        cols = []
        for m in methods:
            cells = [parts.get((k, m), ("-", "")) for k in members]
            wr, ws = max(len(c[0]) for c in cells), max(len(c[1]) for c in cells)
            width = max(len(m), wr + 2 + ws)
            cols.append([f"{m:<{width}}"] + [f"{f'{r:<{wr}}  {s:>{ws}}':<{width}}" for r, s in cells])
        labels = ["member"] + members[:-1] + [f"{POOLED} (pooled)"]
        w0 = max(map(len, labels))
        lines = [f"{robot} / {target}   (success % [95% Wilson]  speed cm/s)"]
        lines += ["   ".join([f"{lab:<{w0}}"] + [c[i] for c in cols]) for i, lab in enumerate(labels)]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def _document(title: str, summary: list[dict], pairwise: list[dict], plots: dict[str, bool],
              classes: Sequence[dict] = (), class_pairs: Sequence[dict] = ()) -> list[Block]:
    doc: list[Block] = [Heading(1, title), Paragraph(
        "Success: rate with 95 % Wilson interval. Speed [cm/s]: mean with 95 % percentile-bootstrap "
        "interval. Pairwise: Fisher exact test (success) and permutation test (speed), Holm-adjusted "
        "over the method pairs of each member. Pooled rows (member `all`) mix all members of a target "
        "and can hide a failing member: read the per-member tables first.")]
    for robot, body_rows in _group(summary, ("robot",)).items():
        doc.append(Heading(2, f"Body: {robot[0]}"))
        for (target,), rows in _group(body_rows, ("target",)).items():
            per = [r for r in rows if not r["pooled"]]
            doc += [Heading(3, f"{target}: per member"), Table(
                ["member", "board", "height cm", "method", "episodes", "success", "speed cm/s", "falls"],
                [[r["member"], str(r.get("board", "")), _fmt(r.get("height_cm")), r["method"], str(r["episodes"]),
                  _rate(r), _with_ci(r["speed_cm_s"], r["speed_ci"]), str(r["falls"])] for r in per])]
            doc += [Heading(3, f"{target}: pooled over members (member `all`)"), Table(
                ["method", "members", "episodes", "success", "speed cm/s", "falls"],
                [[r["method"], str(len(r["members"])), str(r["episodes"]), _rate(r),
                  _with_ci(r["speed_cm_s"], r["speed_ci"]), str(r["falls"])] for r in rows if r["pooled"]])]
            mine = [r for r in classes if r["robot"] == robot[0] and r["target"] == target]
            if mine:
                doc += [Heading(3, f"{target}: per board class (its members pooled)"), Table(
                    ["class", "method", "members", "episodes", "success", "speed cm/s", "falls"],
                    [[r["board"], r["method"], str(len(r["members"])), str(r["episodes"]), _rate(r),
                      _with_ci(r["speed_cm_s"], r["speed_ci"]), str(r["falls"])] for r in mine])]
            tests = [t for t in [*pairwise, *class_pairs] if t["robot"] == robot[0] and t["target"] == target]
            doc += [Heading(3, f"{target}: pairwise tests"), Table(
                ["member", "a", "b", "success a / b", "p", "p Holm", "speed a / b", "p", "p Holm", "better"],
                [[t["member"], t["method_a"], t["method_b"],
                  f"{100 * t['success_a']:.0f}% / {100 * t['success_b']:.0f}%", _fmt(t["success_p"], ".3g"),
                  _fmt(t["success_p_holm"], ".3g"), f"{_fmt(t['speed_a'])} / {_fmt(t['speed_b'])}",
                  _fmt(t["speed_p"], ".3g"), _fmt(t["speed_p_holm"], ".3g"), t["better"] or "-"] for t in tests])]
    doc.append(Heading(2, "Plots"))
    doc += [Image(name, alt=name) for name, ok in plots.items() if ok]
    missing = [f"{name}: not drawn (the rows lack what it needs)" for name, ok in plots.items() if not ok]
    if missing:
        doc.append(Items(missing))
    return doc


def _write_csv(rows: list[dict], path: Path) -> None:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows({k: "" if (v := _clean(r[k])) is None else v for k in r} for r in rows)


def write_report(rows: list[dict], out_dir: Path, title: str, rng: np.random.Generator,
                 train_range: tuple[float, float] | None = None) -> dict:
    """Write episodes.csv/.json, summary.json, report.md, report.html and the plots under out_dir.

    Returns:
        {"rows": summary rows, "pairwise": pairwise tests}, both JSON-ready.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = summarize_rows(rows, rng)
    pairwise = pairwise_tests(rows, rng)
    classes, class_pairs = class_rows(rows, rng), class_tests(rows, rng)
    episodes = [{k: _clean(v) for k, v in r.items()} for r in rows]
    _write_csv(rows, out_dir / "episodes.csv")
    (out_dir / "episodes.json").write_text(json.dumps(episodes, indent=1))
    (out_dir / "summary.json").write_text(json.dumps({"title": title, "rows": summary, "pairwise": pairwise,
                                                      "classes": classes, "class_pairwise": class_pairs}, indent=1))
    plots = {
        "success_by_member.png": report_plots.plot_success_by_member(summary, out_dir / "success_by_member.png"),
        "speed_vs_height.png": report_plots.plot_speed_vs_height(summary, out_dir / "speed_vs_height.png"),
        "robustness.png": report_plots.plot_robustness(summary, out_dir / "robustness.png", train_range),
    }
    write_documents(_document(title, summary, pairwise, plots, classes, class_pairs), out_dir)
    logger.info("wrote report of %d episodes to %s", len(rows), out_dir)
    return {"rows": summary, "pairwise": pairwise, "classes": classes, "class_pairwise": class_pairs}
