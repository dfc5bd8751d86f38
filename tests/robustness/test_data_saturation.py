"""Saturated counts (docs/guarantees.md, "Saturation").

An electrode or pdc at 0 or 4095 is at a rail of the 12-bit converter. Every fit command warns
with the sensor, the channels, the time span and the count, and the fits leave those samples
out (counted). Before, 400 messages of stuck channels passed without a word.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from builders import damage_synthesis, run_cli, sha256_of, stream_from_arrays, write_damaged

from biotac_calib.fit.probe_samples import probe_samples
from biotac_calib.fit.temperature_fit import fit_temperature
from biotac_calib.groundtruth import load_rig
from biotac_calib.ingest import read_recording
from biotac_calib.ingest.quality import saturated_samples, saturation_spans
from biotac_calib.sim.coldstart import build_coldstart
from biotac_calib.sim.synth_recording import write_synthesis

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

pytestmark = pytest.mark.slow  # left out of make test-fast (docs/decisions.md, Test speed)

STUCK = 400
"""The issue's case: channels stuck for 400 messages (4 s at 100 Hz)."""


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A 3-minute cold start with ff e5 and pdc at 4095 and e9 at 0 for STUCK messages from
    60 s, and an 8-press probe session with ff e17 and pdc at 4095 from 20 s."""
    root = tmp_path_factory.mktemp("saturation")
    cold, probe = root / "cold.bag", root / "probe.bag"
    stuck = damage_synthesis(build_coldstart(None, minutes=3.0, seed=3), saturate_at_s=60.0,
                             saturate_count=STUCK, channels=("e5", "pdc"))
    write_synthesis(damage_synthesis(stuck, saturate_at_s=60.0, saturate_count=STUCK,
                                     channels=("e9",), level=0), cold)
    write_damaged(probe, presses=8, saturate_at_s=20.0, saturate_count=STUCK,
                  channels=("e17", "pdc"))
    return {"cold": cold, "probe": probe}


def test_fit_temperature_warns_with_sensor_channels_span_and_count_and_leaves_them_out(
        recordings: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cold = recordings["cold"]
    before = sha256_of(cold)
    code, _, err = run_cli(["fit-temperature", str(cold), "-o", str(tmp_path / "cal.yaml")],
                           capsys)
    assert code == 0, err
    lines = [x for x in err.splitlines() if x.startswith("warning: sensor ff")]
    assert any(re.search(rf"ff e5, pdc saturated \(at 4095\) in {STUCK} of \d+ samples, "
                         r"60\.000\.\.63\.990 s", x) for x in lines), err
    assert any(f"ff e9 saturated (at 0) in {STUCK} of" in x for x in lines), err
    assert any(f"{STUCK} samples with a saturated count are left out" in x for x in lines), err
    assert not any(x.startswith("warning: sensor mf") for x in err.splitlines())
    assert sha256_of(cold) == before
    fit = fit_temperature(read_recording([cold]), sensors=["ff"]).sensors["ff"]
    stream = read_recording([cold]).sensors["ff"]
    sat = saturated_samples(stream)
    assert int(sat.sum()) == fit.n_saturated == STUCK
    assert not fit.idle_masks[0][sat].any()


def test_probe_fits_leave_saturated_samples_out_counted(
        recordings: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    probe = recordings["probe"]
    rec = read_recording([probe])
    samples = probe_samples(rec, load_rig(probe.with_name("probe.rig.yaml")), sensor_id="ff")
    sat_t = rec.sensors["ff"].t_ns[saturated_samples(rec.sensors["ff"])]
    assert sat_t.size == STUCK
    assert not np.isin(samples.t_ns, sat_t).any()
    assert samples.counts["saturated"] > 0  # the stuck span covers presses
    assert samples.counts["valid"] == len(samples)
    code, _, err = run_cli(["sweep-exponent", str(probe), "-o", str(tmp_path / "s"),
                            "--no-plots"], capsys)
    assert code == 0, err
    assert f"warning: sensor ff e17, pdc saturated (at 4095) in {STUCK} of" in err


def test_replay_warns_the_same_spans_and_says_what_it_does_with_them(
        recordings: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cold = recordings["cold"]
    code, _, err = run_cli(["replay", str(cold), "--sensor", "ff", "-o",
                            str(tmp_path / "r.parquet")], capsys)
    assert code == 0, err
    assert re.search(rf"warning: sensor ff e5, pdc saturated \(at 4095\) in {STUCK} of \d+ "
                     r"samples, 60\.000\.\.63\.990 s", err), err
    assert f"{STUCK} samples with a saturated count are replayed as recorded" in err
    code, _, err = run_cli(["replay", str(cold), "--sensor", "mf", "-o",
                            str(tmp_path / "m.parquet")], capsys)
    assert code == 0 and "saturated" not in err  # a clean sensor: no word about it


def test_inspect_lists_every_saturated_channel_with_spans_and_count(
        recordings: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    import json

    cold = recordings["cold"]
    code, out, err = run_cli(["inspect", str(cold), "--json"], capsys)
    assert code == 0, err
    rows = json.loads(out)["saturated"]
    assert [(r["sensor"], r["channel"], r["level"], r["samples"]) for r in rows] == [
        ("ff", "e5", 4095, STUCK), ("ff", "e9", 0, STUCK), ("ff", "pdc", 4095, STUCK)]
    assert all(r["spans_s"] == [[60.0, 63.99]] for r in rows)
    code, out, _ = run_cli(["inspect", str(cold)], capsys)
    assert code == 0
    assert re.search(rf"ff +e5 +at 4095 +{STUCK} of \d+ samples in 1 span: 60\.000\.\.63\.990 s",
                     out), out
    code, out, _ = run_cli(["inspect", str(recordings["probe"]), "--json"], capsys)
    assert [(r["channel"], r["samples"]) for r in json.loads(out)["saturated"]] == [
        ("e17", STUCK), ("pdc", STUCK)]


# ---------------------------------------------------------------------------- any span

@settings(max_examples=80, deadline=None, derandomize=True)
@given(runs=st.lists(st.tuples(st.integers(0, 19), st.integers(0, 299), st.integers(1, 60),
                               st.sampled_from([0, 4095])), max_size=6),
       seed=st.integers(0, 2**16))
def test_spans_are_exactly_the_runs_at_a_rail(runs: list[tuple[int, int, int, int]],
                                              seed: int) -> None:
    rng = np.random.default_rng(seed)
    counts = rng.integers(1, 4095, (300, 20))  # never at a rail by themselves
    for channel, start, length, level in runs:
        counts[start:start + length, channel] = level
    stream = stream_from_arrays(counts[:, :19], counts[:, 19], np.full(300, 2000))
    spans = saturation_spans(stream)
    # rebuild the rail masks from the spans: exactly the counts at a rail, runs maximal
    mask = np.zeros((300, 20), dtype=bool)
    for s in spans:
        j = 19 if s.channel == "pdc" else int(s.channel[1:]) - 1
        block = counts[s.first:s.last + 1, j]
        assert (block == s.level).all() and s.samples == block.size
        assert s.first == 0 or counts[s.first - 1, j] != s.level
        assert s.last == 299 or counts[s.last + 1, j] != s.level
        assert s.start_ns == stream.t_ns[s.first] and s.stop_ns == stream.t_ns[s.last]
        mask[s.first:s.last + 1, j] = True
    np.testing.assert_array_equal(mask, (counts == 0) | (counts == 4095))
    np.testing.assert_array_equal(saturated_samples(stream), mask.any(axis=1))
