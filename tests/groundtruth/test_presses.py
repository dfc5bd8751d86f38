"""Press segmentation: hysteresis, minimum duration, unknown force."""

from __future__ import annotations

import numpy as np

from biotac_calib.groundtruth.presses import segment_presses


def test_press_segmentation_hysteresis_and_min_duration() -> None:
    t = np.arange(100) * 10_000_000
    f = np.zeros(100)
    f[10:40] = 1.0
    f[20:23] = 0.2   # dips below on (0.3) but not below off (0.15): same press
    f[50:53] = 1.0   # 20 ms blip: shorter than 0.1 s, dropped
    f[60:80] = 0.5
    f[70] = 0.1      # below off: splits the press
    press = segment_presses(t, f, on_n=0.3, min_duration_s=0.05)
    assert set(press[10:40]) == {0} and press[9] == -1 and press[40] == -1
    assert set(press[50:53]) == {-1}
    assert set(press[60:70]) == {1} and press[70] == -1 and set(press[71:80]) == {2}
    # Unknown force: 0.3 s keeps the press, 0.6 s ends it.
    g = np.ones(200)
    g[50:80] = np.nan
    g[120:180] = np.nan
    p2 = segment_presses(np.arange(200) * 10_000_000, g, on_n=0.3)
    assert set(p2[:120]) == {0} and set(p2[120:180]) == {-1} and set(p2[180:]) == {1}


def test_unknown_runs_of_dropped_samples_keep_the_press_whatever_their_length() -> None:
    # the same 0.6 s of unknown force that ends a press above, but every sample of it bridged
    # (the F/T published, its values were dropped): one press, segmented around the run
    g = np.ones(200)
    g[120:180] = np.nan
    t = np.arange(200) * 10_000_000
    bridge = np.zeros(200, dtype=bool)
    bridge[120:180] = True
    assert set(segment_presses(t, g, on_n=0.3, bridge=bridge)) == {0}
    # a run only partly bridged is a real gap: it still ends the press
    bridge[120] = False
    press = segment_presses(t, g, on_n=0.3, bridge=bridge)
    assert set(press[:120]) == {0} and set(press[180:]) == {1}
    # an idle stretch stays idle across a bridged run, and a press may start right after it
    idle = np.zeros(200)
    idle[100:150] = np.nan
    idle[150:] = 1.0
    bridge = np.isnan(idle)
    press = segment_presses(t, idle, on_n=0.3, bridge=bridge)
    assert set(press[:150]) == {-1} and set(press[150:]) == {0}
