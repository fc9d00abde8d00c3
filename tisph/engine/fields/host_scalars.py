"""The scalars the host needs from the device each step, read in one transfer.

Every read of a Taichi field from Python, however small, waits for the device to finish
the work queued before it. A step that reads its time-step maxima, the list's largest
displacement and the open boundaries' counters one by one stalls a GPU that many times a
step. Each of these values stays where the kernel that computes it writes it; the effects
and the integrator name them here (``watch``), and ``fetch`` copies all of them into one
host array with a single launch, at the end of the step. The host then reads the array.

Measured on a 2-core AMD EPYC: an element read costs about 7 µs, this gather of 16
values about 40 µs, a ``to_numpy()`` of a 16-element field 100 µs; the default BFS made 8.3
element reads a step before (``benchmarks/host_syncs.py``).
"""


import numpy as np
import taichi as ti


@ti.data_oriented
class HostScalars:
    """Named device scalars (an element of a field each), gathered by one launch."""

    def __init__(self) -> None:
        self._fields: list = []
        self._index: list[int] = []
        self._zero_d: list[bool] = []
        self.slots: dict[str, int] = {}
        self.values = np.zeros(0)
        self._sealed = False
        #: gathers so far (each one device-to-host transfer)
        self.fetches = 0

    def watch(self, name: str, field, index: int | None = None) -> None:
        """Read ``field[index]`` (``field[None]`` for a 0-d field) at every fetch."""
        if self._sealed:
            raise RuntimeError(f"host scalar {name!r} named after the first fetch")
        if name in self.slots:
            raise ValueError(f"host scalar {name!r} named twice")
        self.slots[name] = len(self._fields)
        self._fields.append(field)
        self._zero_d.append(index is None)
        self._index.append(0 if index is None else int(index))

    @ti.kernel
    def _gather(self, out: ti.types.ndarray(dtype=ti.f64, ndim=1)):
        for k in ti.static(range(len(self._fields))):
            if ti.static(self._zero_d[k]):
                out[k] = ti.cast(self._fields[k][None], ti.f64)
            else:
                out[k] = ti.cast(self._fields[k][self._index[k]], ti.f64)

    def fetch(self) -> "HostScalars":
        """Copy every named scalar to the host (one launch, one synchronisation)."""
        if not self._sealed:
            self._sealed = True
            self.values = np.zeros(max(1, len(self._fields)))
        if self._fields:
            self._gather(self.values)
        self.fetches += 1
        return self

    def __getitem__(self, name: str) -> float:
        """The value of ``name`` at the last fetch."""
        return float(self.values[self.slots[name]])
