"""The recovery-time search's shortcuts give exactly the answers of the full gap computation,
on the alerting conformance encounters, for many cylinder radii and recovery times."""

import numpy as np
import pytest
from numba import njit
from test_daa_conformance import cases_of, params

from aamverify.daa import bands as bx
from aamverify.daa.alerting import conflict_intervals
from aamverify.daa.kernels import P_LOOKAHEAD, P_STEP, P_TURN_RATE, alert_levels_raw

RADII = np.array([1852.0, 1666.8, 1500.12, 900.0, 152.4])
TIMES = np.concatenate([np.arange(0.0, 182.0, 1.25), [27.69, 55.0, 75.0, 180.5, 181.0]])


@njit
def _mismatches(own: np.ndarray, traffic: np.ndarray, levels: np.ndarray, p: np.ndarray,
                radii: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Counts of (checks, _any_free_gap != _region_gaps, _free_at_pivot != _any_free_gap)."""
    out = np.zeros(3, dtype=np.int64)
    maxk = bx._maxk(p)
    tstep = p[P_STEP] / p[P_TURN_RATE]
    look = p[P_LOOKAHEAD]
    lat, tsk = bx._lattice(own, p, maxk)
    rel = bx._relative(lat, traffic)
    we, wx = bx._wcv_lines(rel, p[bx.P_DTHR], p[bx.P_TTHR])
    iv = conflict_intervals(own, traffic, p)
    work = np.empty(2 * maxk + 1, dtype=np.bool_)
    gaps = np.empty(2 * maxk, dtype=np.bool_)
    ce = np.empty_like(we)
    cx = np.empty_like(wx)
    for level in (2, 3):
        alert = p[bx.P_ALERT2] if level == 2 else p[bx.P_ALERT3]
        early = p[bx.P_EARLY2] if level == 2 else p[bx.P_EARLY3]
        members, horizons, count = bx._members(levels, iv, we, wx, tsk, level, alert, early, p)
        for h in radii:
            bx._cylinder_lines(rel, h, ce, cx)
            lo, hi = bx._pivot_windows(members, horizons, count, we, wx, ce, cx, tsk, maxk, look)
            cyl_gaps = np.empty((count, 2 * maxk), dtype=np.bool_)
            cyl_done = np.zeros(count, dtype=np.bool_)
            examined = np.full((count, 2), -1, dtype=np.int64)
            for b in times:
                full = bx._region_gaps(gaps, members, horizons, count, we, wx, ce, cx, True, tsk,
                                       maxk, tstep, b, look, work)
                fast = bx._any_free_gap(members, horizons, count, we, wx, ce, cx, True, tsk,
                                        maxk, tstep, b, look)
                pivot = bx._free_at_pivot(b, members, horizons, count, we, wx, ce, cx, tsk,
                                          maxk, tstep, look, lo, hi, cyl_gaps, cyl_done,
                                          examined, work)
                out[0] += 1
                out[1] += full != fast
                out[2] += fast != pivot
            for use_rec in (False, True):
                full = bx._region_gaps(gaps, members, horizons, count, ce, cx, ce, cx, use_rec,
                                       tsk, maxk, tstep, 0.0, look, work)
                fast = bx._any_free_gap(members, horizons, count, ce, cx, ce, cx, use_rec, tsk,
                                        maxk, tstep, 0.0, look)
                out[0] += 1
                out[1] += full != fast
    return out


@pytest.mark.slow  # about 3.5 minutes on the shared 2-core machine (CI runs it)
@pytest.mark.parametrize("dthr", [0.66, 1.0])
def test_search_shortcuts_agree_with_the_full_gaps(dthr):
    p = params(dthr)
    total = np.zeros(3, dtype=np.int64)
    for case in cases_of(dthr)[::10]:
        own, traffic = case.arrays()
        levels = alert_levels_raw(own, traffic, p)
        if len(levels) == 0 or levels.max() < 2:
            continue
        total += _mismatches(own, traffic, levels, p, RADII, TIMES)
    assert total[0] > 20_000
    assert total[1] == 0 and total[2] == 0
