"""Summaries group per body × target × member × method; reports write every file."""

import json
import logging
import math

import numpy as np
import pytest

from transfer.report import (
    POOLED,
    REQUIRED,
    ReportError,
    format_table,
    pairwise_tests,
    summarize_rows,
    write_report,
)

BOARDS = [("rocks", 6.4), ("steps", 8.0), ("gap", 10.5)]
# success probability per method, so that trot ≫ none on every board
P_SUCCESS = {"trot": 0.95, "dr": 0.7, "none": 0.1}


def _episode(rng, robot, target, member, method, k, **meta):
    success = bool(rng.random() < P_SUCCESS[method])
    speed = float(rng.normal(8.0 if success else 0.5, 0.5))
    return {"robot": robot, "target": target, "member": member, "method": method, "episode": k,
            "success": success, "speed_cm_s": speed, "distance_m": speed * 0.2, "fell": not success,
            "time_to_fall_s": None if success else float(rng.uniform(1, 10)), "tracking_error_cm_s": 1.0,
            "return": float(rng.normal(10.0 * success, 1.0)), "energy_j": 50.0, **meta}


def _rows(seed=0, robots=("littledog", "go1"), n=20):
    rng = np.random.default_rng(seed)
    rows = []
    for robot in robots:
        for board, h in BOARDS:
            for method in P_SUCCESS:
                rows += [_episode(rng, robot, "boards", f"{board}_{h}", method, k, board=board, height_cm=h)
                         for k in range(n)]
        for mu in (0.4, 0.8, 1.2):
            for method in ("trot", "dr"):
                rows += [_episode(rng, robot, "friction", f"mu_{mu}", method, k,
                                  sweep_param="terrain/friction", sweep_value=mu) for k in range(n)]
    return rows


def test_summary_groups_per_body_target_member_method():
    rows = _rows()
    summary = summarize_rows(rows, np.random.default_rng(0))
    per = [r for r in summary if not r["pooled"]]
    assert len(per) == 2 * (3 * 3 + 3 * 2)
    keys = {(r["robot"], r["target"], r["member"], r["method"]) for r in per}
    assert len(keys) == len(per)
    row = next(r for r in per if (r["robot"], r["member"], r["method"]) == ("go1", "steps_8.0", "dr"))
    group = [e for e in rows if (e["robot"], e["member"], e["method"]) == ("go1", "steps_8.0", "dr")]
    assert row["episodes"] == 20
    assert row["success_rate"] == pytest.approx(np.mean([e["success"] for e in group]))
    assert row["speed_ci"][0] <= row["speed_cm_s"] <= row["speed_ci"][1]
    assert row["success_ci"][0] <= row["success_rate"] <= row["success_ci"][1]
    assert row["falls"] == sum(e["fell"] for e in group)
    falls = [e["time_to_fall_s"] for e in group if e["fell"]]
    assert row["time_to_fall_s"] == (pytest.approx(np.mean(falls)) if falls else None)
    assert row["board"] == "steps" and row["height_cm"] == 8.0
    json.dumps(summary, allow_nan=False)


def test_pooled_rows_are_marked_and_not_alone():
    summary = summarize_rows(_rows(), np.random.default_rng(0))
    pooled = [r for r in summary if r["pooled"]]
    assert {r["member"] for r in pooled} == {POOLED}
    assert len(pooled) == 2 * (3 + 2)  # robot × target × method
    trot = next(r for r in pooled if (r["robot"], r["target"], r["method"]) == ("littledog", "boards", "trot"))
    assert trot["episodes"] == 60 and trot["members"] == ["rocks_6.4", "steps_8.0", "gap_10.5"]
    assert "board" not in trot and "height_cm" not in trot
    assert len(summary) > len(pooled)


def test_summary_is_reproducible_with_a_seed():
    rows = _rows(robots=("littledog",))
    assert summarize_rows(rows, np.random.default_rng(4)) == summarize_rows(rows, np.random.default_rng(4))


def test_missing_key_names_it_and_suggests():
    rows = _rows(robots=("littledog",), n=2)
    rows[3]["sucess"] = rows[3].pop("success")
    with pytest.raises(ReportError, match=r"row 3: missing key 'success' \(did you mean 'sucess'\?\)"):
        summarize_rows(rows, np.random.default_rng(0))
    assert "success" in REQUIRED


def test_duplicate_episode_and_reserved_member_rejected():
    rows = _rows(robots=("littledog",), n=2)
    with pytest.raises(ReportError, match="duplicate episode"):
        summarize_rows(rows + [dict(rows[0])], np.random.default_rng(0))
    rows[0]["member"] = POOLED
    with pytest.raises(ReportError, match="reserved"):
        summarize_rows(rows, np.random.default_rng(0))


def test_pairwise_tests_every_pair_with_holm():
    tests = pairwise_tests(_rows(), np.random.default_rng(0))
    # per robot: 3 boards × C(3, 2) + 3 sweep members × C(2, 2), then pooled: C(3, 2) + C(2, 2)
    assert len(tests) == 2 * (3 * 3 + 3 * 1 + 3 + 1)
    assert [t["member"] for t in tests[-8:]] == ["all"] * 8
    for t in tests:
        assert t["success_p_holm"] >= t["success_p"] - 1e-15
        assert t["speed_p_holm"] >= t["speed_p"] - 1e-15
    strong = [t for t in tests if {t["method_a"], t["method_b"]} == {"trot", "none"}]
    assert all(t["better"] == "trot" and t["better_success"] == "trot" for t in strong)
    # returns follow success (10 per success): trot's return is higher and the permutation test sees it
    assert all(t["return_a"] > t["return_b"] and t["return_p_holm"] < 0.05 for t in strong if t["method_a"] == "trot")
    assert all(t["return_p_holm"] >= t["return_p"] - 1e-15 for t in tests)
    json.dumps(tests, allow_nan=False)


def test_format_table_shows_all_members_and_methods():
    summary = summarize_rows(_rows(), np.random.default_rng(0))
    text = format_table(summary)
    for robot in ("littledog", "go1"):
        assert f"{robot} / boards" in text and f"{robot} / friction" in text
    for board, h in BOARDS:
        assert f"{board}_{h}" in text
    for member in ("mu_0.4", "mu_0.8", "mu_1.2", "all (pooled)", "trot", "dr", "none", "–"):
        assert member in text
    block = text.split("\n\n")[0].splitlines()
    assert len({len(line) for line in block[1:]}) == 1  # fixed-width columns


@pytest.mark.slow
def test_write_report_writes_every_file(tmp_path):
    rows = _rows()
    out = write_report(rows, tmp_path / "rep", "Trot vs DR", np.random.default_rng(0), train_range=(0.6, 1.0))
    names = ["episodes.csv", "episodes.json", "summary.json", "report.md",
             "success_by_member.png", "speed_vs_height.png", "robustness.png"]
    for name in names:
        assert (tmp_path / "rep" / name).stat().st_size > 0, name
    assert set(out) == {"rows", "pairwise", "classes", "class_pairwise"}
    json.dumps(out, allow_nan=False)
    episodes = json.loads((tmp_path / "rep" / "episodes.json").read_text())
    assert len(episodes) == len(rows) and episodes[0]["time_to_fall_s"] in (None, rows[0]["time_to_fall_s"])
    assert len((tmp_path / "rep" / "episodes.csv").read_text().splitlines()) == len(rows) + 1
    md = (tmp_path / "rep" / "report.md").read_text()
    assert md.startswith("# Trot vs DR")
    for robot in ("littledog", "go1"):
        assert f"## Body: {robot}" in md
    assert "pooled over members" in md and "pairwise tests" in md and "per board class" in md
    for png in names[4:]:
        assert f"]({png})" in md


def test_plots_skipped_without_metadata(tmp_path, caplog):
    rows = [{k: v for k, v in r.items() if k not in ("board", "height_cm", "sweep_param", "sweep_value")}
            for r in _rows(robots=("littledog",), n=3)]
    rows[0]["time_to_fall_s"] = math.nan
    with caplog.at_level("INFO"):
        write_report(rows, tmp_path, "bare", np.random.default_rng(0))
    assert (tmp_path / "success_by_member.png").exists()
    assert not (tmp_path / "speed_vs_height.png").exists() and not (tmp_path / "robustness.png").exists()
    assert "skipping speed_vs_height.png" in caplog.text and "skipping robustness.png" in caplog.text
    assert "speed_vs_height.png: not drawn" in (tmp_path / "report.md").read_text()


def test_rows_on_boards_carry_their_obstacle_height_and_the_speed_plot_has_a_panel_per_class(tmp_path):
    from transfer.report_plots import plot_speed_vs_height

    summary = summarize_rows(_rows(robots=("littledog",)), np.random.default_rng(0))
    boards = [r for r in summary if not r["pooled"] and r.get("board")]
    assert {(r["board"], r["obstacle_height_cm"]) for r in boards} == set(BOARDS)
    assert all("obstacle_height_cm" not in r for r in summary if r.get("sweep_value") is not None)
    assert plot_speed_vs_height(summary, tmp_path / "speed.png")
    from matplotlib.image import imread

    height_px = imread(tmp_path / "speed.png").shape[0]  # one 3-inch panel per board class, stacked
    assert height_px == pytest.approx(3.0 * len(BOARDS) * 110, rel=0.02)


def test_each_board_class_pools_its_members_and_is_tested_between_methods():
    from transfer.report import class_rows, class_tests, format_classes
    from transfer.stats import compare_rates

    rng = np.random.default_rng(3)
    rows = []
    for member, board, h in [("steps_6", "steps", 6.0), ("steps_9", "steps", 9.0), ("gap_6", "gap", 6.0)]:
        for method in ("trot", "none"):
            rows += [_episode(rng, "littledog", "b", member, method, k, board=board, height_cm=h) for k in range(15)]
    rows += [_episode(rng, "littledog", "b", "flat", m, k, board="flat", height_cm=0.0) for m in ("trot", "none")
             for k in range(5)]
    classes = class_rows(rows, np.random.default_rng(0))
    assert {(r["member"], r["method"]) for r in classes} == {(f"class {b}", m) for b in ("steps", "gap")
                                                            for m in ("trot", "none")}  # flat is no class
    steps = next(r for r in classes if r["member"] == "class steps" and r["method"] == "trot")
    mine = [r for r in rows if r["board"] == "steps" and r["method"] == "trot"]
    assert steps["episodes"] == 30 and steps["successes"] == sum(r["success"] for r in mine)
    assert steps["members"] == ["steps_6", "steps_9"] and steps["board"] == "steps"
    tests = class_tests(rows, np.random.default_rng(0))
    t = next(t for t in tests if t["member"] == "class steps")
    none = sum(r["success"] for r in rows if r["board"] == "steps" and r["method"] == "none")
    assert t["success_p"] == pytest.approx(compare_rates(steps["successes"], 30, none, 30))
    assert "steps: trot" in format_classes(classes, tests)


def test_the_robustness_plot_has_a_panel_per_swept_param_and_robot(tmp_path, caplog):
    from matplotlib.image import imread

    from transfer.report_plots import plot_robustness

    rng = np.random.default_rng(0)
    rows = [_episode(rng, "littledog", "b", f"{p}_{v}", "trot", k, sweep_param=p, sweep_value=v)
            for p in ("map_offset_cm", "scan_latency_ms") for v in (0.0, 2.0) for k in range(5)]
    summary = summarize_rows(rows, np.random.default_rng(0))
    with caplog.at_level("WARNING"):  # an earlier app in this worker may have set INFO: only warnings count
        assert plot_robustness(summary, tmp_path / "both.png")
        assert imread(tmp_path / "both.png").shape[0] == pytest.approx(2 * 3.2 * 110, rel=0.02)  # one per param
        assert plot_robustness(summary, tmp_path / "one.png", param="scan_latency_ms")
        assert imread(tmp_path / "one.png").shape[0] == pytest.approx(3.2 * 110, rel=0.02)
        assert not plot_robustness(summary, tmp_path / "none.png", param="terrain/friction")
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
