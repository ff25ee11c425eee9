"""report.html beside every report.md: self-contained, every table row of the md, plots inlined, sortable.

The four kinds: `s2r eval` (transfer.report.write_report), `s2r report DIR`
(transfer.apps.report_runs), `s2r sysid` (sysid.report.write_summary) and `s2r residual
eval` (transfer.residual.report), on inputs as small as their own tests use. The plot
modules draw without pyplot, so importing them switches no matplotlib backend. With a
headless Chromium (S2R_CHROMIUM, or chromium / chromium-browser / google-chrome on PATH;
Debian: `apt-get install chromium`) a page is rendered to a PNG and its sort script clicked.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from test_report import _rows
from test_residual_apps import TARGET_CONFIG, load_target
from test_residual_apps import s2r as s2r_residual
from test_sysid_app import s2r as s2r_sysid
from test_sysid_app import write_log
from test_sysid_support import ARM_TRUTH, record_arm, sensor_noise, write_arm

from robots.graph import load_robot
from sysid.estimate import Estimate, ParamEstimate
from sysid.report import write_summary
from transfer.html_report import SORT_SCRIPT, Heading, Image, Paragraph, Table, numeric_columns, to_html
from transfer.report import write_report

ROOT = Path(__file__).resolve().parents[1]


class Page(HTMLParser):
    """Table rows (cell texts), images and scripts of an HTML page; fails on unbalanced tables."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.rows: list[list[str]] = []
        self.images: list[str] = []
        self.scripts: list[str] = []
        self.external: list[str] = []
        self.links: list[str] = []
        self.right: list[str] = []
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self._script = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr":
            assert self._row is None, "nested <tr>"
            self._row = []
        elif tag in ("td", "th"):
            assert self._row is not None, f"<{tag}> outside a row"
            self._cell = []
            if "num" in (a.get("class") or "").split():
                self.right.append(tag)
        elif tag == "img":
            self.images.append(a.get("src") or "")
        elif tag == "script":
            self._script = True
            if a.get("src"):
                self.external.append(a["src"])
        elif tag == "link" and a.get("href"):
            self.external.append(a["href"])
        elif tag == "a" and a.get("href"):
            self.links.append(a["href"])

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr":
            self.rows.append(self._row)
            self._row = None
        elif tag == "script":
            self._script = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._script:
            self.scripts.append(data)


def md_rows(md: str) -> list[list[str]]:
    """Header and body rows of every Markdown table, separators left out."""
    rows = []
    for line in md.splitlines():
        if line.startswith("|") and not re.fullmatch(r"\|(---\|)+", line):
            rows.append([c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
    return rows


def check_pair(folder: Path, images: int | None = None) -> Page:
    """report.html beside report.md holds every md table row, inlined images only, the sort script."""
    md = (folder / "report.md").read_text(encoding="utf-8")
    text = (folder / "report.html").read_text(encoding="utf-8")
    page = Page()
    page.feed(text)
    page.close()
    assert page._row is None, "unclosed <tr>"
    rows = md_rows(md)
    assert rows, "the md report has no table"
    missing = [r for r in rows if r not in page.rows]
    assert not missing, f"md rows not in the html: {missing[:3]}"
    assert len(page.rows) == len(rows)
    md_images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(page.images) == len(md_images) == (images if images is not None else len(md_images)) > 0
    for src in page.images:
        head, data = src.split(",", 1)
        assert head == "data:image/png;base64"
        assert base64.b64decode(data).startswith(b"\x89PNG\r\n\x1a\n")
    assert not page.external and "url(" not in text and "@import" not in text, "the page loads something"
    assert not [h for h in page.links if "//" in h or h.startswith("/")], f"links out of the folder: {page.links}"
    assert SORT_SCRIPT.strip() in "".join(page.scripts) and 'class="sortable"' in text
    assert page.right, "no right-aligned number column"
    return page


def test_eval_report_html(tmp_path):
    rows = _rows(robots=("littledog",), n=4)
    write_report(rows, tmp_path, "Trot vs DR", np.random.default_rng(0), train_range=(0.6, 1.0))
    page = check_pair(tmp_path, images=3)
    header = ["member", "board", "height cm", "method", "episodes", "success", "speed cm/s", "falls"]
    assert header in page.rows
    # intervals stay one cell of text
    assert any(re.fullmatch(r"\d+% \[\d+–\d+\]", c) for r in page.rows for c in r)


def test_report_runs_html(tmp_path, capsys):
    from transfer.apps import report_runs

    rows = _rows(robots=("littledog",), n=3)
    for k, robot in enumerate(("littledog", "go1")):
        run = tmp_path / "sweep" / str(k)
        run.mkdir(parents=True)
        (run / "episodes.json").write_text(json.dumps([{**r, "robot": robot} for r in rows]))
        (run / "config.yaml").write_text(f"robot: {robot}\n")
    report_runs.main([str(tmp_path / "sweep")])
    assert "report in" in capsys.readouterr().out
    page = check_pair(tmp_path / "sweep" / "report", images=3)
    assert ["member", "a", "b", "success a / b", "p", "p Holm", "speed a / b", "p", "p Holm", "better"] in page.rows


def _estimate() -> Estimate:
    report = {"method": "all", "windows": 6, "rms_start": 44.5, "rms_end": 0.98, "misfit": False, "rounds": [{}],
              "regressor": {"warning": "rows every 5 physics steps", "base_parameters": [
                  {"expression": "upper.Iyy + 0.04 body/fore/mass", "estimate": 0.0219, "ci": [0.0213, 0.0225]}]}}
    return Estimate("arm2", {
        "actuator/.*/kp": ParamEstimate("actuator/.*/kp", 16.92, (16.70, 17.14), True, nominal=20.0,
                                        prior=(5.0, 80.0), truth=17.0, method="trajectory"),
        "joint/.*/damping": ParamEstimate("joint/.*/damping", 0.0675, (0.060, 0.075), False, nominal=0.05,
                                          prior=(0.0125, 0.2), truth=0.07, note="95% interval ±11.1% of its value"),
        "body/fore/mass": ParamEstimate("body/fore/mass", 0.358, (0.352, 0.364), True, nominal=0.3),
    }, report)


def test_sysid_report_html(tmp_path):
    md, page_path = write_summary(_estimate(), tmp_path, runtime_s=3.2, data_s=4.0)
    assert (md, page_path) == (tmp_path / "report.md", tmp_path / "report.html")
    page = check_pair(tmp_path, images=1)
    assert ["actuator/.*/kp", "16.92", "[16.7, 17.14]", "17", "0.47%", "20", "[5, 80]", "value", "yes"] in page.rows
    # an undetermined Param is never printed as a number
    row = next(r for r in page.rows if r[0] == "joint/.*/damping")
    assert row[1:3] == ["not identified", "-"] and row[4] == "" and row[-1].startswith("no: 95% interval ±11.1%")
    assert ["upper.Iyy + 0.04 body/fore/mass", "0.0219", "[0.0213, 0.0225]"] in page.rows
    assert ["rms_end", "0.98"] in page.rows and not any(r[0] == "rounds" for r in page.rows)
    assert "sysid_report/report.html" not in md.read_text()  # mujoco.sysid's report was not written here
    (tmp_path / "sysid_report").mkdir()
    (tmp_path / "sysid_report" / "report.html").write_text("<html></html>")
    write_summary(_estimate(), tmp_path, runtime_s=3.2, data_s=4.0)
    assert check_pair(tmp_path).links == ["sysid_report/report.html"]


@pytest.mark.slow
def test_sysid_app_writes_report_html(tmp_path):
    arm = load_robot(write_arm(tmp_path / "robots"))
    write_log(tmp_path / "arm.mcap", [record_arm(arm, ARM_TRUTH, 1.0, sensor_noise())])
    run = s2r_sysid("sysid", "robot=arm2", "logs=[arm.mcap]", "params=[actuator/.*/kp]", "method=trajectory",
                    "max_windows=2", "rounds=1", "report=false", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    page = check_pair(tmp_path / "run", images=1)
    kp = json.loads((tmp_path / "run" / "results.json").read_text())["params"]["actuator/.*/kp"]
    shown = f"{kp['estimate']:.4g}" if kp["identifiable"] else "not identified"
    assert page.rows[1][:2] == ["actuator/.*/kp", shown] and page.rows[1][-1].startswith("yes" if shown[0] != "n" else "no")


@pytest.mark.slow
def test_residual_eval_report_html(tmp_path):
    from transfer.residual.demo import record_logs

    graph, target = load_robot("littledog"), load_target(TARGET_CONFIG)
    heldout = record_logs(tmp_path / "heldout.mcap", graph, target, "dcmotor_friction", 1, 1.1, seed=1)
    ev = s2r_residual("residual", "eval", f"logs=[{heldout}]", "stride_s=0.5", f"hydra.run.dir={tmp_path / 'eval'}",
                      cwd=tmp_path)
    assert ev.returncode == 0, ev.stderr
    page = check_pair(tmp_path / "eval", images=4)
    head = ["method", "one-step [rad/s]", "open loop 1 s [rad]", "base 1 s [m]"]
    assert head in page.rows and {r[0] for r in page.rows[1:3]} == {"persistence", "nominal"}
    res = json.loads((tmp_path / "eval" / "results.json").read_text())
    nominal = next(r for r in page.rows if r[0] == "nominal")
    assert float(nominal[1]) == pytest.approx(res["one_step_error"]["nominal"], rel=1e-3)
    assert ["FL_knee", *(f"{res['methods'][m]['one_step']['per_joint_vel_rad_s']['FL_knee']:.4g}"
                         for m in ("persistence", "nominal"))] in page.rows


def test_blocks_escape_text_mark_numbers_and_reject_ragged_rows(tmp_path):
    table = Table(["name", "rate", "p"], [["<b>&", "95% [80–99]", "-"], ["x|y", "7% [1–20]", "0.03"]])
    assert numeric_columns(table) == [False, True, True]
    text = to_html([Heading(1, "t `a`"), Paragraph("see [it](x.html) and `<code>`"), table,
                    Image("gone.png")], tmp_path)
    assert "&lt;b&gt;&amp;" in text and "<b>&" not in text
    assert '<a href="x.html">it</a>' in text and "<code>&lt;code&gt;</code>" in text
    assert '<td class="num">95% [80–99]</td>' in text and "<td>x|y</td>" in text
    assert "gone.png: missing" in text and "<img" not in text
    with pytest.raises(ValueError, match="table row 0 has 1 cells, the header 2"):
        Table(["a", "b"], [["1"]])


PLOT_MODULES = ("transfer.plots", "transfer.report_plots", "transfer.residual.plots", "transfer.report",
                "transfer.residual.report", "transfer.html_report", "sysid.report")

BACKEND_CHECK = f"""
import sys, tempfile, types
from pathlib import Path
import numpy as np
import matplotlib
before = matplotlib.get_backend()
for name in {PLOT_MODULES!r}:
    __import__(name)
from transfer.plots import plot_boards, plot_trajectory
out = Path(tempfile.mkdtemp())
t = np.linspace(0, 1, 5)
ep = types.SimpleNamespace(time_s=t, base_pos=np.zeros((5, 2, 3)), up_z=np.ones((5, 2)), fall_height_m=0.1)
plot_trajectory(ep, out / "t.png")
plot_boards([{{"board": "rocks", "speed_cm_s": 3.0, "falls": 0}}], out / "b.png")
assert (out / "t.png").stat().st_size > 0 and (out / "b.png").stat().st_size > 0
print(before, matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
"""


@pytest.mark.slow
def test_plot_modules_switch_no_backend():
    # svg stands in for a notebook's inline backend: not Agg, so any matplotlib.use("Agg") shows
    backend = "svg"
    env = {**os.environ, "MPLBACKEND": backend}
    run = subprocess.run([sys.executable, "-c", BACKEND_CHECK], env=env, cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == [backend, backend, "False"]


def test_library_never_sets_a_backend_or_imports_pyplot():
    bad = []
    for top in ("robots", "transfer", "policies", "sysid"):
        for path in (ROOT / top).rglob("*.py"):
            if "apps" in path.relative_to(ROOT).parts or path.name == "cli.py":
                continue
            text = path.read_text(encoding="utf-8")
            if "matplotlib.use(" in text or re.search(r"^\s*(import|from) matplotlib\.pyplot", text, re.M):
                bad.append(str(path.relative_to(ROOT)))
    assert not bad, f"pyplot or matplotlib.use in library code: {bad}"


def chromium() -> str | None:
    found = os.environ.get("S2R_CHROMIUM")
    if found:
        return found
    return next((p for name in ("chromium", "chromium-browser", "google-chrome", "chrome-headless-shell")
                 if (p := shutil.which(name))), None)


def headless(binary: str, *args: str) -> subprocess.CompletedProcess:
    flags = ["--headless", "--disable-gpu", "--no-first-run", "--hide-scrollbars", "--force-device-scale-factor=1"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        flags.append("--no-sandbox")  # Chromium refuses to run as root with its sandbox
    return subprocess.run([binary, *flags, *args], capture_output=True, text=True, timeout=120)


needs_chromium = pytest.mark.skipif(chromium() is None, reason="no headless Chromium: set S2R_CHROMIUM or put "
                                    "chromium on PATH (Debian: apt-get install chromium)")


@pytest.fixture(scope="module")
def small_eval(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("html_eval")
    rows = [r for r in _rows(robots=("littledog",), n=4) if r["target"] == "boards"]
    write_report(rows, folder, "Trot vs DR", np.random.default_rng(0))
    return folder


@needs_chromium
def test_report_html_renders_in_headless_chromium(small_eval, tmp_path):
    from matplotlib.image import imread

    shot = tmp_path / "shot.png"
    run = headless(chromium(), f"--screenshot={shot}", "--window-size=1100,2400",
                   (small_eval / "report.html").as_uri())
    assert shot.is_file(), run.stderr
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (2400, 1100)
    dark = (pixels.mean(-1) < 0.5).mean()
    assert 0.005 < dark < 0.5, f"{dark:.3%} dark pixels: blank or black page"
    # the page's own styles are grey: saturated pixels come only from the inlined plot
    saturated = (pixels.max(-1) - pixels.min(-1) > 0.3).mean()
    assert saturated > 0.002, f"{saturated:.3%} coloured pixels: the inlined plot did not render"


@needs_chromium
def test_sort_script_sorts_in_chromium(small_eval, tmp_path):
    text = (small_eval / "report.html").read_text(encoding="utf-8")
    click = """<script>var th = document.querySelectorAll("table")[0].querySelectorAll("th")[5];
    th.click(); document.body.dataset.first = th.parentNode.parentNode.parentNode.tBodies[0].rows[0].cells[5].textContent;
    th.click();</script>"""
    page = tmp_path / "clicked.html"
    page.write_text(text.replace("</body>", click + "</body>"), encoding="utf-8")
    run = headless(chromium(), "--dump-dom", page.as_uri())
    dom = Page()
    dom.feed(run.stdout)
    header = ["member", "board", "height cm", "method", "episodes", "success", "speed cm/s", "falls"]
    start = dom.rows.index(header)
    body = dom.rows[start + 1:start + 10]
    assert all(len(r) == len(header) for r in body) and dom.rows[start + 10][0] == "method"
    rates = [float(r[5].split("%")[0]) for r in body]
    assert len(rates) == 9 and rates == sorted(rates, reverse=True), rates  # two clicks: descending
    first = re.search(r'data-first="([^"]*)"', run.stdout)
    assert first and float(first.group(1).split("%")[0]) == min(rates)  # one click: ascending
