"""The real recordings (../shared/data/penn_bolt): every container, and the same values as rosbags'
own message loop."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from conftest import PENN, PENN_FILES, needs_penn

from biotac_calib.ingest import read_recording


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_penn_recordings(name: str) -> None:
    rec = read_recording([PENN / name])
    assert sorted(rec.sensors) == ["bt1", "bt2"]
    for stream in rec.sensors.values():
        assert len(stream) == PENN_FILES[name]
        assert stream.n_electrodes == 19
        assert np.all(np.diff(stream.t_ns) >= 0)
        assert 500 < np.median(stream.pdc) < 4000  # raw pressure counts, not garbage
        assert np.diff(stream.pac_offsets).tolist() == [22] * len(stream)
    assert rec.decoded_generic == 0


@needs_penn
def test_penn_containers_agree_with_rosbags_loop() -> None:
    """The bulk path gives exactly what rosbags' own message loop gives."""
    from rosbags.highlevel import AnyReader

    path = PENN / "glass_bottle_01"
    rec = read_recording([path])
    with AnyReader([path]) as reader:
        # messages are dynamic classes of the bag's own types: rosbags returns them as object
        rows: list[Any] = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    electrodes = np.array([[d.electrode_data for d in m.bt_data] for m in rows])
    pdc = np.array([[d.pdc_data for d in m.bt_data] for m in rows])
    np.testing.assert_array_equal(rec.sensors["bt1"].electrodes, electrodes[:, 0])
    np.testing.assert_array_equal(rec.sensors["bt2"].pdc, pdc[:, 1])
