"""The instability watch: cheap Taichi reductions every K steps; on a trip, stop with a
diagnosis (which check, which particle, where, its neighbours' values, the dt criteria).

Checks: any NaN/Inf in x, v, ρ, p; |ρ/ρ0 − 1| above the scene's ``density_band``; a fluid
particle more than half a spacing inside a solid (past the first row of wall particles: boxes
on the device, other shapes by their own inside test on the host, ``cases/solids.py``) or
outside the scene's fluid region; Δt below 1e-3 of its first
value; kinetic energy above ``energy_growth`` × its running maximum for a scene without an
energy source... (scenes with a source set ``energy_source = True``)."""

import math
from pathlib import Path

import numpy as np
import taichi as ti

from tisph.base.errors import InstabilityError, UserError
from tisph.engine.fields.state import FLUID, SPARE
from tisph.services.io.atomic import write_json

CHECKS = ("non_finite", "density_band", "inside_solid", "outside_domain")
NCHECKS = len(CHECKS)


@ti.data_oriented
class _Reductions:
    def __init__(self, model, solids, region, margin: float = 0.0):
        """``margin``: how far inside a solid box (or outside the region) a particle must be
        to count; half a particle spacing puts the line on the first wall-particle row."""
        self.state = model.state
        self.rho0 = model.eos.rho0
        nb = max(1, len(solids))
        dim = model.dim
        self.nsolids = len(solids)
        self.solid_lo = ti.Vector.field(dim, ti.f64, shape=nb)
        self.solid_hi = ti.Vector.field(dim, ti.f64, shape=nb)
        for k, (lo, hi) in enumerate(solids):
            self.solid_lo[k] = [float(c) + margin for c in lo]
            self.solid_hi[k] = [float(c) - margin for c in hi]
        self.has_region = region is not None
        lo, hi = region if region is not None else ([-1e30] * dim, [1e30] * dim)
        self.region_lo = [float(c) - margin for c in lo]
        self.region_hi = [float(c) + margin for c in hi]
        self.count = ti.field(ti.i32, shape=len(CHECKS))
        self.first = ti.field(ti.i32, shape=len(CHECKS))
        self.max_dev = ti.field(ti.f64, shape=())
        self.energy = ti.field(ti.f64, shape=())

    @ti.kernel
    def run(self, band: float):
        s = self.state
        for c in range(NCHECKS):
            self.count[c] = 0
            self.first[c] = s.n
        self.max_dev[None] = 0.0
        self.energy[None] = 0.0
        for i in range(s.n):
            k = s.kind[i]
            if k != SPARE:
                finite = not (ti.math.isinf(s.rho[i]) or ti.math.isnan(s.rho[i])
                              or ti.math.isinf(s.p[i]) or ti.math.isnan(s.p[i]))
                for a in ti.static(range(s.dim)):
                    for q in ti.static([s.x, s.v]):
                        if ti.math.isnan(q[i][a]) or ti.math.isinf(q[i][a]):
                            finite = False
                if not finite:
                    ti.atomic_add(self.count[0], 1)
                    ti.atomic_min(self.first[0], i)
            if k == FLUID:
                dev = ti.abs(ti.cast(s.rho[i], ti.f64) / self.rho0 - 1.0)
                ti.atomic_max(self.max_dev[None], dev)
                if dev > band:
                    ti.atomic_add(self.count[1], 1)
                    ti.atomic_min(self.first[1], i)
                x = ti.cast(s.x[i], ti.f64)
                for b in range(self.nsolids):
                    inside = True
                    for a in ti.static(range(s.dim)):
                        if x[a] <= self.solid_lo[b][a] or x[a] >= self.solid_hi[b][a]:
                            inside = False
                    if inside:
                        ti.atomic_add(self.count[2], 1)
                        ti.atomic_min(self.first[2], i)
                if ti.static(self.has_region):
                    out = False
                    for a in ti.static(range(s.dim)):
                        if x[a] < self.region_lo[a] or x[a] > self.region_hi[a]:
                            out = True
                    if out:
                        ti.atomic_add(self.count[3], 1)
                        ti.atomic_min(self.first[3], i)
                self.energy[None] += 0.5 * s.m[i] * s.v[i].dot(s.v[i])


CAUSES = {
    "non_finite": "NaN/Inf in the particle state",
    "density_band": "density left the band |rho/rho0 - 1| <= {band}",
    "inside_solid": "a fluid particle went through a wall",
    "outside_domain": "a fluid particle left the domain",
    "dt_collapse": "the time step collapsed below 1e-3 of its first value",
    "energy_growth": "kinetic energy grew without a source",
}
#: the mends each check suggests, in order: a parameter and the way to move it (+1 raise, -1
#: lower; a switch: on), or a free-text check (direction 0)
REMEDIES = {
    "non_finite": (("cfl", -1), ("dt_limiter", +1), ("resolution", +1)),
    "density_band": (("cs_factor", +1), ("cfl", -1), ("density_diffusion", +1)),
    "inside_solid": (("wall_layers", +1), ("cfl", -1)),
    "outside_domain": (("cfl", -1), ("open boundaries/body force", 0)),
    "dt_collapse": (("cfl", -1), ("resolution", +1)),
    "energy_growth": (("cfl", -1), ("cs_factor", +1), ("density_diffusion", +1)),
}


def remedies(check: str, params: dict, specs: dict | None = None) -> list[str]:
    """The mends of ``check`` that differ from the run's own settings ``params``: a switch
    already on is not advised, a number is advised with its present value, and one at the
    limit its :class:`~tisph.base.params.Param` in ``specs`` allows is left out."""
    specs = specs or {}
    out = []
    for name, way in REMEDIES[check]:
        value = params.get(name)
        if way == 0:
            out.append(f"check the {name}")
        elif name == "resolution":
            out.append("raise the resolution" + ("" if value is None else f" (now {value})"))
        elif isinstance(value, bool):
            if not value:
                out.append(f"--set {name}=on")
        elif value is not None:
            spec = specs.get(name)
            limit = None if spec is None else (spec.max if way > 0 else spec.min)
            if value != limit:
                out.append(f"{'raise' if way > 0 else 'lower'} --set {name} (now {value:g})")
    return out


class InstabilityWatch:
    def __init__(self, model, scene, run_dir=None, energy_growth: float = 10.0):
        self.model = model
        self.scene = scene
        self.run_dir = Path(run_dir) if run_dir is not None else None
        self.red = _Reductions(model, scene.solid_boxes(), scene.fluid_region(), 0.5 * model.dx)
        self.shapes = scene.solid_shapes()
        self.band = float(scene.params.get("density_band", 0.05))
        self.energy_source = scene.energy_source
        self.energy_growth = energy_growth
        self.e_max = None
        self.dt0 = None
        self.max_density_variation = 0.0
        self.__name__ = "instability_watch"

    def __call__(self, sim) -> None:
        self.red.run(self.band)
        counts = self.red.count.to_numpy()
        self.max_density_variation = max(self.max_density_variation,
                                         float(self.red.max_dev[None]))
        if self.dt0 is None:
            self.dt0 = sim.dt
        for c, name in enumerate(CHECKS):
            if counts[c]:
                self.trip(sim, name, int(self.red.first.to_numpy()[c]), int(counts[c]))
        if self.shapes:
            inside = fluid_inside_shapes(self.model, self.shapes, 0.5 * self.model.dx)
            if inside.any():
                self.trip(sim, "inside_solid", int(np.argmax(inside)), int(inside.sum()))
        if sim.dt is not None and self.dt0 and sim.dt < 1e-3 * self.dt0:
            self.trip(sim, "dt_collapse", None, 1)
        e = float(self.red.energy[None])
        if not math.isfinite(e):
            self.trip(sim, "non_finite", None, 1)
        if not self.energy_source:
            if self.e_max is None:
                self.e_max = e
            elif e > self.energy_growth * max(self.e_max, 1e-300):
                self.trip(sim, "energy_growth", None, 1)
            self.e_max = max(self.e_max, e)

    def trip(self, sim, check: str, index, count: int):
        st = self.model.state
        diag = {"check": check, "count": count, "step": sim.iteration, "time": sim.time,
                "dt": sim.dt, "dt_criteria": self.model.limiter.last,
                "density_band": self.band}
        if index is not None and 0 <= index < st.n:
            arr = {k: st.fields[k].to_numpy() for k in ("x", "v", "rho", "p", "kind", "pid")}
            diag["particle"] = {k: arr[k][index].tolist() for k in arr}
            cnt = int(self.model.nbrs.nbr_count.to_numpy()[index])
            nb = self.model.nbrs.nbr.to_numpy()[index, :cnt]
            diag["neighbours"] = [{k: arr[k][j].tolist() for k in ("x", "v", "rho", "p",
                                                                   "kind")} for j in nb[:16]]
        what = CAUSES[check].format(band=self.band)
        mends = remedies(check, self.scene.params, self.scene.all_parameters())
        if check == "inside_solid":
            mends = wall_crossing_remedy(self.model) + mends
            pull = wall_tension(self.model, diag)
            if pull is not None:
                what += (f" under tension (mean p {pull:.2g} rho0 c_s^2 around it: the wall "
                         "takes the fluid's negative pressure and pulls it in)")
                mends = tension_remedy(self.scene.params, self.scene.all_parameters()) + mends
        knob = ", or ".join(mends) if mends else "no setting of this run is left to change"
        where = ""
        if "particle" in diag:
            where = " at x=" + ",".join(f"{c:.4g}" for c in diag["particle"]["x"])
        limited = self.model.limiter.last.get("limited_by")
        msg = (f"unstable at step {sim.iteration}, t={sim.time:.5g}: {what} ({count} "
               f"particles{where}; dt={sim.dt:.3g} limited by {limited}); {knob}")
        raise InstabilityError(msg, _finite(diag))


def fluid_inside_shapes(model, shapes: list, margin: float) -> np.ndarray:
    """Mask over all particles: fluid particles inside one of ``shapes`` (solids that are
    not boxes, ``Shape.inside_by``) by more than ``margin``."""
    x = model.state.x.to_numpy().astype(np.float64)
    fluid = model.state.kind.to_numpy() == FLUID
    out = np.zeros(len(x), dtype=bool)
    for shape in shapes:
        out[fluid] |= shape.inside_by(x[fluid], margin)
    return out


def check_declared_solids(model, scene_name: str, boxes: list, shapes: list,
                          margin: float) -> None:
    """Refuse a scene whose starting fluid particles lie inside the solids it declares
    (``Scene.solids``: its ``boxes`` as (lo, hi) and its other ``shapes``): the watch would
    report them as particles through a wall at its first check, a wrong diagnosis of a wrong
    declaration. Same test as the watch's (strictly inside by more than ``margin``)."""
    if not boxes and not shapes:
        return
    x = model.state.x.to_numpy().astype(np.float64)
    fluid = model.state.kind.to_numpy() == FLUID
    xf = x[fluid]
    found = [(f"box {k} of solids() (lo={list(lo)}, hi={list(hi)}",
              np.all((xf > np.asarray(lo, float) + margin)
                     & (xf < np.asarray(hi, float) - margin), axis=1))
             for k, (lo, hi) in enumerate(boxes)]
    found += [(f"shape {k} of solids() ({type(s).__name__}", s.inside_by(xf, margin))
              for k, s in enumerate(shapes)]
    for what, inside in found:
        if inside.any():
            first = ",".join(f"{c:.4g}" for c in xf[np.argmax(inside)])
            raise UserError(f"scene {scene_name}: {int(inside.sum())} fluid particles start "
                            f"inside solid {what}; the first at x={first}); solids() lists "
                            "the solid regions (walls, obstacles) the fluid must stay out of")


def wall_crossing_remedy(model) -> list[str]:
    """The mends for a particle through a wall that apply to this model: the generalised
    wall in place of the repulsive one, and shifting along the walls only where the shift
    also has a wall-normal part (which pushed particles through the walls of the laminar
    step, ``docs/results.md`` §3)."""
    extra = []
    if model.wall.name != "generalised_wall":
        extra.append("use --set wall=generalised")
    shifting = next((e for e in model.effects if e.name == "shifting"), None)
    if shifting is not None and not shifting.along_walls:
        extra.append("shift along the walls only (--set shifting_walls=along)")
    return extra


def wall_tension(model, diag: dict) -> float | None:
    """The mean pressure (in units of rho0 c_s²) of a particle that went through a wall and
    of its fluid neighbours, where it is negative and the wall is the generalised one; else
    None. That wall gives its particles the pressure extrapolated from the fluid (Adami et al.
    2012), so fluid under tension finds a negative pressure in the wall too, and the pressure
    term between them attracts: the fluid is pulled through the wall, whatever its layers or
    time step (measured: the laminar step at Re_D = 400 with ``background_pressure=0`` lost a
    particle through the upper wall within 1.2 time units, its neighbours at a mean
    p = −0.014 ρ0 U², −1.4e-4 ρ0 c_s²)."""
    if model.wall.name != "generalised_wall" or "particle" not in diag:
        return None
    ps = [diag["particle"]["p"]] + [nb["p"] for nb in diag.get("neighbours", [])
                                     if nb["kind"] == FLUID]
    scale = model.eos.rho0 * model.eos.c0 ** 2
    mean = sum(ps) / len(ps) / scale
    return mean if mean < 0 else None


def tension_remedy(params: dict, specs: dict) -> list[str]:
    """The mends for fluid under tension at a wall: a larger background pressure (below its
    limit) and the pressure floored at it (``clip_tension``) where it is off."""
    out = []
    bp = params.get("background_pressure")
    spec = specs.get("background_pressure")
    if bp is not None and (spec is None or bp != spec.max):
        out.append(f"raise --set background_pressure (now {bp:g})")
    if params.get("clip_tension") is False:
        out.append("--set clip_tension=on")
    return out


def _finite(obj):
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    return obj


def write_diagnosis(run_dir, sim, exc) -> None:
    if run_dir is None:
        return
    write_json(Path(run_dir) / "instability.json", {"message": str(exc), **exc.diagnosis})
