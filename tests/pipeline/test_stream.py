"""The streaming pipeline (one sample at a time) gives what ``replay`` gives, bitwise: on a
synthetic grasp recording with and without alpha, with manual resets, with an electrode
calibration section, and on the real Penn recordings."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builders import stream_from_arrays
from conftest import PENN, PENN_FILES, needs_penn
from numpy.lib.stride_tricks import sliding_window_view

from biotac_calib.core.errors import CalibrationFileError
from biotac_calib.core.geometry import ELECTRODE_SURFACE_MM
from biotac_calib.fit.electrode_fit import electrode_minima, electrode_section, fit_electrodes
from biotac_calib.fit.probe_samples import ProbeSamples
from biotac_calib.ingest import SensorStream, read_recording
from biotac_calib.pipeline import PipelineConfig, ReplayResult, contact_intervals, replay
from biotac_calib.pipeline.calibration_stage import CalibrationStep
from biotac_calib.pipeline.electrode_stage import steps_from_sections
from biotac_calib.pipeline.streaming import (
    ElectrodeSampleStep,
    PipelineSample,
    SampleStep,
    StreamingPipeline,
    _numpy_sum,
    sample_steps_from_sections,
)
from biotac_calib.sim.grasp_scenario import grasp


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, SensorStream],
                                                                  dict[str, Any]]:
    """A written and re-read grasp session (ff and th grasp, the others idle) and its truth."""
    made = grasp(tmp_path_factory.mktemp("grasp") / "grasp.bag", seed=4, grasps=5)
    rec = read_recording([made.recording])
    truth = yaml.safe_load(made.truth.read_text())
    return dict(rec.sensors), truth


def _run(pipe: StreamingPipeline, s: SensorStream, *, with_t: bool = False,
         resets_before: frozenset[int] = frozenset()) -> list[PipelineSample]:
    out = []
    for i in range(len(s)):
        if i in resets_before:
            pipe.reset()
        out.append(pipe.step(s.electrodes[i], int(s.pdc[i]), int(s.tdc[i]),
                             int(s.t_ns[i]) if with_t else None))
    return out


def _assert_same(out: list[PipelineSample], r: ReplayResult) -> None:
    """Every field of every sample equals replay's arrays at that sample, bitwise."""
    assert len(out) == len(r)
    fields = {
        "normalized_electrodes": r.normalized_electrodes, "normalized_pdc": r.normalized_pdc,
        "calibrated_electrodes": r.calibrated_electrodes, "calibrated_pdc": r.calibrated_pdc,
        "state_contact": r.contact,
    }
    for name, want in fields.items():
        got = np.array([getattr(o, name) for o in out])
        np.testing.assert_array_equal(got, want, err_msg=name)
    resets = np.flatnonzero([o.offset_reset for o in out])
    np.testing.assert_array_equal(resets, r.offset_reset_indices)


@pytest.mark.parametrize("sid", ["ff", "th", "mf"])
@pytest.mark.parametrize("with_alpha", [True, False])
def test_stream_equals_replay_on_a_grasp_recording(
    recording: tuple[dict[str, SensorStream], dict[str, Any]], sid: str, with_alpha: bool
) -> None:
    streams, truth = recording
    s = streams[sid]
    alpha = np.asarray(truth["sensors"][sid]["alpha"]) if with_alpha else None
    r = replay(s, alpha=alpha)
    assert r.offset_reset_indices.size > 10
    # the five grasps are five contacts of the state machine; mf stays idle
    assert len(contact_intervals(r)) == (0 if sid == "mf" else 5)
    pipe = StreamingPipeline(alpha=alpha)
    out = _run(pipe, s)
    _assert_same(out, r)
    assert pipe.n_samples == len(s) and pipe.offset_index == r.offset_index[-1]
    # no steps: the calibrated electrodes are the normalized ones, as replay returns them
    assert all(o.calibrated_electrodes is o.normalized_electrodes for o in out[:50])


@pytest.mark.parametrize("config", [PipelineConfig(ema_alpha=0.3),
                                    PipelineConfig(ema_alpha=1.0, skip=7, history=3),
                                    PipelineConfig(skip=10, history=9, pdc_threshold=2.0),
                                    PipelineConfig(skip=3, history=20, pdc_threshold=1.0)])
def test_stream_equals_replay_with_other_settings(
    recording: tuple[dict[str, SensorStream], dict[str, Any]], config: PipelineConfig
) -> None:
    # alpha 0.3: lfilter's internal first value (c x0 + a x0) is not x0, the later outputs
    # descend from it; a full history of 8 or more values is summed pairwise by numpy
    streams, truth = recording
    s = streams["ff"]
    alpha = np.asarray(truth["sensors"]["ff"]["alpha"])
    _assert_same(_run(StreamingPipeline(alpha=alpha, config=config), s),
                 replay(s, alpha=alpha, config=config))


def test_history_sum_is_numpys_window_sum() -> None:
    # normalize's full-history mean: sliding_window_view(pc, m).sum(axis=-1), pairwise from 8
    rng = np.random.default_rng(2)
    for m in [*range(1, 34), 127, 128, 129, 300]:
        pc = rng.normal(1500.0, 3.0, 40 + m) * np.pi
        want = sliding_window_view(pc, m).sum(axis=-1)
        values = pc.tolist()
        got = [_numpy_sum(values, i, m) for i in range(len(values) - m + 1)]
        np.testing.assert_array_equal(got, want, err_msg=str(m))
    # not the sequential sum from 8 on: the order of the additions matters in the last bit
    assert any(_numpy_sum(pc.tolist(), i, 9) != sum(pc[i:i + 9].tolist(), 0.0) for i in range(40))


def test_manual_resets_from_the_config_and_the_reset_service(
    recording: tuple[dict[str, SensorStream], dict[str, Any]]
) -> None:
    streams, _ = recording
    s = streams["th"]
    t = s.t_ns
    # before the first sample (-> sample 0), between samples, on a sample, on a checkpoint,
    # two in one sample period, and after the end
    times = (int(t[0]) - 5, int(t[300]) + 1, int(t[1000]), int(t[1499]), int(t[2000]) + 2,
             int(t[2000]) + 3, int(t[-1]) + 10)
    config = PipelineConfig(manual_resets_ns=times)
    r = replay(s, config=config)
    np.testing.assert_array_equal(r.manual_reset_indices[:5], [0, 301, 1000, 1499, 2001])
    _assert_same(_run(StreamingPipeline(alpha=None, config=config), s, with_t=True), r)
    # reset() before a sample: the same as a manual reset time just before it
    _assert_same(_run(StreamingPipeline(alpha=None), s,
                      resets_before=frozenset({0, 301, 1000, 1499, 2001})), r)
    with pytest.raises(ValueError, match="t_ns"):
        StreamingPipeline(alpha=None, config=config).step(s.electrodes[0], 1.0, 1.0)


def test_inputs_lists_or_arrays_and_restart(
    recording: tuple[dict[str, SensorStream], dict[str, Any]]
) -> None:
    streams, truth = recording
    s = streams["ff"]
    alpha = truth["sensors"]["ff"]["alpha"]  # a plain list is taken too
    pipe = StreamingPipeline(alpha=alpha)
    first = [pipe.step(s.electrodes[i], float(s.pdc[i]), float(s.tdc[i])) for i in range(400)]
    pipe.restart()
    again = [pipe.step(s.electrodes[i].tolist(), int(s.pdc[i]), int(s.tdc[i]))
             for i in range(400)]
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.normalized_electrodes, b.normalized_electrodes)
        assert (a.normalized_pdc, a.state_contact, a.offset_reset) == (
            b.normalized_pdc, b.state_contact, b.offset_reset)
    assert pipe.n_samples == 400
    with pytest.raises(ValueError, match="19 values"):
        pipe.step(s.electrodes[0][:18], 1.0, 1.0)
    with pytest.raises(ValueError, match="18 values"):
        StreamingPipeline(alpha=np.zeros(18))
    sp24 = StreamingPipeline(alpha=None, n_electrodes=24)  # a BioTac SP
    assert sp24.step(np.arange(24), 5.0, 3.0).normalized_electrodes.shape == (24,)


# ------------------------------------------------------------------- calibration stage


def _poly_section(method: str) -> dict[str, Any]:
    """A fitted section: every electrode pressed 10..400 counts with force 0.01 N per count,
    except E18 (never) and E19 (too rarely), which stay uncalibrated."""
    rng = np.random.default_rng(8)
    counts = [90] * 17 + [0, 12]
    contact = np.concatenate([ELECTRODE_SURFACE_MM[i] + rng.normal(0, 0.2, (n, 3))
                              for i, n in enumerate(counts)])
    own = np.repeat(np.arange(19), counts)
    e = rng.normal(0, 2, (own.size, 19))
    x = -rng.uniform(10, 400, own.size)
    e[np.arange(own.size), own] = x
    force = 0.01 * -x + 2e-6 * x**2
    s = ProbeSamples(sensor_id="ff", t_ns=np.arange(own.size), electrodes=e,
                     pdc=np.zeros(own.size), contact_mm=contact, normal_force_n=force,
                     press_id=np.arange(own.size) // 20, radius_mm=7.0)
    return electrode_section(fit_electrodes(s, method=method))


def _min_section() -> dict[str, Any]:
    e = -np.abs(np.random.default_rng(9).normal(0, 150, (500, 19)))
    e[:, 4] = 3.0  # never negative: uncalibrated
    return electrode_section(electrode_minima(e))


SECTIONS = {"absolute": lambda: _poly_section("absolute"),
            "partial": lambda: _poly_section("partial"), "minimum": _min_section}


@pytest.mark.parametrize("method", sorted(SECTIONS))
def test_electrode_calibration_stage_per_sample(
    recording: tuple[dict[str, SensorStream], dict[str, Any]], method: str
) -> None:
    streams, truth = recording
    s = streams["ff"]
    alpha = np.asarray(truth["sensors"]["ff"]["alpha"])
    sections = {"temperature": {"alpha": alpha.tolist()}, "electrodes": SECTIONS[method]()}
    plain: list[CalibrationStep] = steps_from_sections(sections)
    fast = sample_steps_from_sections(sections)
    assert len(fast) == 1 and isinstance(fast[0], SampleStep)
    r = replay(s, alpha=alpha, calibration_steps=plain)
    # the presses reach past the fitted domain (clamped) and bulge elsewhere (e >= 0)
    pressed = r.normalized_electrodes < 0
    assert (r.normalized_electrodes < -400).any() and (r.normalized_electrodes > 0).any()
    assert np.any(r.calibrated_electrodes[pressed] != r.normalized_electrodes[pressed])
    # the fast steps are the same steps to replay ...
    r_fast = replay(s, alpha=alpha, calibration_steps=fast)
    np.testing.assert_array_equal(r_fast.calibrated_electrodes, r.calibrated_electrodes)
    # ... and the same values per sample, bitwise
    _assert_same(_run(StreamingPipeline(alpha=alpha, calibration_steps=fast), s), r)
    # the generic path (any step, called on 1 x k arrays; ~5 ms per sample for a polynomial
    # section) too, on 2.5 s around the onset of the first press (6.02 s)
    a, b = 520, 770
    short = stream_from_arrays(s.electrodes[a:b], s.pdc[a:b], s.tdc[a:b], t_ns=s.t_ns[a:b])
    r_short = replay(short, alpha=alpha, calibration_steps=plain)
    assert r_short.contact.any()
    _assert_same(_run(StreamingPipeline(alpha=alpha, calibration_steps=plain), short), r_short)


def test_sample_step_refuses_a_bad_section_and_other_sensor_sizes() -> None:
    sec = _min_section()
    with pytest.raises(CalibrationFileError, match="electrodes.method"):
        ElectrodeSampleStep({**sec, "method": "cubic"})
    assert sample_steps_from_sections({"temperature": {"alpha": [0.0] * 19}}) == []
    assert sample_steps_from_sections(None) == []
    step = ElectrodeSampleStep(sec)
    with pytest.raises(CalibrationFileError, match="19 electrodes"):
        step.sample(np.zeros(24), 0.0)


# ---------------------------------------------------------------------- real recordings


@needs_penn
@pytest.mark.parametrize("name", sorted(PENN_FILES))
def test_stream_equals_replay_on_real_recordings(name: str) -> None:
    rec = read_recording([Path(PENN) / name])
    for sid, s in rec.sensors.items():
        r = replay(s)
        assert r.contact.any() and r.offset_reset_indices.size > 5, (name, sid)
        _assert_same(_run(StreamingPipeline(alpha=None), s), r)
