"""Experiments behind the CPU layout of the neighbour sweep (results: sweep_experiments.md).

    python benchmarks/sweep_experiments.py launch            # cost of one top-level loop
    python benchmarks/sweep_experiments.py symmetric [--nx 400]
    python benchmarks/sweep_experiments.py csr [--nx 400]
    python benchmarks/sweep_experiments.py pad [--nx 400]
    python benchmarks/sweep_experiments.py listbuild [--nx 400]

``launch``: what one Taichi kernel with one top-level (parallel) loop costs on the CPU, at
N = 10, 10k and 160k, against the same loop serialised. Decides how many loops a step may
launch (each costs a thread-pool start whatever N).

``symmetric``: the plain-WCSPH Taylor–Green sweep of the one-sweep leapfrog (continuity,
δ-SPH, pressure, Morris viscosity) evaluated once per pair on a half list, the partner's
share written without atomics: particles are cut into bands of cell rows, a pair reaches at
most the next band, so the even bands and then the odd ones run in parallel. Against the
engine's ``combined_pass`` (every pair twice, from each side) on the same state.

``csr``: the same sweep written by hand, against ``combined_pass``: reading the list with
its fixed row stride (as the engine stores it); with the time-step maxima reduced in
kernel-scope accumulators or atomics on field elements; re-reading particle i's values at
every pair; without the periodic minimum image (timing only); and from a compacted list
(CSR: offsets + one flat array).

``pad``: the engine's ``combined_pass`` over list rows padded to a multiple of 8 slots (the
CPU default, ``engine/fields/neighbours.py``) against unpadded rows, on the same state; the two are
timed interleaved, round by round, and the median ratio printed.

``listbuild``: the two list builds of ``engine/fields/neighbours.py`` on the same state, timed
interleaved: ``runs`` (the CPU default: 3^(d−1) runs of 3 cells, a periodic image shift per
run, candidates tested 32 at a time into a bit mask) and ``cells`` (one cell and one
candidate at a time, minimum image per candidate; the off-CPU build). Checks that both give
the same lists.

Each prints ms per call and ns per list entry per thread; run alone (machines are shared).
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))


def clock(fn, calls: int = 20, repeats: int = 3) -> float:
    """Median over ``repeats`` blocks of ms per call."""
    import taichi as ti

    fn()
    out = []
    for _ in range(repeats):
        ti.sync()
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        ti.sync()
        out.append((time.perf_counter() - t0) / calls * 1e3)
    return statistics.median(out)


def launch(threads: int) -> None:
    import taichi as ti

    ti.init(arch=ti.cpu, cpu_max_num_threads=threads, default_fp=ti.f32)
    for n in (10, 10_000, 160_000):
        parallel, serial = one_loop_kernels(ti.field(ti.f32, shape=n))
        print(f"threads={threads} N={n:>6d}: one parallel loop {clock(parallel, 500):.3f} ms, "
              f"serialised {clock(serial, 500):.3f} ms")


def one_loop_kernels(a):
    """A kernel with one parallel loop over ``a``, and the same loop serialised."""
    import taichi as ti

    @ti.kernel
    def parallel():
        for i in range(a.shape[0]):
            a[i] = a[i] * 0.5 + 1.0

    @ti.kernel
    def serial():
        ti.loop_config(serialize=True)
        for i in range(a.shape[0]):
            a[i] = a[i] * 0.5 + 1.0

    return parallel, serial


def plain_model(nx: int, threads: int):
    from throughput import PLAIN

    from tisph.base import backend
    from tisph.cases.taylor_green import TaylorGreen
    from tisph.engine.model import Model

    backend.init("cpu", "f32", threads)
    model = Model(TaylorGreen({"resolution": nx, **PLAIN, "integrator": "verlet"}).build())
    model.prime()
    for _ in range(20):
        model.step(model.dt)
        model.next_dt()
    model.nbrs.build()
    return model


def sweep_constants(model) -> dict:
    terms = {t.name: t for t in model.interaction.force_terms + model.interaction.density_terms}
    visc, dd = terms["viscosity"], terms["density_diffusion"]
    if type(visc).__name__ != "MorrisViscosity" or abs(dd.eta2 - visc.eta2) > 1e-15:
        raise SystemExit("the hand-written sweep assumes Morris viscosity and one eta^2")
    k = model.kernel
    return {"L": model.nbrs.length[0], "inv_h": k.inv_h, "c5": -5.0 * k.sigma * k.inv_h ** 2,
            "nu": visc.scale * visc.nu, "eta2": visc.eta2, "coef": dd.coef}


def pair_geometry(c: dict):
    """A ti.func (xi, xj, periodic) -> (x_ij, r², ∇W): minimum image, Wendland C2 gradient."""
    import taichi as ti

    L, inv_h, c5 = c["L"], c["inv_h"], c["c5"]

    @ti.func
    def geometry(xi, xj, periodic: ti.template()):
        d = xi - xj
        if ti.static(periodic):
            for a in ti.static(range(2)):
                d[a] -= L * ti.round(d[a] / L)
        r2 = d.dot(d)
        t = ti.max(0.0, 1.0 - 0.5 * ti.sqrt(r2) * inv_h)
        return d, r2, (c5 * t * t * t) * d

    return geometry


def compare(model, name: str, fn, acc, drho) -> None:
    """Time ``fn`` against combined_pass; check it reproduces the engine's rates."""
    st = model.state
    model.interaction.combined_pass()
    ra, rd = st.acc.to_numpy(), st.drho.to_numpy()
    fn()
    ea = np.abs(acc.to_numpy() - ra).max() / np.abs(ra).max()
    ed = np.abs(drho.to_numpy() - rd).max() / np.abs(rd).max()
    entries = int(model.nbrs.nbr_count.to_numpy().sum())
    threads = int(os.environ.get("TI_THREADS", os.cpu_count()))
    for label, f in (("combined_pass", model.interaction.combined_pass), (name, fn)) * 2:
        ms = clock(f)
        print(f"N={st.n} {label:14s} {ms:7.2f} ms  {ms * 1e6 / entries * threads:5.2f} "
              f"ns/entry/thread", flush=True)
    print(f"{name}: max relative difference from combined_pass: acc {ea:.1e}, drho {ed:.1e}")


def symmetric(nx: int, threads: int) -> None:
    import taichi as ti

    model = plain_model(nx, threads)
    st, nb = model.state, model.nbrs
    c = sweep_constants(model)
    n, width = st.n, nb.max_neighbours + 1
    ncx, ncy = nb.ncell
    row = nb.particle_cell.to_numpy() // ncx
    full, cnt = nb.nbr.to_numpy(), nb.nbr_count.to_numpy()
    half = np.zeros((n, width), np.int32)
    hcount = np.zeros(n, np.int32)
    for i in range(n):
        js = full[i, :cnt[i]]
        keep = js[((row[js] == row[i]) & (js > i)) | (row[js] == (row[i] + 1) % ncy)]
        half[i, :len(keep)] = keep
        hcount[i] = len(keep)
    assert 2 * hcount.sum() == cnt.sum()
    nbands = ncy if ncy % 2 == 0 else ncy - 1  # an even count: the wrap joins two colours
    start = np.searchsorted(row, np.arange(nbands + 1)).astype(np.int32)
    start[-1] = n
    hnbr = ti.field(ti.i32, shape=(n, width))
    hcnt = ti.field(ti.i32, shape=n)
    band = ti.field(ti.i32, shape=nbands + 1)
    hnbr.from_numpy(half)
    hcnt.from_numpy(hcount)
    band.from_numpy(start)
    acc = ti.Vector.field(2, ti.f32, shape=n)
    drho = ti.field(ti.f32, shape=n)
    nu, eta2, coef = c["nu"], c["eta2"], c["coef"]
    geometry = pair_geometry(c)

    @ti.kernel
    def zero():
        for i in range(n):
            acc[i] = ti.Vector([0.0, 0.0])
            drho[i] = 0.0

    @ti.kernel
    def sweep(colour: ti.i32):
        for b2 in range(nbands // 2):
            b = 2 * b2 + colour
            for i in range(band[b], band[b + 1]):  # serial inside a band
                xi, vi, vpi = st.x[i], st.v[i], st.v_prev[i]
                rhoi, rpi, mi = st.rho[i], st.rho_prev[i], st.m[i]
                pri = st.p[i] / (rhoi * rhoi)
                di = 0.0
                ai = ti.Vector([0.0, 0.0])
                for k in range(hcnt[i]):
                    j = hnbr[i, k]
                    d, r2, gw = geometry(xi, st.x[j], True)
                    mj, rhoj = st.m[j], st.rho[j]
                    vdg = (vi - st.v[j]).dot(gw)
                    e = d.dot(gw) / (r2 + eta2)
                    dif = coef * (rpi - st.rho_prev[j]) * e
                    f = (nu * (rhoi + rhoj) / (rhoi * rhoj) * e) * (vpi - st.v_prev[j]) - (
                        pri + st.p[j] / (rhoj * rhoj)) * gw  # per unit partner mass
                    di += mj * vdg + dif * mj / rhoj
                    ai += mj * f
                    # plain stores (not +=, which Taichi makes atomic): no other band of
                    # this colour touches j
                    drho[j] = drho[j] + mi * vdg - dif * mi / rhoi
                    acc[j] = acc[j] - mi * f
                drho[i] = drho[i] + di
                acc[i] = acc[i] + ai

    def run():
        zero()
        sweep(0)
        sweep(1)

    compare(model, "symmetric", run, acc, drho)


def csr(nx: int, threads: int) -> None:
    import taichi as ti

    model = plain_model(nx, threads)
    st, nb = model.state, model.nbrs
    c = sweep_constants(model)
    n = st.n
    cnt, full = nb.nbr_count.to_numpy(), nb.nbr.to_numpy()
    offsets = ti.field(ti.i32, shape=n + 1)
    offsets.from_numpy(np.concatenate([[0], np.cumsum(cnt)]).astype(np.int32))
    flat_np = np.concatenate([full[i, :cnt[i]] for i in range(n)]).astype(np.int32)
    flat = ti.field(ti.i32, shape=len(flat_np))
    flat.from_numpy(flat_np)
    acc = ti.Vector.field(2, ti.f32, shape=n)
    drho = ti.field(ti.f32, shape=n)
    nu, eta2, coef = c["nu"], c["eta2"], c["coef"]
    geometry = pair_geometry(c)

    @ti.func
    def pair(i, j, xi, vi, vpi, rhoi, rpi, pri, periodic: ti.template()):
        d, r2, gw = geometry(xi, st.x[j], periodic)
        mj, rhoj = st.m[j], st.rho[j]
        e = d.dot(gw) / (r2 + eta2)
        dr = mj * (vi - st.v[j]).dot(gw) + coef * (rpi - st.rho_prev[j]) * e * mj / rhoj
        a = mj * ((nu * (rhoi + rhoj) / (rhoi * rhoj) * e) * (vpi - st.v_prev[j])
                  - (pri + st.p[j] / (rhoj * rhoj)) * gw)
        return dr, a

    @ti.func
    def pair_reread(i, j):
        """``pair`` reading particle i's values from the fields at every pair, as the
        engine's terms do"""
        return pair(i, j, st.x[i], st.v[i], st.v_prev[i], st.rho[i], st.rho_prev[i],
                    st.p[i] / (st.rho[i] * st.rho[i]), True)

    red = ti.field(ti.f32, shape=2)

    @ti.kernel
    def sweep(compact: ti.template(), reread: ti.template(), reduce: ti.template()):
        vmax = 0.0
        amax = 0.0
        for i in range(n):
            xi, vi, vpi, rhoi, rpi = st.x[i], st.v[i], st.v_prev[i], st.rho[i], st.rho_prev[i]
            pri = st.p[i] / (rhoi * rhoi)
            di = 0.0
            ai = ti.Vector([0.0, 0.0])
            if ti.static(compact):
                for k in range(offsets[i], offsets[i + 1]):
                    dr, a = pair(i, flat[k], xi, vi, vpi, rhoi, rpi, pri, True)
                    di += dr
                    ai += a
            else:
                for k in range(nb.nbr_count[i]):
                    dr = 0.0
                    a = ti.Vector([0.0, 0.0])
                    if ti.static(reread):
                        dr, a = pair_reread(i, nb.nbr[i, k])
                    else:
                        dr, a = pair(i, nb.nbr[i, k], xi, vi, vpi, rhoi, rpi, pri, True)
                    di += dr
                    ai += a
            drho[i] = di
            acc[i] = ai
            if ti.static(reduce == 1):  # kernel-scope accumulators, as combined_pass
                ti.atomic_max(vmax, st.v[i].norm())
                ti.atomic_max(amax, ai.norm())
            if ti.static(reduce == 2):  # on field elements
                ti.atomic_max(red[0], st.v[i].norm())
                ti.atomic_max(red[1], ai.norm())
        if ti.static(reduce == 1):
            red[0] = vmax
            red[1] = amax

    @ti.kernel
    def sweep_direct():
        """no minimum image: wrong across the periodic edges, timing only"""
        for i in range(n):
            xi, vi, vpi, rhoi, rpi = st.x[i], st.v[i], st.v_prev[i], st.rho[i], st.rho_prev[i]
            pri = st.p[i] / (rhoi * rhoi)
            di = 0.0
            ai = ti.Vector([0.0, 0.0])
            for k in range(nb.nbr_count[i]):
                dr, a = pair(i, nb.nbr[i, k], xi, vi, vpi, rhoi, rpi, pri, False)
                di += dr
                ai += a
            drho[i] = di
            acc[i] = ai

    compare(model, "hand, stride", lambda: sweep(False, False, 0), acc, drho)
    compare(model, "no min. image", sweep_direct, acc, drho)
    compare(model, "hand, max local", lambda: sweep(False, False, 1), acc, drho)
    compare(model, "hand, max field", lambda: sweep(False, False, 2), acc, drho)
    compare(model, "hand, reread", lambda: sweep(False, True, 0), acc, drho)
    compare(model, "hand, CSR", lambda: sweep(True, False, 0), acc, drho)


def interleaved(fns: dict, rounds: int = 15, calls: int = 5) -> None:
    """Time the callables round by round (each ``calls`` times a round), so that the
    machine's drifts hit all alike; prints min and median ms and the median ratio of each
    round to the first callable's."""
    import taichi as ti

    for f in fns.values():
        f()
    t = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            ti.sync()
            t0 = time.perf_counter()
            for _ in range(calls):
                f()
            ti.sync()
            t[k].append((time.perf_counter() - t0) / calls * 1e3)
    base = next(iter(fns))
    for k in fns:
        ratio = statistics.median(b / a for a, b in zip(t[base], t[k]))
        print(f"{k:24s} min {min(t[k]):7.2f} ms  median {statistics.median(t[k]):7.2f} ms  "
              f"median ratio to {base}: {ratio:.3f}", flush=True)


def pad(nx: int, threads: int) -> None:
    from throughput import PLAIN

    from tisph.base import backend
    from tisph.cases.taylor_green import TaylorGreen
    from tisph.engine.model import Model

    backend.init("cpu", "f32", threads)
    models = {}
    for slots in (1, 8):
        spec = TaylorGreen({"resolution": nx, **PLAIN, "integrator": "verlet"}).build()
        spec.list_pad = slots
        models[slots] = Model(spec)
        models[slots].prime()
    a, b = models[1], models[8]
    for _ in range(20):
        a.step(a.dt)
        a.next_dt()
    for name in ("x", "v", "rho", "p", "m", "v_prev", "rho_prev", "kind", "pid"):
        getattr(b.state, name).from_numpy(getattr(a.state, name).to_numpy())
    for m in (a, b):
        m.nbrs.build()
        m.interaction.combined_pass()
    for k in ("acc", "drho"):
        ra, rb = getattr(a.state, k).to_numpy(), getattr(b.state, k).to_numpy()
        print(f"{k}: padded vs unpadded, max relative difference "
              f"{np.abs(rb - ra).max() / np.abs(ra).max():.1e}")
    cnt = a.nbrs.nbr_count.to_numpy()
    print(f"N={a.state.n}, {cnt.mean():.1f} list entries a row, "
          f"{(-(-cnt // 8) * 8 - cnt).mean():.1f} padding slots a row")
    interleaved({"combined_pass, unpadded": a.interaction.combined_pass,
                 "combined_pass, padded 8": b.interaction.combined_pass})


def listbuild(nx: int, threads: int) -> None:
    from tisph.engine.fields.neighbours import NeighbourSearch

    model = plain_model(nx, threads)
    a = model.nbrs
    b = NeighbourSearch(model.state, a.lo, a.hi, a.periodic, a.support, model.dx,
                        skin=a.skin / a.support, build="cells")
    a.build()
    b.build()  # the state is already sorted by cell: the reorder leaves it as it is
    ca, cb = a.nbr_count.to_numpy(), b.nbr_count.to_numpy()
    la, lb = a.nbr.to_numpy(), b.nbr.to_numpy()
    same = (ca == cb).all() and all(set(la[i, :ca[i]]) == set(lb[i, :cb[i]])
                                    for i in range(len(ca)))
    print(f"N={model.state.n}: {ca.mean():.1f} list entries a row; the two builds give "
          f"{'the same' if same else 'DIFFERENT'} lists")
    interleaved({"_build_list, cells": b._build_list, "_build_list, runs": a._build_list,
                 "whole build (runs)": a.build})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("experiment", choices=["launch", "symmetric", "csr", "pad", "listbuild"])
    ap.add_argument("--nx", type=int, default=400, help="Taylor-Green lattice (400: 160k)")
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    a = ap.parse_args()
    os.environ["TI_THREADS"] = str(a.threads)
    if a.experiment == "launch":
        launch(a.threads)
    elif a.experiment == "listbuild":
        listbuild(a.nx, a.threads)
    elif a.experiment == "pad":
        pad(a.nx, a.threads)
    elif a.experiment == "symmetric":
        symmetric(a.nx, a.threads)
    else:
        csr(a.nx, a.threads)


if __name__ == "__main__":
    main()
