"""Message variants: every BiotacAll layout and BioTacHand in every container decode to the values
written; unplugged fingers and mixed electrode counts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from builders import assert_sensors_match, write_biotac_all, write_biotac_hand

from biotac_calib.core.errors import RecordingError
from biotac_calib.ingest import read_recording

CONTAINERS = [("bag", "x.bag"), ("mcap", "x.mcap"), ("mcap-folder", "xbag"), ("sqlite3", "xdb")]


@pytest.mark.parametrize(("fmt", "name"), CONTAINERS)
@pytest.mark.parametrize("variant", ["current", "2015", "2011"])
def test_biotac_all_variants_every_container(tmp_path: Path, fmt: str, name: str, variant: str) -> None:
    exp = write_biotac_all(tmp_path / name, fmt=fmt, variant=variant, n=30)
    rec = read_recording([tmp_path / name])
    assert rec.decoded_generic == 0 and rec.decoded_fast == 30
    assert_sensors_match(rec.sensors, exp, pac_in_msg=variant == "current")
    if variant != "current":  # no pac buffer: the samples are pac0, pac1
        ff = rec.sensors["ff"]
        np.testing.assert_array_equal(ff.pac, np.stack([exp.pac0["ff"], exp.pac1["ff"]], axis=1))


def test_variable_pac_counts_and_biotac_sp(tmp_path: Path) -> None:
    exp = write_biotac_all(tmp_path / "v.mcap", fmt="mcap", n=25, pac_counts=(19, 20, 22), n_electrodes=24)
    rec = read_recording([tmp_path / "v.mcap"])
    assert rec.sensors["th"].n_electrodes == 24
    assert_sensors_match(rec.sensors, exp)
    with pytest.raises(ValueError, match="varies"):
        _ = rec.sensors["ff"].pac


@pytest.mark.parametrize(("fmt", "name"), CONTAINERS)
def test_biotac_hand(tmp_path: Path, fmt: str, name: str) -> None:
    exp = write_biotac_hand(tmp_path / name, fmt=fmt)
    rec = read_recording([tmp_path / name])
    assert_sensors_match(rec.sensors, exp)
    assert rec.sensors["bt2"].serial == "BT0002"
    np.testing.assert_array_equal(rec.sensors["bt1"].pac0, [p[0] for p in exp.pac["bt1"]])


def test_unplugged_fingers_are_reported_not_returned(tmp_path: Path) -> None:
    write_biotac_all(tmp_path / "u.bag", n=10, unplugged=(2, 3))
    rec = read_recording([tmp_path / "u.bag"])
    assert list(rec.sensors) == ["ff", "mf", "th"]
    assert rec.unplugged == ("rf", "lf")


def test_mixed_electrode_counts(tmp_path: Path) -> None:
    counts = np.array([19] * 10 + [24] * 10)
    write_biotac_all(tmp_path / "mix.bag", n=20, n_electrodes=19, electrode_counts=counts)
    with pytest.raises(RecordingError, match="mixed electrode counts"):
        read_recording([tmp_path / "mix.bag"])
