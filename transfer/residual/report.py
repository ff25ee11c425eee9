"""report.md and report.html of `s2r residual eval`, from its results.

    results = evaluate_from_logs(graph, model, logs)          # transfer.residual.pipeline
    results["plots"] = [str(p) for p in plot_report(results["methods"], out)]
    write_report(results, out)                                # out/report.md, out/report.html

Sections: the headline (one-step joint velocity error [rad/s], open-loop joint position
[rad] and base position [m] error at 1 s, per method, and the residual's reduction
against nominal), then the splits of `transfer.residual.diagnostics`: per joint (one
step), per foot and contact mode (one step, with the transition counts of the first
method), per body (open loop, at the window's end), the residual's gate, and the plots
named in `results["plots"]` (files in out). Errors are printed to 4 significant digits;
a method without a number for a row shows "-".
"""

from __future__ import annotations

from pathlib import Path

from transfer.html_report import Block, Heading, Image, Items, Paragraph, Table, write_documents
from transfer.residual.diagnostics import MODES


def _num(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def _split(methods: dict, title: str, label: str, get) -> list[Block]:
    """One row per key of the first method's mapping, one column per method; [] when there is none."""
    first = get(next(iter(methods.values()))) or {}
    if not first:
        return []
    rows = [[k] + [_num((get(m) or {}).get(k)) for m in methods.values()] for k in first]
    return [Heading(2, title), Table([label] + list(methods), rows)]


def document(results: dict) -> list[Block]:
    """The report's blocks (module docstring), from `evaluate_from_logs` results."""
    methods = results["methods"]
    names = list(results["one_step_error"])
    logs = ", ".join(f"`{Path(p).name}`" for p in results.get("logs", []))
    doc: list[Block] = [
        Heading(1, f"s2r residual eval: {results['robot']}"),
        Paragraph(f"{results['episodes']} held-out episode(s) from {logs or 'the logs'}. Mean absolute errors; "
                  "persistence predicts that the state does not change."),
        Heading(2, "Headline"),
        Table(["method", "one-step [rad/s]", "open loop 1 s [rad]", "base 1 s [m]"],
              [[m, _num(results["one_step_error"][m]), _num(results["open_loop_error_1s"].get(m)),
                _num(results["open_loop_base_error_1s"].get(m))] for m in names]),
    ]
    red = results.get("reduction_pct") or {}
    if red:
        doc.append(Paragraph("Residual against nominal (error change): "
                             + ", ".join(f"{k} {-v:+.1f}%" for k, v in red.items()) + "."))
    doc += _split(methods, "One step, per joint [rad/s]", "joint", lambda m: m["one_step"].get("per_joint_vel_rad_s"))
    contact = next(iter(methods.values()))["one_step"].get("contact") or {}
    if contact:
        rows = [[foot, mode, str(contact[foot][mode]["transitions"])]
                + [_num(m["one_step"].get("contact", {}).get(foot, {}).get(mode, {}).get("joint_vel_rad_s"))
                   for m in methods.values()] for foot in contact for mode in MODES]
        doc += [Heading(2, "One step by contact mode: the foot's leg joints [rad/s]"),
                Table(["foot", "mode", "transitions"] + list(methods), rows)]
    doc += _split(methods, "Open loop, per body at the window's end [m]", "body",
                  lambda m: m["open_loop"].get("per_body_pos_m_end"))
    gates = {name: m["gate"] for name, m in methods.items() if "gate" in m}
    if gates:
        doc += [Heading(2, "Residual gate on the held-out transitions"),
                Table(["method", "mean gate", "fraction gated to 0"],
                      [[n, _num(g["mean"]), _num(g["zero_fraction"])] for n, g in gates.items()])]
    plots = [Path(p).name for p in results.get("plots", [])]
    doc.append(Heading(2, "Plots"))
    doc += [Image(p, alt=p) for p in plots] if plots else [Items(["no plots (plots=false)"])]
    return doc


def write_report(results: dict, out: Path) -> tuple[Path, Path]:
    """Write out/report.md and out/report.html; the plots must already be in out."""
    return write_documents(document(results), out)
