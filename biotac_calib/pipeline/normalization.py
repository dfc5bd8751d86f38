"""Stage 3 of the pipeline: continuous normalization (thesis 3.2.3, state diagram fig. 3.11).

Exact semantics (the runtime's, sample by sample; ``normalize_reference`` is that loop):

* The input is the filtered, temperature-compensated stream (electrodes n x k, pdc n).
* The offset is taken from the first sample (situation 1). Every output sample is the input
  minus the offset in force at that sample: ``tared = x - offset``.
* Checkpoints: the SKIP-th, 2*SKIP-th, ... sample of the stream (0-based indices SKIP-1,
  2*SKIP-1, ...), counted from the first sample and independent of resets. At a checkpoint
  the tared pdc is pushed into the history, a FIFO of at most HISTORY values.
* The check at a push: ``ok = mean(history) < PDC_TH and range(tared electrodes) < ELEC_TH``,
  where the range is max - min over the electrodes of the current sample and a negative mean
  counts as below the threshold (situation 6: a release after a falsely assumed idle state).
* If the history is full (HISTORY values) and ``ok``: offset reset. The offset is re-taken
  from the current (filtered, temperature-compensated) sample and the history is cleared.
  The new offset applies from this sample on, so the output at a reset sample is exactly 0.
  A new history must be collected before the next automatic reset (HISTORY * SKIP samples).
* Manual resets (the runtime's reset service, situation 5) apply at the first sample at or
  after each given time, after that sample's checkpoint work: offset re-taken, history cleared.
* Automatic reset of a stuck offset (``auto_reset_pushes`` = K > 0; the thesis' situation 5,
  which it leaves to a manual reset): at every push with a full history, a count goes up by one
  when the pdc part of the check passes while the electrode part fails, and back to 0 when the
  pdc part fails; every reset sets it to 0. When it reaches K, the offset is reset at that push
  exactly like a manual reset (after the checkpoint work). A manual reset at the same sample
  counts as the manual one. K = 0 is the runtime's machine.
* State (``contact``, True = contact / not idle): the stream starts idle; a push whose check
  fails (with a full or a partial history) switches to contact; an offset reset (automatic,
  stuck-offset or manual) switches to idle. Between pushes the state holds. So a contact is
  flagged at most SKIP samples after it breaks the idle condition, and it ends with the reset
  that follows the release (at least HISTORY pushes of idle-looking data).

The fast implementation (``normalize``) evaluates the machine only at the checkpoints: rolling
history means and the electrode ranges are computed with numpy; the sequential part is a
tight loop over offset resets. During a steady idle phase every reset is followed by another
exactly HISTORY checkpoints later if a precomputed, vectorized condition holds, so each reset
costs O(1); after a contact or manual reset the next reset is searched in growing windows.
Before it, the stuck-offset reset is found the same way: until the thesis' next reset the
electrode part fails wherever the pdc part passes, so the count is the run length of the pdc
part, and the first run of K bounds the thesis' search (a reset both would make at one push is
the thesis' own).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

from biotac_calib.options.pipeline_config import DEFAULT_CONFIG, PipelineConfig

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class NormalizationResult:
    """Output of the normalization stage.

    Attributes:
        electrodes: Tared electrodes, n x k.
        pdc: Tared pdc, n.
        contact: State per sample, True = contact (not idle).
        reset_indices: Samples where the offset was re-taken after the initial one
            (automatic and manual), int64, increasing.
        manual_reset_indices: The samples of ``reset_indices`` caused by a manual reset.
        auto_reset_indices: The samples of ``reset_indices`` caused by the automatic reset of a
            stuck offset (``PipelineConfig.auto_reset_pushes``; never a manual one).
        offset_index: Per sample, the sample whose values are the offset in force, int64.
    """

    electrodes: FloatArray
    pdc: FloatArray
    contact: BoolArray
    reset_indices: IntArray
    manual_reset_indices: IntArray
    auto_reset_indices: IntArray
    offset_index: IntArray


def checkpoints(n: int, skip: int) -> IntArray:
    """Sample indices at which a tared pdc value joins the history."""
    return np.arange(skip - 1, n, skip, dtype=np.int64)


def manual_reset_samples(t_ns: npt.ArrayLike | None, times_ns: tuple[int, ...], n: int) -> IntArray:
    """First sample at or after each manual reset time (those after the end are dropped)."""
    if not times_ns:
        return np.zeros(0, np.int64)
    if t_ns is None:
        raise ValueError("manual resets need the sample times t_ns")
    idx = np.searchsorted(np.asarray(t_ns), np.asarray(times_ns, dtype=np.int64), side="left")
    return np.unique(idx[idx < n]).astype(np.int64)


def _window_means(pc: FloatArray, m: int) -> FloatArray:
    """Mean of the last m checkpoint values at each checkpoint (NaN where fewer exist)."""
    out = np.full(pc.shape[0], np.nan)
    if pc.shape[0] >= m:
        out[m - 1 :] = sliding_window_view(pc, m).sum(axis=-1) / m
    return out


def _window_sums_at(pc: FloatArray, m: int, at: IntArray) -> FloatArray:
    """Sum of the m checkpoint values ending at each index of ``at`` (all >= m - 1)."""
    total = pc[at - (m - 1)].copy()
    for d in range(m - 2, -1, -1):
        total += pc[at - d]
    return total


def _ranges(d: FloatArray) -> FloatArray:
    return np.asarray(d.max(axis=1) - d.min(axis=1))


def _find_resets(
    p: FloatArray,
    e: FloatArray,
    cp: IntArray,
    pc: FloatArray,
    ec: FloatArray,
    rm: FloatArray,
    manual: IntArray,
    config: PipelineConfig,
) -> tuple[list[int], list[int], list[bool], list[bool]]:
    """The sequential part: offset reset samples, first push after each, manual and auto flags.

    ``pc``/``ec`` are pdc and electrodes at the checkpoints, ``rm`` the full-history means.
    """
    n, ncp, h = p.shape[0], cp.shape[0], config.history
    thr_p, thr_e = config.pdc_threshold, config.electrode_threshold
    # chain[j]: after an automatic reset at checkpoint j, the next check (j + h) passes.
    if ncp > h:
        chain = ((rm[h:] - pc[:-h]) < thr_p) & (_ranges(ec[h:] - ec[:-h]) < thr_e)
        chain_list: list[bool] = chain.tolist()
    else:
        chain_list = []
    cp_list: list[int] = cp.tolist()
    manual_list: list[int] = manual.tolist()

    rm_list: list[float] = rm.tolist()

    def search(a: int, b: int, o: int) -> int:
        """First checkpoint in [a, b) whose full-history check passes with offset sample o."""
        p_o, e_o = float(p[o]), e[o]
        # Short scan in Python first: after a contact the reset is usually a few pushes away.
        for j in range(a, min(b, a + 32)):
            if rm_list[j] - p_o < thr_p:
                d = ec[j] - e_o
                if d.max() - d.min() < thr_e:
                    return j
        a = min(b, a + 32)
        w = 256
        while a < b:
            hi = min(b, a + w)
            cand = np.flatnonzero((rm[a:hi] - p_o) < thr_p)
            if cand.size:
                ok = np.flatnonzero(_ranges(ec[a + cand] - e_o) < thr_e)
                if ok.size:
                    return a + int(cand[ok[0]])
            a, w = hi, w * 4
        return -1

    k_auto = config.auto_reset_pushes

    def stuck(a: int, b: int, o: int) -> int:
        """First checkpoint j in [a + k_auto - 1, b) whose pdc part passes at all of
        j - k_auto + 1 .. j with offset sample o (the automatic reset's count reaching
        ``k_auto``; the electrode part fails there when no thesis reset comes first)."""
        p_o, run = float(p[o]), 0
        # Short scan in Python first, as in search: mostly a thesis reset comes within a few
        # pushes and bounds the search, so the run rarely needs more.
        for j in range(a, min(b, a + 32)):
            run = run + 1 if rm_list[j] - p_o < thr_p else 0
            if run >= k_auto:
                return j
        lo, w = min(b, a + 32), 256
        while lo < b:
            hi = min(b, lo + w)
            first = max(a, lo - (k_auto - 1))  # a run may have begun in the last window
            passed = (rm[first:hi] - p_o) < thr_p
            if passed.size >= k_auto:
                sums = np.concatenate([[0], np.cumsum(passed, dtype=np.int64)])
                # runs[i]: passes among first + i .. first + i + k_auto - 1
                runs = np.flatnonzero(sums[k_auto:] - sums[:-k_auto] == k_auto)
                if runs.size:
                    return first + k_auto - 1 + int(runs[0])
            lo, w = hi, w * 4
        return -1

    resets: list[int] = []
    starts: list[int] = []
    is_manual: list[bool] = []
    is_auto: list[bool] = []
    o, js, last_auto, mi = 0, 0, -1, 0
    while True:
        m = manual_list[mi] if mi < len(manual_list) else n
        jlim = int(np.searchsorted(cp, m, side="right")) if m < n else ncp
        a = js + h - 1
        found, auto = -1, False
        if a < jlim:
            if last_auto >= 0 and chain_list[last_auto]:
                found = a
            else:
                # the stuck-offset reset bounds the thesis' search: one that comes first
                # (or at the same push: then both checks pass) wins
                j_stuck = stuck(a, jlim, o) if k_auto else -1
                found = search(a, jlim if j_stuck < 0 else j_stuck + 1, o)
                if found < 0 and j_stuck >= 0:
                    found, auto = j_stuck, True
        if found >= 0:
            r = cp_list[found]
            coincide = r == m
            mi += coincide
            o, js, last_auto = r, found + 1, found
            resets.append(r)
            starts.append(js)
            is_manual.append(coincide)
            is_auto.append(auto and not coincide)
        elif m < n:
            mi += 1
            o, last_auto = m, -1
            js = int(np.searchsorted(cp, m, side="right"))
            resets.append(m)
            starts.append(js)
            is_manual.append(True)
            is_auto.append(False)
        else:
            break
    return resets, starts, is_manual, is_auto


def _contact_state(
    n: int,
    p: FloatArray,
    e: FloatArray,
    cp: IntArray,
    pc: FloatArray,
    ec: FloatArray,
    rm: FloatArray,
    seg_offset: IntArray,
    seg_start: IntArray,
    resets: IntArray,
    config: PipelineConfig,
) -> BoolArray:
    """Per-sample state from the check at every push and the resets (vectorized)."""
    ncp, h = cp.shape[0], config.history
    fails = np.zeros(0, np.int64)
    if ncp:
        j = np.arange(ncp)
        seg = np.searchsorted(seg_start, j, side="right") - 1
        o = seg_offset[seg]
        e_off = e[seg_offset][seg]
        pushed = j - seg_start[seg] + 1
        mean = np.array(rm)
        for m in np.unique(pushed[pushed < h]).tolist():
            sel = np.flatnonzero(pushed == m)
            mean[sel] = _window_sums_at(pc, m, sel) / m
        ok = ((mean - p[o]) < config.pdc_threshold) & (
            _ranges(ec - e_off) < config.electrode_threshold
        )
        fails = cp[~ok]
    # Events in time order; at one sample a reset (after the checkpoint work) wins.
    pos = np.concatenate([[0], fails, resets]).astype(np.int64)
    val = np.concatenate([[False], np.ones(fails.size, bool), np.zeros(resets.size, bool)])
    kind = np.concatenate([[0], np.ones(fails.size, np.int8), np.full(resets.size, 2, np.int8)])
    order = np.lexsort((kind, pos))
    pos, val = pos[order], val[order]
    last = np.append(pos[1:] != pos[:-1], True)
    pos, val = pos[last], val[last]
    return np.repeat(val, np.diff(np.append(pos, n)))


def normalize(
    electrodes: npt.ArrayLike,
    pdc: npt.ArrayLike,
    *,
    t_ns: npt.ArrayLike | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
) -> NormalizationResult:
    """Section 3.2.3: tare electrodes and pdc with a continuously re-taken offset.

    See the module docstring for the exact state machine.

    Args:
        electrodes: n x k filtered, temperature-compensated electrodes. A transposed view of a
            k x n C-ordered array is the fast layout.
        pdc: n filtered pdc values.
        t_ns: Sample times (needed for ``config.manual_resets_ns``).
        config: Thresholds, SKIP, HISTORY and manual resets.

    Returns:
        The tared stream, the state per sample and the offset resets.
    """
    e = np.asarray(electrodes, dtype=np.float64)
    p = np.asarray(pdc, dtype=np.float64)
    n = p.shape[0]
    if e.ndim != 2 or e.shape[0] != n:
        raise ValueError(f"electrodes must be n x k with n = {n}, got shape {e.shape}")
    if n == 0:
        z = np.zeros(0, np.int64)
        return NormalizationResult(e.copy(), p.copy(), np.zeros(0, bool), z, z.copy(), z.copy(),
                                   z.copy())
    cp = checkpoints(n, config.skip)
    manual = manual_reset_samples(t_ns, config.manual_resets_ns, n)
    pc = p[config.skip - 1 :: config.skip].copy()
    ec = np.ascontiguousarray(e[config.skip - 1 :: config.skip])
    rm = _window_means(pc, config.history)
    resets_l, starts_l, manual_l, auto_l = _find_resets(p, e, cp, pc, ec, rm, manual, config)
    resets = np.asarray(resets_l, dtype=np.int64)
    seg_offset = np.concatenate([[0], resets]).astype(np.int64)
    seg_start = np.concatenate([[0], np.asarray(starts_l, dtype=np.int64)]).astype(np.int64)
    contact = _contact_state(n, p, e, cp, pc, ec, rm, seg_offset, seg_start, resets, config)

    counts = np.diff(np.append(seg_offset, n)).astype(np.int64)
    offset_index = np.repeat(seg_offset, counts)
    # k x n, C order: fast when e is the transposed view of a channel-major array.
    out_e = np.repeat(e[seg_offset].T, counts, axis=1)
    np.subtract(e.T, out_e, out=out_e)
    out_p = p - np.repeat(p[seg_offset], counts)
    return NormalizationResult(
        electrodes=out_e.T,
        pdc=out_p,
        contact=contact,
        reset_indices=resets,
        manual_reset_indices=resets[np.asarray(manual_l, dtype=bool)] if resets.size else resets,
        auto_reset_indices=resets[np.asarray(auto_l, dtype=bool)] if resets.size else resets,
        offset_index=offset_index,
    )


def normalize_reference(
    electrodes: npt.ArrayLike,
    pdc: npt.ArrayLike,
    *,
    t_ns: npt.ArrayLike | None = None,
    config: PipelineConfig = DEFAULT_CONFIG,
) -> NormalizationResult:
    """The state machine of ``normalize`` as a plain per-sample loop (slow; for tests).

    Written the way a runtime node processes one message after the other.
    """
    e = np.asarray(electrodes, dtype=np.float64)
    p = np.asarray(pdc, dtype=np.float64)
    n = p.shape[0]
    manual = set(manual_reset_samples(t_ns, config.manual_resets_ns, n).tolist())
    out_e = np.empty_like(e)
    out_p = np.empty_like(p)
    contact = np.zeros(n, dtype=bool)
    offset_index = np.zeros(n, dtype=np.int64)
    resets: list[int] = []
    manual_resets: list[int] = []
    auto_resets: list[int] = []
    history: deque[float] = deque(maxlen=config.history)
    state_contact = False
    off = 0
    stuck = 0  # pushes in a row, full history, pdc part passing, electrode part failing
    for i in range(n):
        reset = auto = False
        if (i + 1) % config.skip == 0:
            tared_e = e[i] - e[off]
            history.append(float(p[i] - p[off]))
            pdc_ok = sum(history) / len(history) < config.pdc_threshold
            ok = pdc_ok and float(tared_e.max() - tared_e.min()) < config.electrode_threshold
            full = len(history) == config.history
            if not ok:
                state_contact = True
            elif full:
                reset = True
            if full and config.auto_reset_pushes:
                stuck = stuck + 1 if pdc_ok and not ok else 0
                if stuck >= config.auto_reset_pushes:
                    reset = auto = True
        if i in manual:
            reset = True
            auto = False  # a manual reset at the same sample is the manual one
            manual_resets.append(i)
        if reset:
            off = i
            history.clear()
            state_contact = False
            stuck = 0
            resets.append(i)
            if auto:
                auto_resets.append(i)
        out_e[i] = e[i] - e[off]
        out_p[i] = p[i] - p[off]
        contact[i] = state_contact
        offset_index[i] = off
    return NormalizationResult(
        electrodes=out_e,
        pdc=out_p,
        contact=contact,
        reset_indices=np.asarray(resets, dtype=np.int64),
        manual_reset_indices=np.asarray(manual_resets, dtype=np.int64),
        auto_reset_indices=np.asarray(auto_resets, dtype=np.int64),
        offset_index=offset_index,
    )
