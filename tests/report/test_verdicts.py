"""Verdicts and the noise of the headline figures, against hand-computed values."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from biotac_calib.report.run import ReportRun
from biotac_calib.report.verdicts import (
    ATTENTION,
    BUILTIN_SENSOR,
    NOT_CALIBRATED,
    PASS,
    TARGET_CONTACT_MM,
    TARGET_DRIFT_COUNTS,
    TARGET_FORCE_N,
    TARGET_GRASP_RATE,
    Metric,
    headline_metrics,
    press_bootstrap,
    verdicts,
)

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)


def test_press_bootstrap_is_the_standard_error_over_presses() -> None:
    # two presses of 50 samples each, every sample of a press the same value: resampling the
    # presses gives the mean of 2 draws from {1, 3}, whose standard deviation is 1 / sqrt(2)
    values = np.r_[np.full(50, 1.0), np.full(50, 3.0)]
    press = np.r_[np.zeros(50, int), np.ones(50, int)]
    se = press_bootstrap(values, press, resamples=2000)
    assert se == pytest.approx(1 / np.sqrt(2), rel=0.05)
    # 20 presses alternating 1 and 3: the mean of 20 draws, sd 1 / sqrt(20)
    values20 = np.repeat(np.tile([1.0, 3.0], 10), 5)
    press20 = np.repeat(np.arange(20), 5)
    assert press_bootstrap(values20, press20, resamples=2000) == pytest.approx(
        1 / np.sqrt(20), rel=0.08)
    # the samples inside a press do not count as independent: 10x the samples, same noise
    assert press_bootstrap(np.repeat(values20, 10), np.repeat(press20, 10), resamples=2000) \
        == pytest.approx(1 / np.sqrt(20), rel=0.08)
    # identical presses have no press-to-press noise; one press has no estimate; NaN is ignored
    assert press_bootstrap(np.ones(40), np.repeat(np.arange(4), 10)) == 0.0
    assert press_bootstrap(np.ones(10), np.zeros(10, int)) is None
    with_nan = np.r_[values, np.nan]
    assert press_bootstrap(with_nan, np.r_[press, 1], resamples=2000) == pytest.approx(
        1 / np.sqrt(2), rel=0.05)
    # same input, same output
    assert press_bootstrap(values20, press20) == press_bootstrap(values20, press20)


def _with(metrics: dict[str, Metric], **values: float) -> dict[str, Metric]:
    out = dict(metrics)
    for key, value in values.items():
        name = key.replace("__", ".")
        out[name] = dataclasses.replace(out[name], value=value)
    return out


def test_an_empty_run_is_not_calibrated_and_says_what_to_record() -> None:
    run = ReportRun()
    metrics = headline_metrics(run)
    assert all(m.value is None for m in metrics.values())
    assert list(metrics) == sorted(metrics)
    vs = {v.part: v for v in verdicts(run, metrics)}
    assert list(vs) == ["temperature", "contact", "force", "grasp"]  # no grasp replay asked for
    assert all(v.status == NOT_CALIBRATED for v in vs.values())
    assert "cold start" in vs["temperature"].advice
    assert "probe session" in vs["contact"].advice and "probe session" in vs["force"].advice


@pytest.mark.parametrize(("key", "part", "target", "sign"), [
    ("temperature.drift_after_counts", "temperature", TARGET_DRIFT_COUNTS, -1),
    ("contact.improved.mean_error_mm", "contact", TARGET_CONTACT_MM, -1),
    ("force.idw_estimated_contact.mean_abs_error_n", "force", TARGET_FORCE_N, -1),
    ("grasp.success_rate", "grasp", TARGET_GRASP_RATE, +1),
])
def test_each_verdict_holds_its_figure_to_its_target(key: str, part: str, target: float,
                                                     sign: int) -> None:
    # the grasp part is a verdict only on a model of the user's sensor (else: built-in sensor)
    run = ReportRun(grasp_check={"sensor_model": "a model of sensor ff"})
    base = headline_metrics(run)
    better, worse = target * (1 + 0.01 * sign), target * (1 - 0.01 * sign)
    for value, status in ((better, PASS), (target, PASS), (worse, ATTENTION)):
        vs = {v.part: v for v in verdicts(run, _with(base, **{key.replace(".", "__"): value}))}
        assert vs[part].status == status, (value, status)
        assert vs[part].value == value and vs[part].figure == key
        assert (vs[part].advice == "") == (status == PASS)


def test_grasps_on_the_built_in_hand_are_no_verdict_either_way() -> None:
    base = headline_metrics(ReportRun())
    for rate in (1.0, 0.0):
        vs = {v.part: v for v in verdicts(ReportRun(), _with(base, grasp__success_rate=rate))}
        assert vs["grasp"].status == BUILTIN_SENSOR and vs["grasp"].value == rate
        assert "record a probe session" in vs["grasp"].advice
    on_model = ReportRun(grasp_check={"sensor_model": "a model of sensor ff"})
    assert {v.part: v for v in verdicts(on_model, _with(base, grasp__success_rate=0.4))}[
        "grasp"].status == ATTENTION


def test_a_failed_fit_is_named_in_the_advice() -> None:
    run = ReportRun(failed={"temperature": "idle tdc range 12 counts is below 30"})
    (temperature, *_) = verdicts(run)
    assert temperature.status == NOT_CALIBRATED
    assert "idle tdc range 12 counts" in temperature.advice and "longer cold start" in \
        temperature.advice
