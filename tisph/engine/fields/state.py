"""Particle state as plain structure-of-arrays Taichi fields, sized once per run.

Every per-particle quantity lives here, registered by name, so that reordering by cell,
checkpoints and snapshots see all of it. Effects add their own fields (eddy viscosity, wall
shear stress, ...) through :meth:`ParticleState.add`; a scene that does not enable an effect
never allocates its fields.
"""


from dataclasses import dataclass

import numpy as np
import taichi as ti

from tisph.base.backend import float_dtype
from tisph.engine.fields.kinds import FLUID, INLET, KIND_NAMES, OUTLET, SPARE, WALL

__all__ = ["FLUID", "INLET", "KIND_NAMES", "OUTLET", "SPARE", "WALL", "FieldSpec",
           "ParticleState"]


@dataclass
class FieldSpec:
    name: str
    shape: tuple  # () scalar, (dim,) vector, (dim, dim) matrix
    dtype: str  # "float" or "int"
    owner: str  # "core" or the effect that asked for it
    doc: str


@ti.data_oriented
class ParticleState:
    """SoA particle fields: position ``x``, velocity ``v``, density ``rho``, pressure ``p``,
    mass ``m``, kind ``kind``, the rates ``drho`` and ``acc``, and a stable id ``pid``."""

    def __init__(self, n: int, dim: int):
        if n <= 0:
            raise ValueError("particle count must be positive")
        if dim not in (2, 3):
            raise ValueError("dim must be 2 or 3")
        self.n = n
        self.dim = dim
        self.dtype = float_dtype()
        self.specs: dict[str, FieldSpec] = {}
        self.fields: dict[str, ti.Field] = {}
        self._pairs: list | None = None  # reorder scratch, one per field, made at first use
        self._pair_names: list[str] = []
        self.x = self.add("x", (dim,), "core", "position")
        self.v = self.add("v", (dim,), "core", "velocity")
        self.acc = self.add("acc", (dim,), "core", "acceleration dv/dt (last evaluation)")
        self.rho = self.add("rho", (), "core", "density")
        self.drho = self.add("drho", (), "core", "density rate drho/dt (last evaluation)")
        self.p = self.add("p", (), "core", "pressure")
        self.m = self.add("m", (), "core", "mass")
        self.kind = self.add("kind", (), "core", "particle kind (0 fluid, 1 wall, 2 inlet, "
                             "3 outlet, 4 spare)", dtype="int")
        self.pid = self.add("pid", (), "core", "stable particle id", dtype="int")
        # the mass every particle carries, when all carry the same (``set_uniform_mass``)
        self.uniform_mass: float | None = None
        self.mass_is_uniform = False
        self._loaders: dict = {}  # from_numpy's kernels, one per set of field names

    def set_uniform_mass(self) -> float | None:
        """Before any kernel compiles: when every particle that takes part (all but the
        spare ones) carries the same mass, make :meth:`mass` that constant, so that a pair
        term reads one field fewer per neighbour (0.945–0.965× the fused sweep at 160k,
        ``benchmarks/results/sweep_experiments.md`` §10). Returns the mass, or None."""
        m = self.m.to_numpy()
        live = m[self.kind.to_numpy() != SPARE]
        self.uniform_mass = (float(live[0]) if live.size and np.all(live == live[0])
                             else None)
        self.mass_is_uniform = self.uniform_mass is not None
        return self.uniform_mass

    @ti.func
    def mass(self, j):
        """m_j of a pair term: the field, or the run's uniform mass as a constant."""
        if ti.static(self.mass_is_uniform):
            return ti.cast(self.uniform_mass, self.dtype)
        else:
            return self.m[j]

    def _allocate(self, shape: tuple, dtype: str):
        """One value per particle: a scalar, vector or matrix field of the run's float type
        (or i32)."""
        dt = self.dtype if dtype == "float" else ti.i32
        if shape == ():
            return ti.field(dt, shape=self.n)
        if len(shape) == 1:
            return ti.Vector.field(shape[0], dt, shape=self.n)
        return ti.Matrix.field(shape[0], shape[1], dt, shape=self.n)

    def add(self, name: str, shape: tuple, owner: str, doc: str, dtype: str = "float"):
        """Allocate a per-particle field (once); a second request returns the same field."""
        if name in self.fields:
            return self.fields[name]
        f = self._allocate(tuple(shape), dtype)
        self.specs[name] = FieldSpec(name, tuple(shape), dtype, owner, doc)
        self.fields[name] = f
        setattr(self, name, f)
        return f

    def has(self, name: str) -> bool:
        return name in self.fields

    # ---- host transfer (outputs, checkpoints, tests; never on the per-step path) ----
    def to_numpy(self, names=None) -> dict[str, np.ndarray]:
        names = list(self.fields) if names is None else names
        return {k: self.fields[k].to_numpy() for k in names}

    def from_numpy(self, data: dict[str, np.ndarray]) -> None:
        """Load arrays into the fields of the same names. A name no field has is refused:
        the data would be dropped silently (a misspelt field, or one whose effect is off)."""
        unknown = sorted(set(data) - set(self.fields))
        if unknown:
            raise ValueError(f"no particle field named {', '.join(unknown)}: this model has "
                             f"{', '.join(sorted(self.fields))}")
        floats = [k for k in data if self.specs[k].dtype != "int"]
        ints = [k for k in data if self.specs[k].dtype == "int"]
        for k in data:
            want = (self.n, *self.specs[k].shape)
            if np.shape(data[k]) != want:
                raise ValueError(f"particle field {k!r} takes an array of shape {want}, "
                                 f"not {np.shape(data[k])}")
        fdt = np.float32 if self.dtype == ti.f32 else np.float64
        fa = self._packed(data, floats, fdt)
        ia = self._packed(data, ints, np.int32)
        key = (tuple(floats), tuple(ints))
        if key not in self._loaders:
            self._loaders[key] = self._make_loader(floats, ints)
        self._loaders[key](fa, ia)
        if self.uniform_mass is not None and "m" in data:
            self._check_uniform_mass()

    def _packed(self, data: dict, names: list[str], dtype) -> np.ndarray:
        """The arrays of ``names`` side by side as the columns of one (n, k) array (k ≥ 1)."""
        cols = [np.asarray(data[k], dtype=dtype).reshape(self.n, -1) for k in names]
        return np.ascontiguousarray(np.concatenate(cols, axis=1) if cols else
                                    np.zeros((self.n, 1), dtype=dtype))

    def _make_loader(self, floats: list[str], ints: list[str]):
        """One kernel that fills every named field from the packed columns. Taichi's own
        ``Field.from_numpy`` compiles and launches a kernel per field: 14 of them, 0.55 s of
        a warm BFS start (``benchmarks/results/startup.md``)."""

        def layout(names):
            out, col = [], 0
            for k in names:
                shape = self.specs[k].shape
                out.append((self.fields[k], col, shape))
                col += int(np.prod(shape)) if shape else 1
            return out

        fl, il = layout(floats), layout(ints)

        @ti.kernel
        def load(fa: ti.types.ndarray(), ia: ti.types.ndarray()):
            for i in range(fa.shape[0]):
                for f, col, shape in ti.static(fl):
                    if ti.static(len(shape) == 0):
                        f[i] = fa[i, col]
                    elif ti.static(len(shape) == 1):
                        for a in ti.static(range(shape[0])):
                            f[i][a] = fa[i, col + a]
                    else:
                        for a, b in ti.static(ti.ndrange(shape[0], shape[1])):
                            f[i][a, b] = fa[i, col + a * shape[1] + b]
                for f, col, shape in ti.static(il):
                    if ti.static(len(shape) == 0):
                        f[i] = ia[i, col]
                    else:
                        for a in ti.static(range(shape[0])):
                            f[i][a] = ia[i, col + a]

        return load

    def _check_uniform_mass(self) -> None:
        """Loaded masses must keep the uniform mass the kernels were compiled with."""
        m = self.m.to_numpy()
        live = m[self.kind.to_numpy() != SPARE]
        if live.size and not np.all(live == self.uniform_mass):
            raise ValueError("the loaded particle masses are not the uniform mass "
                             f"{self.uniform_mass:g} this run was compiled for: load them "
                             "into a model built from the same particles")

    def describe(self) -> list[dict]:
        return [{"name": s.name, "shape": list(s.shape), "dtype": s.dtype, "owner": s.owner,
                 "doc": s.doc} for s in self.specs.values()]

    # ---- reordering support ----
    @ti.kernel
    def _gather_all(self, order: ti.template()):
        # every field in one gather loop and one copy-back loop: on the CPU each top-level
        # loop costs ~0.1 ms of thread-pool start whatever N (measured; a loop per field
        # made a reorder cost 1.9 ms at 10k particles)
        for k in range(self.n):
            src = order[k]
            for f, tmp in ti.static(self._pairs):
                tmp[k] = f[src]
        for k in range(self.n):
            for f, tmp in ti.static(self._pairs):
                f[k] = tmp[k]

    def permute(self, order: ti.Field) -> None:
        """Reorder every registered field so that new[k] = old[order[k]]."""
        if self._pairs is None:
            # one scratch per field (all are gathered in the same loop)
            self._pairs = [(f, self._allocate(self.specs[name].shape, self.specs[name].dtype))
                           for name, f in self.fields.items()]
            self._pair_names = list(self.fields)
        if list(self.fields) != self._pair_names:
            raise RuntimeError("a particle field was added after the first reorder; effects "
                               "must allocate their fields before the model starts")
        self._gather_all(order)
