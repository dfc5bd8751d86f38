"""ROS1 bags: compressed chunks, split bags, truncated files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from builders import assert_sensors_match, write_biotac_all

from biotac_calib.core.errors import RecordingError, UsageError
from biotac_calib.ingest import read_recording


@pytest.mark.parametrize("compression", ["bz2", "lz4"])
def test_ros1_compressed_chunks(tmp_path: Path, compression: str) -> None:
    exp = write_biotac_all(tmp_path / "c.bag", compression=compression, n=60, chunk_size=4000)
    rec = read_recording([tmp_path / "c.bag"])
    assert_sensors_match(rec.sensors, exp)


def test_split_bags_merge_in_time_order(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "whole.bag", n=40)
    t = exp.t_ns
    a = write_biotac_all(tmp_path / "a_1.bag", n=20, seed=5, stamps_ns=t[20:])
    b = write_biotac_all(tmp_path / "a_0.bag", n=20, seed=6, stamps_ns=t[:20])
    rec = read_recording([tmp_path / "a_1.bag", tmp_path / "a_0.bag"])  # given out of order
    ff = rec.sensors["ff"]
    np.testing.assert_array_equal(ff.t_ns, t)
    np.testing.assert_array_equal(ff.electrodes, np.concatenate([b.electrodes["ff"], a.electrodes["ff"]]))
    assert len(rec.sources) == 2


def test_same_recording_twice_is_refused(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "a.bag", n=5)
    with pytest.raises(UsageError, match="given twice"):
        read_recording([tmp_path / "a.bag", tmp_path / ".." / tmp_path.name / "a.bag"])


def test_truncated_bag(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "t.bag", n=50)
    data = (tmp_path / "t.bag").read_bytes()
    (tmp_path / "cut.bag").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated|corrupt|index"):
        read_recording([tmp_path / "cut.bag"])
