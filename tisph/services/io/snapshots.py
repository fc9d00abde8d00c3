"""HDF5 particle snapshots and an XDMF index so ParaView opens the series.

Layout: ``RUN/snapshots/snap_<step:08d>.h5`` holds one dataset per particle field
(``x``, ``v``, ``rho``, ``p``, ``kind``, ``pid`` and the effects' fields) sorted by ``pid``,
with attributes ``time``, ``step``, ``scene``, ``version``, ``dim`` and the scene parameters
as JSON (``params``). ``RUN/snapshots.xdmf`` is a temporal collection of polyvertex grids.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from tisph.base.errors import UserError
from tisph.base.version import __version__
from tisph.services.io.atomic import atomic_path, write_text

SNAPSHOT_FIELDS = None  # None = every registered field


def write_snapshot(path, arrays: dict, attrs: dict) -> Path:
    path = Path(path)
    order = np.argsort(arrays["pid"]) if "pid" in arrays else None
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for k, a in arrays.items():
                a = np.asarray(a)
                if order is not None:
                    a = a[order]
                if not np.issubdtype(a.dtype, np.integer) and not np.all(np.isfinite(a)):
                    raise ValueError(f"refusing to write non-finite values in field {k}")
                f.create_dataset(k, data=a)
            for k, v in attrs.items():
                f.attrs[k] = json.dumps(v) if isinstance(v, (dict, list)) else v
            f.attrs.setdefault("version", __version__)
    return path


def read_snapshot(path) -> tuple[dict, dict]:
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            arrays = {k: f[k][()] for k in f.keys()}
            attrs = {}
            for k, v in f.attrs.items():
                if isinstance(v, bytes):
                    v = v.decode()
                if isinstance(v, str) and v[:1] in "[{":
                    try:
                        v = json.loads(v)
                    except ValueError:
                        pass
                attrs[k] = v
    except (OSError, KeyError) as exc:
        raise UserError(f"cannot read snapshot {path}: {exc}; the file is missing or corrupt "
                        "(re-run the scene to regenerate it)") from None
    if "x" not in arrays:
        raise UserError(f"snapshot {path} has no positions 'x': not a tisph snapshot")
    return arrays, attrs


def list_snapshots(run_dir) -> list[Path]:
    return sorted(Path(run_dir, "snapshots").glob("snap_*.h5"))


def write_xdmf(run_dir, entries: list[dict]) -> Path:
    """entries: [{"file": relative path, "time": t, "n": N, "dim": d, "fields": {name: shape}}]"""
    grids = []
    for e in entries:
        n, dim, f = e["n"], e["dim"], e["file"]
        geom = "XY" if dim == 2 else "XYZ"
        attrs = []
        for name, shape in e["fields"].items():
            if name == "x":
                continue
            if len(shape) == 1:
                atype, dims = "Scalar", f"{n}"
            elif len(shape) == 2 and shape[1] in (2, 3):
                atype, dims = "Vector", f"{n} {shape[1]}"
            else:
                continue
            nt = "Int" if name in ("kind", "pid") else "Float"
            prec = 4 if nt == "Int" else e.get("precision", 4)
            if atype == "Vector" and shape[1] == 2:
                # ParaView wants 3-component vectors; expose 2D vectors as two scalars
                for c, comp in enumerate("xy"):
                    attrs.append(
                        f'        <Attribute Name="{name}_{comp}" AttributeType="Scalar" '
                        f'Center="Node">\n          <DataItem ItemType="HyperSlab" '
                        f'Dimensions="{n}" Type="HyperSlab">\n'
                        f'            <DataItem Dimensions="3 2" Format="XML">0 {c} 1 2 {n} 1'
                        f'</DataItem>\n            <DataItem Dimensions="{n} 2" NumberType='
                        f'"{nt}" Precision="{prec}" Format="HDF">{f}:/{name}</DataItem>\n'
                        f'          </DataItem>\n        </Attribute>')
                continue
            attrs.append(
                f'        <Attribute Name="{name}" AttributeType="{atype}" Center="Node">\n'
                f'          <DataItem Dimensions="{dims}" NumberType="{nt}" Precision="{prec}" '
                f'Format="HDF">{f}:/{name}</DataItem>\n        </Attribute>')
        grids.append(
            f'      <Grid Name="particles" GridType="Uniform">\n'
            f'        <Time Value="{e["time"]:.9g}"/>\n'
            f'        <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>\n'
            f'        <Geometry GeometryType="{geom}">\n'
            f'          <DataItem Dimensions="{n} {dim}" NumberType="Float" '
            f'Precision="{e.get("precision", 4)}" Format="HDF">{f}:/x</DataItem>\n'
            f'        </Geometry>\n' + "\n".join(attrs) + "\n      </Grid>")
    text = ('<?xml version="1.0" ?>\n<Xdmf Version="3.0">\n  <Domain>\n'
            '    <Grid Name="series" GridType="Collection" CollectionType="Temporal">\n'
            + "\n".join(grids) + "\n    </Grid>\n  </Domain>\n</Xdmf>\n")
    path = Path(run_dir, "snapshots.xdmf")
    write_text(path, text)
    return path
