"""The blocked scan (``engine/fields/blocked.py``) against brute force."""

import math

import numpy as np
import taichi as ti

from tisph.engine.fields.blocked import BlockedScan


def _compact(flags: np.ndarray, block: int) -> tuple[np.ndarray, int, float]:
    n = len(flags)
    flag = ti.field(ti.i32, shape=n)
    value = ti.field(ti.f64, shape=n)
    out = ti.field(ti.i32, shape=n)
    scan = BlockedScan(n, block)
    flag.from_numpy(flags.astype(np.int32))
    value.from_numpy(np.linspace(0.1, 7.3, n) ** 2)

    @ti.kernel
    def run():
        for b in range(scan.blocks):
            c = 0
            t = ti.cast(0.0, ti.f64)
            for i in range(scan.lo(b), scan.hi(b)):
                if flag[i]:
                    c += 1
                    t += value[i]
            scan.count[b] = c
            scan.partial[b] = t
        scan.exclusive_scan()
        scan.total_partial()
        for b in range(scan.blocks):
            slot = scan.start[b]
            for i in range(scan.lo(b), scan.hi(b)):
                if flag[i]:
                    out[slot] = i
                    slot += 1

    run()
    total = int(scan.total[None])
    return out.to_numpy()[:total], total, float(scan.sum[None])


def test_compaction_is_the_serial_order_and_the_sum_exact_to_rounding():
    """A compaction must hand out slots exactly as a serial loop in index order does (the
    list of flagged indices, ``np.flatnonzero``), for a block size that does not divide n
    and for a single block; the flagged values' sum must equal the exactly rounded sum
    (``math.fsum``) to within the rounding of n additions, n·2⁻⁵³ relative (Higham, *Accuracy
    and Stability of Numerical Algorithms*, eq. 4.4: |error| ≤ (n−1) u Σ|x|)."""
    rng = np.random.default_rng(3)
    flags = rng.random(5003) < 0.3
    values = np.linspace(0.1, 7.3, len(flags)) ** 2
    exact = math.fsum(values[flags])
    for block in (1024, 97, 10000):
        idx, total, s = _compact(flags, block)
        assert total == int(flags.sum())
        assert np.array_equal(idx, np.flatnonzero(flags))
        assert abs(s - exact) <= len(flags) * 2.0 ** -53 * exact


def test_empty_selection():
    """No flagged item: total 0 and a zero sum (the prefix of all-zero counts)."""
    idx, total, s = _compact(np.zeros(300, bool), 64)
    assert total == 0 and len(idx) == 0 and s == 0.0
