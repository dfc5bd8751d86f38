"""Times: header stamps, receive (log) time, zero stamps and stamps that go backwards."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from builders import T0, write_biotac_all

from biotac_calib.core.errors import OptionError, RecordingError
from biotac_calib.ingest import read_recording


def test_time_source_log_and_zero_stamp_fallback(tmp_path: Path) -> None:
    log_ns = T0 + np.arange(10, dtype=np.int64) * 10_000_000
    write_biotac_all(tmp_path / "z.bag", n=10, stamps_ns=np.zeros(10, np.int64), log_ns=log_ns)
    rec = read_recording([tmp_path / "z.bag"])
    assert any("zero" in w for w in rec.warnings)
    log = read_recording([tmp_path / "z.bag"], time_source="log")
    np.testing.assert_array_equal(rec.sensors["ff"].t_ns, log.sensors["ff"].t_ns)
    np.testing.assert_array_equal(log.sensors["ff"].t_ns, log_ns)


def test_timestamps_going_backwards(tmp_path: Path) -> None:
    stamps = T0 + np.arange(20, dtype=np.int64) * 10_000_000
    stamps[12] = stamps[5]
    log_ns = T0 + np.arange(20, dtype=np.int64) * 10_000_000 + 1
    write_biotac_all(tmp_path / "back.bag", n=20, stamps_ns=stamps, log_ns=log_ns)
    with pytest.raises(RecordingError, match="backwards at message 12.*`time_source` log"):
        read_recording([tmp_path / "back.bag"])
    rec = read_recording([tmp_path / "back.bag"], time_source="log")
    assert len(rec.sensors["ff"]) == 20


def test_unknown_time_source_names_the_parameter(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "r.bag", n=3)
    with pytest.raises(OptionError, match=r"^`time_source` must be header or log, not 'gps'$"):
        read_recording([tmp_path / "r.bag"], time_source="gps")
