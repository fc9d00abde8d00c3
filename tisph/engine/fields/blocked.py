"""Fixed-order parallel reductions and compactions over the particle index.

A loop over all N particles that sums, or that hands out consecutive slots (a compaction:
the spare particles, the particles that cross an inlet), has to run in the same order on
every run for runs and resumed runs to be bit-reproducible. Written as a serial loop it
runs on one thread: on a GPU one thread of thousands, every step. Here the index range is
cut into blocks of ``block`` consecutive particles:

1. the blocks run in parallel, each in index order, writing its partial count or sum;
2. one short serial loop over the blocks (N / block entries) takes their exclusive prefix
   sum (or their total);
3. for a compaction, the blocks run in parallel again, each writing its particles from its
   own start slot, in index order.

Counts and slots are exactly the serial loop's: particle i gets the same slot whatever the
thread count or arch. A floating-point sum is grouped by blocks (the same grouping on every
run), so it is reproducible, though not the serial loop's to the last bit. The blocked
prefix sum of ``fields/cell_grid.py`` is the same scheme over cells.

Use from a kernel: a loop ``for b in range(scan.blocks)`` over ``scan.lo(b)`` ..
``scan.hi(b)`` that writes ``scan.count[b]`` (or ``scan.partial[b]``), then
``scan.exclusive_scan()`` (or ``scan.total_partial()``), each at the kernel's top level.
"""

import taichi as ti


@ti.data_oriented
class BlockedScan:
    """Per-block counts, partial sums and start slots over the index range [0, n)."""

    def __init__(self, n: int, block: int = 1024):
        if n < 1 or block < 1:
            raise ValueError("a blocked scan needs n >= 1 and block >= 1")
        self.n = int(n)
        self.block = int(block)
        self.blocks = (self.n + self.block - 1) // self.block
        self.count = ti.field(ti.i32, shape=self.blocks)
        self.start = ti.field(ti.i32, shape=self.blocks)
        self.partial = ti.field(ti.f64, shape=self.blocks)
        self.total = ti.field(ti.i32, shape=())
        self.sum = ti.field(ti.f64, shape=())

    @ti.func
    def lo(self, b):
        return b * self.block

    @ti.func
    def hi(self, b):
        return ti.min((b + 1) * self.block, self.n)

    @ti.func
    def exclusive_scan(self):
        """``start[b]`` = the counts of the blocks before b; ``total`` = all of them."""
        ti.loop_config(serialize=True)
        for b in range(self.blocks):  # N / block entries: short
            if b == 0:
                self.start[b] = 0
            else:
                self.start[b] = self.start[b - 1] + self.count[b - 1]
        self.total[None] = self.start[self.blocks - 1] + self.count[self.blocks - 1]

    @ti.func
    def total_partial(self):
        """``sum`` = the blocks' partial sums, added in block order."""
        self.sum[None] = 0.0
        ti.loop_config(serialize=True)
        for b in range(self.blocks):
            self.sum[None] += self.partial[b]
