"""mcap files and folders: truncated and corrupt files, unreadable metadata."""

from __future__ import annotations

from pathlib import Path

import pytest
from builders import write_biotac_all

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest import read_recording


def test_truncated_and_corrupt_mcap(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "t.mcap", fmt="mcap", n=50)
    data = (tmp_path / "t.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated|corrupt"):
        read_recording([tmp_path / "cut.mcap"])
    garbage = bytearray(data)
    garbage[200:4000] = b"\x00" * 3800  # inside the chunk: records no longer parse
    (tmp_path / "bad.mcap").write_bytes(bytes(garbage))
    with pytest.raises(RecordingError):
        read_recording([tmp_path / "bad.mcap"])


def test_multiline_reader_errors_become_one_line(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "gb", fmt="mcap-folder", n=5)
    meta = tmp_path / "gb" / "metadata.yaml"
    meta.write_text(meta.read_text().replace("storage_identifier:", "storage_identifier: [\n  x: {"))
    with pytest.raises(RecordingError) as info:
        read_recording([tmp_path / "gb"])
    assert "\n" not in str(info.value)
