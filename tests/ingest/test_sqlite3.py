"""sqlite3 storage: a ROS2 bag folder and a standalone ``.db3`` file (README, Inputs)."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import pytest
from builders import assert_sensors_match, write_biotac_all

from biotac_calib.ingest import read_recording


@pytest.mark.parametrize("definitions", ["embedded", "none"])
def test_standalone_db3_file(tmp_path: Path, definitions: str) -> None:
    exp = write_biotac_all(tmp_path / "folder", fmt="sqlite3", n=12)
    db = tmp_path / "alone.db3"
    shutil.copy(next((tmp_path / "folder").glob("*.db3")), db)
    shutil.rmtree(tmp_path / "folder")  # nothing but the file: no metadata.yaml beside it
    if definitions == "none":
        con = sqlite3.connect(db)
        con.execute("DELETE FROM message_definitions")
        con.commit()
        con.close()
    rec = read_recording([db])
    assert [(s.path, s.container) for s in rec.sources] == [(db, "sqlite3")]
    assert rec.decoded_fast == 12 and rec.decoded_generic == 0
    assert_sensors_match(rec.sensors, exp)
