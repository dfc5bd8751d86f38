"""NaN and infinite wrench values (docs/guarantees.md, "Wrench").

F/T samples whose force is NaN or infinite are dropped before the alignment and counted in a
warning the commands print; the tactile samples in the gap they leave have no truth, and a
press is segmented around the gap, not split by it. Before, the NaN force interpolated to a
magnitude of 0 (a press cut in two), numpy warned, and the calibration was written silently.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from builders import (
    hand_rig,
    press_centres_s,
    run_cli,
    sha256_of,
    tags_static,
    wrench_of,
    write_damaged,
)

from biotac_calib.groundtruth import RigStreams, Truth, ground_truth, load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.quality import wrench_notes

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

NAN, INF = 200, 10
"""The issue's case: 200 NaN messages in one press, 10 infinite ones in another."""


@pytest.fixture(scope="module")
def probes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same synthetic probe session (8 presses) clean, and with NAN NaN F/T samples in the
    middle of press 5 and INF infinite ones in press 2."""
    root = tmp_path_factory.mktemp("wrench")
    syn = write_damaged(root / "clean.bag", presses=8)
    centre = press_centres_s(syn)
    write_damaged(root / "nan.bag", presses=8, nan_at_s=float(centre[5]), nan_count=NAN,
                  inf_at_s=float(centre[2]), inf_count=INF)
    return {"clean": root / "clean.bag", "nan": root / "nan.bag"}


def _truth(path: Path) -> Truth:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        rec = read_recording([path])
        return ground_truth(rec, load_rig(path.with_name(f"{path.stem}.rig.yaml")),
                            sensor_id="ff")


def test_non_finite_wrench_samples_are_dropped_and_counted_and_no_press_is_split(
        probes: dict[str, Path]) -> None:
    clean, damaged = _truth(probes["clean"]), _truth(probes["nan"])
    assert damaged.counts["nonfinite_wrench"] == NAN + INF
    assert clean.counts["nonfinite_wrench"] == 0
    # the same presses, sample for sample: segmented around the gaps
    assert [(p.first, p.last) for p in damaged.presses] == [(p.first, p.last)
                                                           for p in clean.presses]
    # the samples in the gaps have no truth; all the others keep theirs
    gap = damaged.counts["wrench_gap"]
    assert gap >= 0.8 * NAN / 250 * 100  # 200 samples of a 250 Hz F/T: 0.8 s of 100 Hz tactile
    assert damaged.counts["valid"] == clean.counts["valid"] - gap
    assert not np.isnan(damaged.force_magnitude_n[damaged.valid]).any()
    [note] = wrench_notes(read_recording([probes["nan"]]).wrench)
    assert f"{NAN + INF} of " in note and f"({NAN} NaN, {INF} infinite)" in note


def test_sweep_warns_with_the_count_and_writes_the_calibration_of_the_whole_presses(
        probes: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = sha256_of(probes["nan"])
    code, out, err = run_cli(["sweep-exponent", str(probes["nan"]), "-o", str(tmp_path / "s"),
                              "--no-plots", "--json"], capsys)
    assert code == 0, err
    assert "RuntimeWarning" not in err and "Traceback" not in err
    [line] = [x for x in err.splitlines() if x.startswith("warning: wrench")]
    assert f"{NAN + INF} of " in line and "dropped" in line
    summary = json.loads(out)
    assert summary["presses"] == len(_truth(probes["clean"]).presses) == 8
    assert (tmp_path / "s" / "calibration.yaml").is_file()
    assert sha256_of(probes["nan"]) == before


# ----------------------------------------------------------------------------- any position

T_W = np.arange(0, 7_000_000_000, 2_000_000)  # 500 Hz F/T, 7 s
PRESSES_S = ((1.0, 2.2), (3.2, 4.2), (5.2, 6.2))
"""Three presses (start, end); 1 s idle between them."""


def _force_profile() -> np.ndarray:
    t = T_W / 1e9
    z = np.zeros(t.size)
    for a, b in PRESSES_S:
        inside = (t >= a) & (t <= b)
        z[inside] = 2.0 * np.sin(np.pi * (t[inside] - a) / (b - a))
    return np.column_stack([np.zeros(t.size), np.zeros(t.size), z])


def _streams(force: np.ndarray) -> RigStreams:
    t_tag = np.arange(0, 7_100_000_000, 33_333_333)
    tags = {1: tags_static(t_tag, 1, [0.1, 0.0, 0.5], [0, 0, 0.7071068, 0.7071068]),
            9: tags_static(t_tag, 9, [0.1, 0.005, 0.461], [0, 0, 0, 1])}
    return RigStreams(np.arange(0, 7_000_000_000, 10_000_000), tags, wrench_of(T_W, force))


CLEAN = ground_truth(_streams(_force_profile()), hand_rig())


@settings(max_examples=60, deadline=None, derandomize=True)
@given(runs=st.lists(st.tuples(st.integers(0, T_W.size - 1), st.integers(1, 200),
                               st.sampled_from([np.nan, np.inf, -np.inf]),
                               st.sampled_from(["x", "z", "all"])), min_size=1, max_size=2))
def test_non_finite_runs_anywhere_never_split_a_press(
        runs: list[tuple[int, int, float, str]]) -> None:
    force = _force_profile()
    cols = {"x": [0], "z": [2], "all": [0, 1, 2]}
    for start, length, value, which in runs:
        force[start:start + length, cols[which]] = value
    bad = int((~np.isfinite(force).all(axis=1)).sum())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        truth = ground_truth(_streams(force), hand_rig())
    assert truth.counts["nonfinite_wrench"] == bad
    # every press found lies in one true press and no true press holds two of them (runs of at
    # most 2 x 0.4 s cannot bridge the 1 s between presses)
    owner = [{k for k, c in enumerate(CLEAN.presses) if p.first <= c.last and c.first <= p.last}
             for p in truth.presses]
    assert all(len(o) == 1 for o in owner), owner
    flat = [next(iter(o)) for o in owner]
    assert len(flat) == len(set(flat))
    # a valid sample has a finite, aligned force; the drops still add up
    assert np.isfinite(truth.force_magnitude_n[truth.valid]).all()
    c = truth.counts
    assert c["valid"] + c["below_force"] + c["off_surface"] + c["saturated"] <= c["in_press"]
