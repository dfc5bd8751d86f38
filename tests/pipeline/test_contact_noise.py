"""contact()'s thresholds from a sensor's own idle noise (issue 22), against hand-computed values:
the idle samples and their guard, the trimmed noise, the rule, and the streaming detector."""

from __future__ import annotations

import numpy as np
import pytest

from biotac_calib.core.errors import OptionError
from biotac_calib.pipeline.contact_detector import (
    DEFAULT_CONTACT,
    ON_SIGMAS,
    ContactConfig,
    ContactDetector,
    contact_config_for_noise,
    contact_intervals,
    contact_states,
    idle_noise_counts,
    idle_samples,
)


def test_idle_samples_leave_out_the_guard_before_each_state_onset() -> None:
    state = np.array([0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0], dtype=bool)
    idle = idle_samples(state, guard_samples=2)
    # onsets at 4 and 9: samples 2, 3 and 7, 8 are left out, as are the contact samples
    assert idle.tolist() == [True, True, False, False, False, False, True, False, False,
                             False, True]
    assert idle_samples(state, guard_samples=0).tolist() == (~state).tolist()
    # a guard longer than the stream's head stops at sample 0
    assert idle_samples(state, guard_samples=10)[:4].tolist() == [False] * 4


def test_idle_noise_is_the_standard_deviation_with_a_touch_trimmed() -> None:
    x = np.tile([0.5, -0.5], 100)  # median 0, standard deviation 0.5 exactly
    idle = np.ones(x.size, dtype=bool)
    assert idle_noise_counts(x, idle) == pytest.approx(0.5, abs=1e-12)
    # one touch among the idle samples: sigma first sqrt((200 * 0.25 + 50^2) / 201) = 3.56,
    # 50 is beyond 5 of them and left out, leaving 0.5 again
    touched = np.r_[x, 50.0]
    assert idle_noise_counts(touched, np.ones(touched.size, bool)) == pytest.approx(0.5,
                                                                                  abs=1e-12)
    # the samples that are not idle do not count; NaN is no sample
    assert idle_noise_counts(np.r_[x, 9.0, np.nan], np.r_[idle, False, True]) == pytest.approx(
        0.5, abs=1e-12)
    # fewer than 100 idle samples: no figure
    assert idle_noise_counts(x[:99], idle[:99]) is None


def test_the_rule_is_five_sigmas_never_below_the_defaults() -> None:
    assert ON_SIGMAS == 5.0
    assert contact_config_for_noise(None) == DEFAULT_CONTACT
    assert contact_config_for_noise(0.3) == DEFAULT_CONTACT  # quieter: the defaults
    assert contact_config_for_noise(0.45) == DEFAULT_CONTACT  # 2.25 exactly
    cfg = contact_config_for_noise(0.8)
    assert (cfg.on_counts, cfg.off_counts) == (4.0, pytest.approx(2.667))  # 2/3 of on
    assert cfg.min_contact_samples == DEFAULT_CONTACT.min_contact_samples
    base = ContactConfig(on_counts=3.0, off_counts=1.0, min_contact_samples=2)
    own = contact_config_for_noise(1.0, base)
    assert (own.on_counts, own.off_counts, own.min_contact_samples) == (5.0, pytest.approx(
        1.667), 2)
    for bad in (-0.1, float("nan"), float("inf"), True):
        with pytest.raises(OptionError) as err:
            contact_config_for_noise(bad)
        assert err.value.parameter == "noise_counts"


def test_a_noisier_sensor_blips_with_the_defaults_and_not_with_its_own_thresholds() -> None:
    # 10 minutes of idle tared pdc: white noise of 0.9 counts through the EMA (a = 0.5), the
    # noise of a sensor twice as noisy as the built-in one
    rng = np.random.default_rng(7)
    raw = 1.56 * rng.standard_normal(60_000)
    x = np.empty_like(raw)
    y = 0.0
    for k, v in enumerate(raw):
        y = 0.5 * v + 0.5 * y
        x[k] = y
    sigma = idle_noise_counts(x, np.ones(x.size, bool))
    assert sigma == pytest.approx(0.9, rel=0.03)
    t = np.arange(x.size, dtype=np.int64) * 10_000_000
    assert len(contact_intervals(contact_states(x), t)) > 10  # the complaint: blips
    own = contact_config_for_noise(sigma)
    assert own.on_counts > 4.3
    assert contact_intervals(contact_states(x, own), t) == []
    # and a press still begins as soon as it crosses the raised threshold
    press = np.r_[x[:200], np.linspace(0, 20, 40), np.full(100, 20.0), np.zeros(100)]
    states = contact_states(press, own)
    first = int(np.argmax(press >= own.on_counts))
    assert int(np.argmax(states)) == first and states[first:240].all()


def test_the_streaming_detector_takes_the_config_and_keeps_its_defaults() -> None:
    assert ContactDetector().config == DEFAULT_CONTACT
    det = ContactDetector.for_noise(0.8)
    assert det.config.on_counts == 4.0
    x = np.r_[np.zeros(5), 3.0, 4.0, 4.0, 2.0, 2.0, 2.0, 2.0, 2.0, 1.0, 0.5]
    cfg = det.config
    assert [det.step(float(v)) for v in x] == contact_states(x, cfg).tolist()
    # reconfigured mid-stream: the state and the counts are kept, the thresholds change
    det = ContactDetector()
    assert det.step(2.5) is True
    det.configure(contact_config_for_noise(0.8))
    assert det.contact and det.config.on_counts == 4.0
    for _ in range(5):
        det.step(2.0)  # below the new off (2.667) for 5 samples: released at the minimum age
    assert det.contact is False
    assert det.step(3.0) is False  # 3 counts no longer begin a contact
