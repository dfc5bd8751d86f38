"""``compare``: report runs' metrics.json against the last run (the baseline), worse decisions
worked out by hand, the command's exit codes, its --json and its plot."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from builders import assert_one_line_error, run_cli

from biotac_calib.core.errors import OptionError, RecordingError, UsageError
from biotac_calib.options import CompareOptions
from biotac_calib.report.compare_runs import METRICS_FORMAT, compare_job, read_run_metrics


def metric(value: float | None, better: str | None = "lower", noise: float | None = None,
           unit: str = "mm") -> dict[str, Any]:
    return {"value": value, "unit": unit, "statistic": "mean", "better": better, "noise": noise,
            "part": "contact", "label": "test figure"}


def write_run(folder: Path, metrics: dict[str, dict[str, Any]], *,
              status: str = "pass") -> Path:
    """A run folder with a metrics.json of the report's format."""
    folder.mkdir(parents=True)
    data = {"format": METRICS_FORMAT, "tool_version": "0.1.0",
            "run": {"sensor": "ff", "created_utc": "2026-12-16T17:00:00Z",
                    "inputs": ["probe.bag"]},
            "verdicts": {"contact": {"status": status, "figure": "contact.err_mm",
                                     "value": None, "target": "<= 2.5 mm"}},
            "metrics": metrics}
    (folder / "metrics.json").write_text(json.dumps(data), encoding="utf-8")
    return folder


@pytest.fixture
def runs(tmp_path: Path) -> dict[str, Path]:
    """Runs a, b and the baseline ``base``; the comments give the hand-worked thresholds."""
    base = write_run(tmp_path / "base", {
        "contact.err_mm": metric(2.0, noise=0.1),
        "force.err_n": metric(1.0, unit="N"),
        "grasp.success_rate": metric(0.8, "higher", 0.05, unit=""),
        "force.null_here": metric(None, unit="N"),
        "info.count": metric(10.0, None, unit=""),
    })
    a = write_run(tmp_path / "a", {
        # 2.5 - 2.0 = 0.5 > 2 * sqrt(0.1^2 + 0.1^2) = 0.283: worse
        "contact.err_mm": metric(2.5, noise=0.1),
        # no noise: the floor 1e-9 + 1e-6 * 1.0 ~ 1e-6 < 0.001: worse
        "force.err_n": metric(1.001, unit="N"),
        # higher is better and it rose: never worse
        "grasp.success_rate": metric(0.9, "higher", 0.05, unit=""),
        "force.null_here": metric(5.0, unit="N"),
        "info.count": metric(99.0, None, unit=""),
        "only.in_a": metric(1.0),
    })
    b = write_run(tmp_path / "b", {
        # 0.2 < 0.283: within the noise
        "contact.err_mm": metric(2.2, noise=0.1),
        # equal to the baseline: never worse
        "force.err_n": metric(1.0, unit="N"),
        # 0.8 - 0.6 = 0.2 > 2 * sqrt(0.05^2 + 0.05^2) = 0.141 the wrong way: worse
        "grasp.success_rate": metric(0.6, "higher", 0.05, unit=""),
        "force.null_here": metric(None, unit="N"),
    })
    return {"a": a, "b": b, "base": base}


def cell(result: Any, key: str, run: str) -> Any:
    row = next(r for r in result.rows if r.key == key)
    return row.cells[result.names.index(run)]


def test_worse_decisions_by_hand(runs: dict[str, Path]) -> None:
    result = compare_job([runs["a"], runs["b"], runs["base"]], CompareOptions())
    assert result.names == ["a", "b", "base"] and result.baseline == "base"
    assert [r.key for r in result.rows] == sorted(r.key for r in result.rows)
    assert sorted(result.worse()) == [("a", "contact.err_mm"), ("a", "force.err_n"),
                                      ("b", "grasp.success_rate")]
    c = cell(result, "contact.err_mm", "a")
    assert c.delta == pytest.approx(0.5) and c.ratio == pytest.approx(1.25)
    assert c.threshold == pytest.approx(2 * math.hypot(0.1, 0.1))
    assert not cell(result, "contact.err_mm", "b").worse
    assert cell(result, "force.err_n", "a").threshold == pytest.approx(1e-9 + 1e-6)
    assert not cell(result, "force.err_n", "b").worse
    assert not cell(result, "grasp.success_rate", "a").worse
    # a figure without a direction, or whose baseline was not computed, is never worse
    assert not cell(result, "info.count", "a").worse
    assert cell(result, "force.null_here", "a").delta is None
    assert cell(result, "force.null_here", "b").state == "not computed"
    assert cell(result, "only.in_a", "b").state == "absent"
    assert cell(result, "only.in_a", "base").state == "absent"
    assert not any(c.worse for r in result.rows for c in r.cells if c.value is None)


def test_the_baseline_is_the_last_folder(runs: dict[str, Path]) -> None:
    # with a as the baseline, base's contact error (2.0 < 2.5) is an improvement
    result = compare_job([runs["base"], runs["a"]], CompareOptions())
    assert result.baseline == "a"
    assert ("base", "contact.err_mm") not in result.worse()
    assert cell(result, "contact.err_mm", "base").delta == pytest.approx(-0.5)


def test_sigma_widens_the_band_and_equal_runs_never_differ(runs: dict[str, Path]) -> None:
    wide = compare_job([runs["a"], runs["base"]], CompareOptions(sigma=10.0))
    assert ("a", "contact.err_mm") not in wide.worse()  # 0.5 < 10 * 0.141
    assert ("a", "force.err_n") in wide.worse()          # no noise: sigma changes nothing
    same = compare_job([runs["base"], runs["base"]], CompareOptions(sigma=0.0))
    assert same.names == [str(runs["base"])] * 2 and same.worse() == []


def test_sigma_is_checked() -> None:
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(OptionError, match="`sigma`"):
            CompareOptions(sigma=bad)


def test_bad_folders_are_data_errors_naming_the_file(tmp_path: Path,
                                                     runs: dict[str, Path]) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingError, match=r"empty/metrics\.json: missing; give a run folder"):
        read_run_metrics(tmp_path / "empty")
    with pytest.raises(RecordingError, match="nowhere: not a folder"):
        read_run_metrics(tmp_path / "nowhere")
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "metrics.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(RecordingError, match="unreadable"):
        read_run_metrics(tmp_path / "broken")
    old = write_run(tmp_path / "old", {})
    (old / "metrics.json").write_text(json.dumps({"contact": {"mean_mm": 2}}), encoding="utf-8")
    with pytest.raises(RecordingError, match="format is None, not 'biotac-calib-metrics/1'"):
        read_run_metrics(old)
    odd = write_run(tmp_path / "odd", {"x": metric(1.0, better="sideways")})
    with pytest.raises(RecordingError, match="metrics.x.better"):
        read_run_metrics(odd)
    with pytest.raises(UsageError, match="at least 2"):
        compare_job([runs["a"]], CompareOptions())


def test_table_marks_worse_cells_and_baseline(runs: dict[str, Path]) -> None:
    result = compare_job([runs["a"], runs["b"], runs["base"]], CompareOptions())
    assert result.table_header() == ["metric", "unit", "a", "b", "base (baseline)"]
    rows = {r[0]: r[2:] for r in result.table_rows()}
    assert rows["contact.err_mm"] == ["2.5 (+0.5) worse", "2.2 (+0.2)", "2"]
    assert rows["only.in_a"][1:] == ["missing", "missing"]
    assert rows["force.null_here"][1:] == ["not computed", "not computed"]
    units = {r[0]: r[1] for r in result.table_rows()}
    assert units["contact.err_mm"] == "mm" and units["force.err_n"] == "N"
    assert "contact.err_mm in a" in result.worse_line()


def test_cli_exit_codes_table_and_plot(tmp_path: Path, runs: dict[str, Path],
                                       capsys: pytest.CaptureFixture[str]) -> None:
    args = ["compare", str(runs["a"]), str(runs["b"]), str(runs["base"])]
    code, out, _ = run_cli(args, capsys)
    assert code == 0
    assert "base (baseline)" in out and "2.5 (+0.5) worse" in out
    assert out.strip().splitlines()[-1].startswith("worse than base (sigma 2): ")
    png = tmp_path / "cmp.png"
    code, out, err = run_cli([*args, "--fail-if-worse", "--plot", str(png)], capsys)
    assert code == 1 and "worse than base" in out and str(png) in err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    code, out, _ = run_cli(["compare", str(runs["b"]), str(runs["b"]), "--fail-if-worse"], capsys)
    assert code == 0 and "nothing got worse" in out


def test_cli_usage_and_data_errors(tmp_path: Path, runs: dict[str, Path],
                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["compare", str(runs["a"])], capsys)
    assert code == 2 and "at least 2 run folders" in err
    assert_one_line_error(err)
    code, _, err = run_cli(["compare", "--sigma", "-1", str(runs["a"]), str(runs["b"])], capsys)
    assert code == 2 and "--sigma" in err
    code, _, err = run_cli(["compare", str(runs["a"]), str(tmp_path / "nowhere")], capsys)
    assert code == 1 and "nowhere" in err and "biotac-calib report" in err
    assert_one_line_error(err)


def test_cli_json_is_stable_and_parseable(runs: dict[str, Path],
                                          capsys: pytest.CaptureFixture[str]) -> None:
    args = ["compare", str(runs["a"]), str(runs["b"]), str(runs["base"]), "--json"]
    code, first, _ = run_cli(args, capsys)
    _, second, _ = run_cli(args, capsys)
    assert code == 0 and first == second
    data = json.loads(first)
    assert data["format"] == "biotac-calib-compare/1" and data["baseline"] == "base"
    assert [r["name"] for r in data["runs"]] == ["a", "b", "base"]
    assert [m["key"] for m in data["metrics"]] == sorted(m["key"] for m in data["metrics"])
    contact = next(m for m in data["metrics"] if m["key"] == "contact.err_mm")
    assert contact["runs"]["a"] == {"value": 2.5, "state": "ok", "unit": "mm", "delta": 0.5,
                                    "ratio": 1.25, "threshold": 0.282843, "worse": True,
                                    "regression": "worse"}
    assert {(w["run"], w["metric"]) for w in data["worse"]} == {
        ("a", "contact.err_mm"), ("a", "force.err_n"), ("b", "grasp.success_rate")}
    assert data["runs"][0]["verdicts"] == {"contact": "pass"}


# ------------------------------------------------------------------ what the CI gate must catch
# A figure finite in the baseline that a run lost (NaN, inf, null, gone) or gave in another
# unit fails --fail-if-worse: a broken run must never read "nothing got worse".


def _gate(tmp_path: Path, capsys: pytest.CaptureFixture[str], run_metric: dict[str, Any] | None,
          *, raw: str | None = None) -> tuple[int, str, dict[str, Any]]:
    """``compare new base --fail-if-worse`` (table and --json) where ``base`` holds
    ``force.err_n`` = 1.0 N (lower better) and ``new`` holds ``run_metric`` for it (None:
    the key is gone), or ``raw`` as the JSON text of its value (NaN, Infinity)."""
    other = {"contact.err_mm": metric(2.0, noise=0.1)}
    base = write_run(tmp_path / "base", {**other, "force.err_n": metric(1.0, unit="N")})
    new_metrics = dict(other)
    if run_metric is not None:
        new_metrics["force.err_n"] = run_metric
    new = write_run(tmp_path / "new", new_metrics)
    if raw is not None:  # json.dumps writes float('nan') as NaN; the text is set by hand
        text = (new / "metrics.json").read_text(encoding="utf-8")
        (new / "metrics.json").write_text(text.replace('"value": 0.5', f'"value": {raw}'),
                                          encoding="utf-8")
    args = ["compare", str(new), str(base), "--fail-if-worse"]
    code, out, err = run_cli(args, capsys)
    assert "Traceback" not in err
    jcode, jout, _ = run_cli([*args, "--json"], capsys)
    assert jcode == code
    return code, out, json.loads(jout)


@pytest.mark.parametrize(("raw", "state"), [("Infinity", "inf"), ("-Infinity", "-inf"),
                                            ("NaN", "nan")])
def test_a_figure_that_became_inf_or_nan_fails_the_gate(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], raw: str, state: str) -> None:
    code, out, data = _gate(tmp_path, capsys, metric(0.5, unit="N"), raw=raw)
    assert code == 1
    last = out.strip().splitlines()[-1]
    assert last == f"worse than base (sigma 2): force.err_n in new lost (was 1, now {state})"
    row = next(line for line in out.splitlines() if line.startswith("force.err_n"))
    assert f"{state} (lost) worse" in row
    assert data["worse"] == [{"run": "new", "metric": "force.err_n", "regression": "lost",
                              "why": f"lost (was 1, now {state})"}]
    cell_json = next(m for m in data["metrics"] if m["key"] == "force.err_n")["runs"]["new"]
    assert cell_json["state"] == state and cell_json["value"] is None and cell_json["worse"]


def test_a_figure_that_became_null_fails_the_gate(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code, out, data = _gate(tmp_path, capsys, metric(None, unit="N"))
    assert code == 1
    assert out.strip().splitlines()[-1].endswith(
        "force.err_n in new lost (was 1, now not computed)")
    assert [(w["metric"], w["regression"]) for w in data["worse"]] == [("force.err_n", "lost")]


def test_a_figure_that_disappeared_fails_the_gate(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code, out, data = _gate(tmp_path, capsys, None)
    assert code == 1
    assert out.strip().splitlines()[-1].endswith("force.err_n in new lost (was 1, now missing)")
    row = next(line for line in out.splitlines() if line.startswith("force.err_n"))
    assert "missing (lost) worse" in row
    assert [(w["metric"], w["regression"]) for w in data["worse"]] == [("force.err_n", "lost")]


def test_a_changed_unit_is_not_compared_and_fails_the_gate(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # 900 mN is less than 1 N: compared as numbers it would even be "better"
    code, out, data = _gate(tmp_path, capsys, metric(900.0, unit="mN"))
    assert code == 1
    assert out.strip().splitlines()[-1].endswith(
        "force.err_n in new unit changed (N in base, mN in new)")
    row = next(line for line in out.splitlines() if line.startswith("force.err_n"))
    assert "900 mN (unit changed) worse" in row
    assert data["worse"] == [{"run": "new", "metric": "force.err_n", "regression": "unit changed",
                              "why": "unit changed (N in base, mN in new)"}]
    cell_json = next(m for m in data["metrics"] if m["key"] == "force.err_n")["runs"]["new"]
    assert cell_json["unit"] == "mN" and cell_json["delta"] is None and cell_json["ratio"] is None


def test_what_the_baseline_lacks_or_cannot_rank_never_fails_the_gate(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = write_run(tmp_path / "base", {
        "gone.no_direction": metric(3.0, None, unit=""),    # neither better nor worse
        "base.null": metric(None),                          # not computed in the baseline
        "base.nan": metric(1.0),                            # NaN in the baseline (set below)
        "unit.no_direction": metric(1.0, None, unit="N"),
        "kept": metric(1.0),
    })
    text = (base / "metrics.json").read_text(encoding="utf-8")
    (base / "metrics.json").write_text(
        text.replace('"base.nan": {"value": 1.0', '"base.nan": {"value": NaN'), encoding="utf-8")
    new = write_run(tmp_path / "new", {
        "base.null": metric(None), "base.nan": metric(float("inf")),
        "unit.no_direction": metric(1000.0, None, unit="mN"), "kept": metric(1.0),
        "only.new": metric(5.0),                            # not in the baseline at all
    })
    result = compare_job([new, base], CompareOptions())
    assert result.worse() == []
    assert cell(result, "base.nan", "base").state == "nan"
    assert cell(result, "unit.no_direction", "new").delta is None
    code, out, _ = run_cli(["compare", str(new), str(base), "--fail-if-worse"], capsys)
    assert code == 0 and out.strip().splitlines()[-1].startswith("nothing got worse")


def test_the_plot_names_lost_and_changed_figures(tmp_path: Path) -> None:
    base = write_run(tmp_path / "base", {"a.err": metric(1.0), "b.err": metric(2.0, unit="N"),
                                         "c.err": metric(3.0)})
    new = write_run(tmp_path / "new", {"a.err": metric(float("nan")),
                                       "b.err": metric(2000.0, unit="mN"), "c.err": metric(3.0)})
    result = compare_job([new, base], CompareOptions())
    assert sorted(result.worse()) == [("new", "a.err"), ("new", "b.err")]
    from biotac_calib.report.compare_runs import write_compare_plot

    png = write_compare_plot(result, tmp_path / "cmp.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
