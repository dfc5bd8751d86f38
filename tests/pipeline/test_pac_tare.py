"""3.2.3 shifts every value but tdc and tac to 0: pac is tared with the same offset sample."""

from __future__ import annotations

import dataclasses

import numpy as np
from builders import stream_from_arrays

from biotac_calib.pipeline.replay import replay, tare_pac


def _with_pac(n: int, pac_rows: list[list[int]]) -> object:
    s = stream_from_arrays(np.full((n, 19), 3000.0), np.full(n, 2000.0), np.full(n, 1500.0))
    values = np.concatenate([np.asarray(r, np.int16) for r in pac_rows])
    offsets = np.concatenate([[0], np.cumsum([len(r) for r in pac_rows])]).astype(np.int64)
    return dataclasses.replace(s, pac0=np.array([r[0] for r in pac_rows], np.int16),
                               pac1=np.array([r[1] for r in pac_rows], np.int16),
                               pac_values=values, pac_offsets=offsets)


def test_tare_pac_by_hand() -> None:
    s = _with_pac(3, [[10, 14], [20, 22, 30], [40, 44]])
    # offsets in force: sample 0 for rows 0 and 1, sample 1 for row 2
    pac0, pac1, values = tare_pac(s, np.array([0, 0, 1]))  # type: ignore[arg-type]
    np.testing.assert_array_equal(pac0, [0, 10, 20])          # 10-10, 20-10, 40-20
    np.testing.assert_array_equal(pac1, [0, 8, 22])           # 14-14, 22-14, 44-22
    # row means: 12, 24, 42 -> rows 0, 1 minus 12, row 2 minus 24
    np.testing.assert_array_equal(values, [-2, 2, 8, 10, 18, 16, 20])


def test_replay_tares_pac_at_rest() -> None:
    n = 400
    rows = [[2000 + (i % 3), 2001, 1999] for i in range(n)]
    r = replay(_with_pac(n, rows))  # type: ignore[arg-type]
    idle = ~r.contact
    assert idle.all()
    assert np.abs(r.normalized_pac0).max() <= 2 and np.abs(r.normalized_pac_values).max() <= 2
    assert r.normalized_pac_values.shape == (3 * n,)
