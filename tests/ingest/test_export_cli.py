"""``biotac-calib export``: the tidy table's values, unit columns, CSV format, time source, split
bags, and failures that leave nothing behind."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from builders import T0, assert_one_line_error, run_cli, write_biotac_all
from conftest import PENN, PENN_FILES, needs_penn

ELECTRODES = [f"e{i}" for i in range(1, 20)]
BASE_COLUMNS = ["t_ns", "t_s", "sensor", *ELECTRODES, "pdc", "tdc", "tac", "pac0", "pac1"]
UNIT_COLUMNS = ["pdc_kpa", "tdc_c", "tac_c_per_s", *[f"{e}_kohm" for e in ELECTRODES]]


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_export_real_recordings(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t.csv"
    code, _, _ = run_cli(["export", str(PENN / name), "-o", str(out), "--units"], capsys)
    assert code == 0
    table = pd.read_csv(out)
    assert len(table) == 2 * PENN_FILES[name]
    assert sorted(table["sensor"].unique()) == ["bt1", "bt2"]
    assert {"e1", "e19", "pdc", "tdc", "tac", "pdc_kpa", "tdc_c", "e1_kohm"} <= set(table.columns)
    assert table["t_ns"].is_monotonic_increasing


def test_export_values_and_parquet(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    exp = write_biotac_all(tmp_path / "r.bag", n=12)
    code, _, _ = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "t.parquet"), "--units"],
                         capsys)
    assert code == 0
    table = pd.read_parquet(tmp_path / "t.parquet")
    ff = table[table["sensor"] == "ff"]
    np.testing.assert_array_equal(ff[ELECTRODES].to_numpy(), exp.electrodes["ff"])
    np.testing.assert_array_equal(ff["t_ns"].to_numpy(), exp.t_ns)
    # eq. 3.2 tared on the first sample; eq. 3.4 by hand for one value
    np.testing.assert_allclose(ff["pdc_kpa"], (exp.pdc["ff"] - exp.pdc["ff"][0]) * 0.0365)
    x = exp.tdc["ff"][0] / 4095
    assert ff["tdc_c"].iloc[0] == pytest.approx(4025 / np.log((155183 - 46555 * x) / x) - 273.15)
    assert list(table["sensor"][:5]) == ["ff", "mf", "rf", "lf", "th"]  # time, then finger order


def test_export_units_columns_and_csv_decimals(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    exp = write_biotac_all(tmp_path / "r.bag", n=6, seed=3)
    out = tmp_path / "t.csv"
    code, _, _ = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(out), "--units"], capsys)
    assert code == 0
    lines = out.read_text().splitlines()
    header = lines[0].split(",")
    assert header == BASE_COLUMNS + UNIT_COLUMNS
    floats = [header.index(c) for c in ["t_s", *UNIT_COLUMNS]]
    for line in lines[1:]:
        fields = line.split(",")
        for i in floats:  # CSV floats have 6 decimals (eq. 3.1 is inf at E = 0)
            assert re.fullmatch(r"-?\d+\.\d{6}|inf", fields[i]), (header[i], fields[i])
    table = pd.read_csv(out)
    ff = table[table["sensor"] == "ff"]
    # eq. 3.5 and eq. 3.1 by hand for one sample, to the 6 decimals written
    x = exp.tac["ff"][2] / 4095
    assert ff["tac_c_per_s"].iloc[2] == pytest.approx(-41.07 / np.log((155183 - 46555 * x) / x), abs=1e-6)
    e = float(exp.electrodes["ff"][2, 4])
    assert ff["e5_kohm"].iloc[2] == pytest.approx((4095 / e - 1) * 10, abs=1e-6)
    code, _, _ = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "plain.csv")], capsys)
    assert code == 0
    assert pd.read_csv(tmp_path / "plain.csv").columns.tolist() == BASE_COLUMNS


def test_export_time_source_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps = T0 + np.arange(8, dtype=np.int64) * 10_000_000
    log_ns = stamps + 2_500_000 + np.arange(8) * 1_001  # received later, jittered
    write_biotac_all(tmp_path / "r.bag", n=8, stamps_ns=stamps, log_ns=log_ns)
    for args, want in (([], stamps), (["--time-source", "log"], log_ns)):
        out = tmp_path / f"t{len(args)}.csv"
        code, _, _ = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(out), *args], capsys)
        assert code == 0
        table = pd.read_csv(out)
        np.testing.assert_array_equal(table[table["sensor"] == "ff"]["t_ns"], want)


def test_same_input_same_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "r.bag", n=12)
    for name in ("a.csv", "b.csv"):
        args = ["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / name), "--units"]
        assert run_cli(args, capsys)[0] == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_failed_export_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_biotac_all(tmp_path / "mix.bag", n=10, electrode_counts=np.array([19] * 5 + [24] * 5))
    before = set(tmp_path.iterdir())
    code, _, err = run_cli(["export", str(tmp_path / "mix.bag"), "-o", str(tmp_path / "t.csv")], capsys)
    assert "mixed electrode counts" in err
    assert code == 1
    assert set(tmp_path.iterdir()) == before


def test_export_split_bags_and_mixed_electrode_counts(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from biotac_calib.ingest import read_recording
    from biotac_calib.ingest.export import recording_table

    t = np.arange(20, dtype=np.int64) * 10_000_000 + 10**18
    write_biotac_all(tmp_path / "s_0.bag", n=10, stamps_ns=t[:10])
    write_biotac_all(tmp_path / "s_1.bag", n=10, stamps_ns=t[10:], seed=4)
    code, _, _ = run_cli(["export", str(tmp_path / "s_1.bag"), str(tmp_path / "s_0.bag"), "-o",
                          str(tmp_path / "t.csv")], capsys)
    assert code == 0
    table = pd.read_csv(tmp_path / "t.csv")
    np.testing.assert_array_equal(table[table["sensor"] == "ff"]["t_ns"], t)
    write_biotac_all(tmp_path / "rh.bag", n=5, topic="/rh/tactile")
    write_biotac_all(tmp_path / "sp.bag", n=5, topic="/lh/tactile", n_electrodes=24)
    rh = recording_table(read_recording([tmp_path / "rh.bag"]))
    assert "e20" not in rh.columns
    both = recording_table(read_recording([tmp_path / "rh.bag", tmp_path / "sp.bag"]))
    assert both[both["sensor"] == "ff"]["e24"].isna().all()
    assert both[both["sensor"] == "lh_ff"]["e24"].notna().all()


def test_write_failure_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    import biotac_calib.ingest.export as export

    write_biotac_all(tmp_path / "r.bag", n=5)
    (tmp_path / "afile").write_text("")
    args = ["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "afile" / "t.csv")]
    code, _, err = run_cli(args, capsys)
    assert code == 2  # a file in the way is caught before any work
    assert_one_line_error(err)
    assert "afile" in err

    def disk_full(*_: object, **__: object) -> int:
        raise OSError(28, "No space left on device", str(tmp_path / "t.csv"))

    monkeypatch.setattr(export, "export_table", disk_full)
    code, _, err = run_cli(["export", str(tmp_path / "r.bag"), "-o", str(tmp_path / "t.csv")], capsys)
    assert code == 1
    # a failed run says only its error (the reading's counts line is for runs that succeed)
    assert_one_line_error(err)
    assert "No space left on device" in err
