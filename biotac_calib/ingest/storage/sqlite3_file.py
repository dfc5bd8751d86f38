"""sqlite3 storage (rosbag2's ``.db3``, standalone or inside a ROS2 bag folder): one SQL query.

The module is named ``sqlite3_storage`` so that it never shadows the standard ``sqlite3``.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np

from biotac_calib.ingest.batch import RawBatch


def raw_sqlite3(path: Path, topic: str) -> RawBatch:
    """Raw messages of ``topic`` in ``path``, ordered by timestamp, then row id."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        rows = con.execute(
            "SELECT m.timestamp, m.data FROM messages m JOIN topics t ON m.topic_id = t.id "
            "WHERE t.name = ? ORDER BY m.timestamp, m.id",
            (topic,),
        ).fetchall()
    finally:
        con.close()
    times = np.fromiter((r[0] for r in rows), np.int64, len(rows))
    return RawBatch.from_messages([r[1] for r in rows], times)
