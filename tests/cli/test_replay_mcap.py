"""``replay -o OUT.mcap``: the processed signals as ROS 2 messages that the mcap reader and
rosbags open as they are (schema embedded, zstd chunks), equal to the replay's own values."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builders import run_cli

from biotac_calib.outputs.replay_mcap import MSG_TYPE, TOPIC


@pytest.fixture(scope="module")
def probe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from biotac_calib.sim.probe import ProbeParams
    from biotac_calib.sim.probe import probe as write_probe

    path = tmp_path_factory.mktemp("mcap") / "probe.bag"
    write_probe(path, params=ProbeParams(seed=2, presses=12))
    return path


def _replayed(probe: Path, cal_path: Path) -> dict[str, Any]:
    """What ``replay --calibration`` computes, through the library."""
    from biotac_calib.calibration import load_calibration
    from biotac_calib.ingest.reader import read_recording
    from biotac_calib.jobs.replay_job import checked_alphas, replay_job
    from biotac_calib.options import ReplayOptions

    rec, cal, opts = read_recording([probe]), load_calibration(cal_path), ReplayOptions()
    alphas, _ = checked_alphas(rec, opts, cal, source=str(cal_path))
    return dict(replay_job(rec, opts, alphas=alphas, calibration=cal).results)


def test_the_mcap_opens_in_the_mcap_reader_and_in_rosbags(
        probe: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from biotac_calib.calibration import load_calibration
    from biotac_calib.outputs.sample_calibration import sample_calibration

    cal_path = sample_calibration()
    out = tmp_path / "replay.mcap"
    code, _, err = run_cli(["replay", str(probe), "--calibration", str(cal_path), "-o", str(out)],
                           capsys)
    assert code == 0, err
    results = _replayed(probe, cal_path)
    with out.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    assert [(s.name, s.encoding) for s in summary.schemas.values()] == [(MSG_TYPE, "ros2msg")]
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert summary.statistics is not None
    counts = {c.topic: summary.statistics.channel_message_counts[c.id]
              for c in summary.channels.values()}
    assert counts == {TOPIC.format(sensor=sid): len(r) for sid, r in results.items()}

    cal = load_calibration(cal_path)
    with AnyReader([out]) as reader:  # the types come from the file's own schema
        for sid, r in results.items():
            conns = [c for c in reader.connections if c.topic == TOPIC.format(sensor=sid)]
            msgs: list[Any] = [reader.deserialize(raw, conns[0].msgtype)
                    for _, _, raw in reader.messages(connections=conns)]
            e = np.array([m.electrodes for m in msgs])
            np.testing.assert_array_equal(e, np.asarray(r.normalized_electrodes, np.float32))
            np.testing.assert_array_equal([m.pdc for m in msgs],
                                          np.asarray(r.normalized_pdc, np.float32))
            assert [m.state_contact for m in msgs] == list(np.asarray(r.contact, bool))
            assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs] == list(
                r.t_ns)
            force = np.array([m.normal_force for m in msgs])
            touching = np.array([m.contact for m in msgs])
            if cal.section(sid, "pdc") is not None:  # ff: the force calibration
                assert touching.any() and np.isfinite(force[touching]).all()
                assert np.nanmax(force) < 10.0 and np.isnan(force[~touching]).all()
                p = np.array([[m.contact_point.x, m.contact_point.y, m.contact_point.z]
                              for m in msgs])[touching]
                assert np.all(np.linalg.norm(p, axis=1) < 0.02)  # metres, on the skin
            else:
                assert np.isnan(force).all()


def test_the_mcap_is_smaller_than_its_recording(probe: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.mcap"
    assert run_cli(["replay", str(probe), "-o", str(out)], capsys)[0] == 0
    assert out.stat().st_size < probe.stat().st_size


def test_another_suffix_is_refused_before_reading(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["replay", str(tmp_path / "none.bag"), "-o",
                            str(tmp_path / "r.json")], capsys)
    assert code == 2 and ".parquet, .csv or .mcap" in err
