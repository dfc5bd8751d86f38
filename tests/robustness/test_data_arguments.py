"""Grid and size options that cannot fit (docs/guarantees.md, "Arguments").

Every grid and size option of every command is bounded in its options class: a request that
cannot fit (a sweep of 10^10 exponents, a knee grid of 1e300 / 1e-300, a billion folds) is a
usage error naming the option, before anything is read or allocated: exit 2, one line on
stderr, nothing on stdout, no file written.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from builders import assert_one_line_error, run_cli

from biotac_calib.core.errors import OptionError
from biotac_calib.fit.exponent import exponent_grid
from biotac_calib.options import (
    MAX_EXPONENTS,
    EvaluateOptions,
    LearnedOptions,
    PdcOptions,
    ReplayOptions,
    SweepOptions,
    exponent_count,
)

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

HUGE = [
    (["sweep-exponent", "--n-max", "1e9"], "--n-max"),
    (["sweep-exponent", "--n-max", "900", "--n-step", "1e-6"], "--n-step"),
    (["sweep-exponent", "--n-max", "1e300", "--n-step", "1e-300"], "--n-max"),
    (["sweep-exponent", "--n-min", "1e-300", "--n-step", "1e-300"], "--n-step"),
    (["sweep-exponent", "--folds", "1000000000"], "--folds"),
    (["sweep-exponent", "--seed", "-1"], "--seed"),
    (["fit-pdc", "--knee-max-n", "1e9", "--knee-step-n", "1e-9"], "--knee-step-n"),
    (["fit-pdc", "--knee-max-n", "1e300", "--knee-step-n", "1e-300"], "--knee-step-n"),
    (["fit-learned", "--folds", "1000000000"], "--folds"),
    (["fit-learned", "--degree", "1000000000"], "--degree"),
    (["fit-learned", *[a for k in range(60) for a in ("--ridge-alpha", f"{k + 1}e-3")]],
     "--ridge-alpha"),
    (["fit-electrodes", "--degree", "1000000000"], "--degree"),
    (["evaluate", "--folds", "1000000000"], "--folds"),
    (["evaluate", "--seed", "-5"], "--seed"),
    (["fit-temperature", "--min-tdc-range", "1e300"], "--min-tdc-range"),
    (["report", "--min-tdc-range", "1e300"], "--min-tdc-range"),
    (["synth", "probe", "-o", "x.bag", "--presses", "1000000000"], "--presses"),
    (["synth", "grasp", "-o", "x.bag", "--presses", "1000000000"], "--presses"),
    (["synth", "coldstart", "-o", "x.bag", "--minutes", "1e9"], "--minutes"),
    (["replay", "-o", "x.csv", "--history", "1000000000"], "--history"),
    (["replay", "-o", "x.csv", "--skip", "1000000000"], "--skip"),
    (["replay", "-o", "x.csv", "--reset-at", "1e300"], "--reset-at"),
    (["simulate-grasp", "--duration", "1e9"], "--duration"),
]


@pytest.mark.parametrize(("args", "flag"), HUGE, ids=lambda v: v if isinstance(v, str) else
                         " ".join(v)[:40])
def test_a_request_that_cannot_fit_is_a_usage_error_before_any_work(
        args: list[str], flag: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)  # default outputs (reports/...) would land here
    code, out, err = run_cli(args, capsys)
    assert code == 2 and out == "", err
    assert_one_line_error(err)
    assert flag in err
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a folder


@settings(max_examples=200, deadline=None, derandomize=True)
@given(n_min=st.floats(1e-300, 1e300), span=st.floats(0.0, 1e300), n_step=st.floats(1e-300, 1e300))
def test_any_exponent_grid_is_refused_or_fits(n_min: float, span: float, n_step: float) -> None:
    n_max = n_min + span
    try:
        opts = SweepOptions(n_min=n_min, n_max=n_max, n_step=n_step)
    except OptionError as exc:
        assert exc.parameter in ("n_step", "n_max", "n_min")
        return
    # accepted: the grid is small and is what the count says
    count = exponent_count(n_min, n_max, n_step)
    assert 1 <= count <= MAX_EXPONENTS
    assert exponent_grid(opts.n_min, opts.n_max, opts.n_step).size == count


@settings(max_examples=100, deadline=None, derandomize=True)
@given(knee_min=st.floats(0.2, 1e300), span=st.floats(1e-300, 1e300),
       step=st.floats(1e-300, 1e300))
def test_any_knee_grid_is_refused_or_fits(knee_min: float, span: float, step: float) -> None:
    try:
        opts = PdcOptions(knee_min_n=knee_min, knee_max_n=knee_min + span, knee_step_n=step)
    except OptionError:
        return
    assert 1 <= len(opts.knee_grid()) <= MAX_EXPONENTS


@settings(max_examples=100, deadline=None, derandomize=True)
@given(folds=st.integers(-10**20, 10**20), seed=st.integers(-10**20, 10**20),
       history=st.integers(-10**12, 10**12), skip=st.integers(-10**12, 10**12),
       reset=st.floats(allow_nan=True, allow_infinity=True))
def test_counts_folds_seeds_and_pipeline_sizes_are_bounded(folds: int, seed: int, history: int,
                                                           skip: int, reset: float) -> None:
    for make in (lambda: SweepOptions(folds=folds, seed=seed),
                 lambda: EvaluateOptions(folds=folds, seed=seed),
                 lambda: LearnedOptions(folds=folds, seed=seed)):
        try:
            opts = make()
        except OptionError as exc:
            assert exc.parameter in ("folds", "seed")
            continue
        assert 2 <= opts.folds <= 100 and opts.seed >= 0
    try:
        ReplayOptions(history=history, skip=skip, reset_at_s=(reset,))
    except OptionError as exc:
        assert exc.parameter in ("history", "skip", "reset_at_s")
    else:
        assert 1 <= history <= 1000 and 1 <= skip <= 100_000 and abs(reset) <= 1e9
