"""The backward-facing-step analysis of a finished (or re-loaded) run: mean field → mean
reattachment length, separation points, confidence interval, instantaneous series, mean
velocity profiles, mean streamlines; written into the run folder."""

from pathlib import Path

import h5py
import numpy as np

from tisph.services.io.atomic import atomic_path, write_text


def write_mean_field(path, mean: dict, extra: dict | None = None) -> None:
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for k in ("xs", "ys", "u_mean", "v_mean", "uu", "vv", "uv", "fluid"):
                a = np.asarray(mean[k])
                f.create_dataset(k, data=a.astype(np.uint8) if a.dtype == bool else a)
            for k in ("samples", "t_start", "t_end"):
                f.attrs[k] = mean[k]
            for k, v in (extra or {}).items():
                f.create_dataset(k, data=np.asarray(v))


def read_mean_field(path) -> dict:
    with h5py.File(path, "r") as f:
        out = {k: f[k][()] for k in f.keys()}
        out.update({k: f.attrs[k] for k in f.attrs})
    out["fluid"] = out["fluid"].astype(bool)
    return out


def analyse(mean: dict, h: float, batches: list | None, rows_t, rows, xs, run_dir,
            flux=None) -> dict:
    from tisph.cases.bfs.profiles import (
        DEFAULT_STATIONS,
        plot_profiles,
        velocity_profiles,
        write_profiles_csv,
    )
    from tisph.cases.bfs.reattachment import (
        instantaneous_reattachment,
        mean_reattachment_length,
        separation_points,
    )
    from tisph.cases.bfs.streamlines import plot_streamlines
    from tisph.services.analysis.stats import correlated_mean_interval, stationarity

    run_dir = Path(run_dir) if run_dir is not None else None
    xr = mean_reattachment_length(mean["xs"], mean["ys"], mean["u_mean"], mean["fluid"], h)
    # the upper wall is H2 = 1 in the step scenes' units, at every expansion ratio
    seps = separation_points(mean["xs"], mean["ys"], mean["u_mean"], mean["fluid"], h,
                             upper_wall_y=1.0)
    out = {"reattachment_length": float(xr), "separation_points": seps,
           "averaging_window": [float(mean["t_start"]), float(mean["t_end"])],
           "samples": int(mean["samples"])}
    if batches:
        vals = [mean_reattachment_length(mean["xs"], mean["ys"], b["u_mean"], b["fluid"], h)
                for b in batches]
        vals = [v for v in vals if np.isfinite(v)]
        if len(vals) >= 3:
            # the batches (batch_span) are shorter than the bubble's wander: their means are
            # correlated, and the interval counts them as the independent batches they
            # amount to (services/analysis/stats.correlated_mean_interval)
            ci = correlated_mean_interval(np.asarray(vals))
            out["reattachment_interval"] = float(ci["half_width"])
            out["reattachment_batches"] = vals
            out["reattachment_effective_batches"] = float(ci["effective_batches"])
            # a mean is a result only if its window is stationary: its batch means neither
            # trend nor differ between halves (services/analysis/stats.py)
            st = stationarity(vals)
            out["reattachment_length_stationary"] = st["stationary"]
            out["reattachment_length_stationarity"] = st
    if rows is not None and len(rows):
        t = np.asarray(rows_t)
        sel = t >= mean["t_start"] - 1e-9
        inst = np.array([instantaneous_reattachment(xs, r, h) for r in np.asarray(rows)[sel]])
        fin = inst[np.isfinite(inst)]
        if len(fin):
            out["instantaneous_reattachment"] = {"min": float(fin.min()),
                                                 "mean": float(fin.mean()),
                                                 "max": float(fin.max()), "samples": len(fin)}
        if run_dir is not None:
            lines = ["t,x_r_over_h"] + [f"{a:.6g},{b:.6g}" for a, b in zip(t[sel], inst)]
            write_text(run_dir / "reattachment_series.csv", "\n".join(lines) + "\n")
    if flux is not None and len(flux):
        f = np.asarray(flux)
        sel = f[:, 0] >= mean["t_start"] - 1e-9
        if sel.sum() >= 2:
            a, b = f[sel][0], f[sel][-1]
            m_in, m_out = b[1] - a[1], b[2] - a[2]
            out["mass_flux_balance"] = float((m_in - m_out) / m_in) if m_in > 0 else None
    if run_dir is not None:
        # Kim's stations that lie in this run's mean-field grid (a short outlet has fewer)
        inside = [st for st in DEFAULT_STATIONS
                  if mean["xs"][0] <= st * h <= mean["xs"][-1]]
        out["profile_stations"] = inside
        profs = velocity_profiles(mean["xs"], mean["ys"], mean["u_mean"], mean["fluid"], h,
                                  stations=inside)
        write_profiles_csv(run_dir / "profiles.csv", profs)
        plot_profiles(run_dir / "profiles.png", profs)
        plot_streamlines(run_dir / "streamlines.png", mean["xs"], mean["ys"], mean["u_mean"],
                         mean["v_mean"], mean["fluid"], h, reattachment_x_over_h=xr,
                         separation=seps, title=f"mean streamlines, x_R/h = {xr:.2f}")
    return out


def analyse_mean_field(scene, mf, t0: float, run_dir, flux_history=(),
                       extra_arrays: dict | None = None) -> dict:
    """The step's analysis from the accumulator ``mf`` averaged from ``t0``, with the
    mass-flux record ``flux_history`` [(t, in, out), ...]; with a ``run_dir``, the mean field,
    probes and figures are written there (and ``extra_arrays``, the scene's own records, into
    ``mean_field.h5``)."""
    mean = mf.mean(t0)
    h = scene.h_step
    flux = np.asarray(flux_history, float)
    if run_dir is not None:
        extra = {"probe_t": np.asarray(mf.probe_t), "probe_u": np.asarray(mf.probe_u),
                 "probe_points": mf.probes, "row_t": np.asarray(mf.row_t),
                 "rows": np.asarray(mf.rows), "flux": flux,
                 "batch_t0": np.array([b["t0"] for b in mf.batches]),
                 **(extra_arrays or {})}
        for i, b in enumerate(mf.batch_means(0.0)):
            extra[f"batch_{i:03d}_u"] = b["u_mean"]
            extra[f"batch_{i:03d}_fluid"] = b["fluid"].astype(np.uint8)
        write_mean_field(Path(run_dir) / "mean_field.h5", mean, extra)
        if len(mf.probe_t):
            pu = np.asarray(mf.probe_u)
            head = "t," + ",".join(f"u_probe{k}(x/h={p[0] / h:.2f};y/h={p[1] / h:.2f})"
                                   for k, p in enumerate(mf.probes))
            lines = [head] + [f"{t:.6g}," + ",".join(f"{v:.6g}" for v in row)
                              for t, row in zip(mf.probe_t, pu)]
            write_text(Path(run_dir) / "probes.csv", "\n".join(lines) + "\n")
    return analyse(mean, h, mf.batch_means(t0), mf.row_t, mf.rows, mf.xs, run_dir, flux)


def reanalyse_run(h: float, run_dir) -> dict:
    """The analysis again from ``RUN/mean_field.h5`` (step height ``h``): reattachment length,
    its batch-means interval, separation points, instantaneous range, mass-flux balance,
    profiles and streamlines (figures redrawn in ``run_dir``)."""
    from tisph.base.errors import UserError

    run_dir = Path(run_dir)
    path = run_dir / "mean_field.h5"
    if not path.exists():
        raise UserError(f"{path} not found: the run did not finish its averaging "
                        "(resume it with `python -m tisph resume`)")
    try:
        mean = read_mean_field(path)
        with h5py.File(path, "r") as f:
            names = sorted(k for k in f.keys() if k.startswith("batch_") and k.endswith("_u"))
            t0s = f["batch_t0"][()]
            batches = []
            for i, k in enumerate(names):
                if t0s[i] >= mean["t_start"] - 1e-9:
                    batches.append({"u_mean": f[k][()],
                                    "fluid": f[k.replace("_u", "_fluid")][()].astype(bool)})
    except (OSError, KeyError) as exc:
        raise UserError(f"{path} is corrupt ({exc}); re-run the scene") from None
    out = analyse(mean, h, batches, mean.get("row_t"), mean.get("rows"), mean["xs"], run_dir,
                  np.asarray(mean.get("flux", []), float))
    out["averaging_start"] = float(mean["t_start"])
    return out
