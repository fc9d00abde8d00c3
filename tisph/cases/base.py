"""What every scene shares: engine parameters, effect assembly from parameters, geometry
helpers. A scene subclasses :class:`Scene`, adds its own parameters and builds a
:class:`~tisph.engine.model.ModelSpec`."""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field

from tisph.base.errors import UserError
from tisph.base.params import Param, resolve
from tisph.cases.solids import solid_boxes, solid_shapes
from tisph.engine.model import INTEGRATORS, Domain, ModelSpec
from tisph.engine.physics.continuity import ContinuityEquation
from tisph.engine.physics.density_diffusion import DensityDiffusion
from tisph.engine.physics.eos import TaitEOS
from tisph.engine.physics.k_epsilon import (
    KEpsilonViscosity,
    hydraulic_diameter,
    inflow_length,
    inflow_turbulence,
)
from tisph.engine.physics.momentum import (
    BodyForce,
    ClearyViscosity,
    MorrisViscosity,
    PressureGradient,
)
from tisph.engine.physics.shifting import ParticleShifting
from tisph.engine.physics.turbulence import MixingLengthViscosity, SmagorinskyViscosity
from tisph.engine.physics.verlet import check_viscous_dt
from tisph.engine.physics.wall_distance import BoxWalls
from tisph.engine.physics.wall_function import WallFunction
from tisph.engine.physics.walls import GeneralisedWall, RepulsiveWall, WallTreatment

#: parameters that became values of ``closure``: the one-line answer to the old form
RENAMED = {name: f"--set closure={name}" for name in ("sps", "mixing_length", "k_epsilon")}
RENAMED["sps"] = "--set closure=sps (closure=none for no eddy viscosity)"



def upgrade_params(params: dict) -> dict:
    """Saved parameters (a run folder's ``scene.json``, a checkpoint) in today's names: the
    closure switches ``sps``, ``mixing_length`` and ``k_epsilon`` of older runs become the
    ``closure`` they chose (none when all were off)."""
    p = dict(params)
    flags = {k: p.pop(k) for k in RENAMED if k in p}
    if flags and "closure" not in p:
        on = [k for k, v in flags.items() if v in (True, 1, "on", "true", "True")]
        p["closure"] = on[0] if on else "none"
    return p


ENGINE_PARAMS: dict[str, Param] = {
    "kernel": Param("wendland", "smoothing kernel", "choice", ("wendland", "cubic")),
    "h_ratio": Param(1.3, "smoothing length over particle spacing h/dx", min=0.8, max=3.0),
    "cs_factor": Param(10.0, "speed of sound over the reference velocity (paper eq. 5: 10; "
                       "at least 5, Mach 0.2, whose density variation ~ Ma^2 fits the "
                       "instability watch's 5 % band)", min=5.0, max=1000.0),
    "gamma": Param(7.0, "Tait exponent (paper eq. 4)", min=1.0, max=10.0),
    "viscosity": Param("morris", "viscous term: Morris 1997 (within 3 % of the continuum "
                       "viscosity on a lattice, the validation scenes' form), Cleary 1998 "
                       "(paper eq. 3), none", "choice", ("morris", "cleary", "none")),
    "xi": Param(0.0, "Cleary's factor xi; 0 = d + 2 (4 in 2D, 5 in 3D)", min=0.0, max=50.0),
    "eta2": Param(0.01, "eta^2 / h^2 in eq. 3", min=1e-6, max=1.0),
    "density_diffusion": Param(True, "delta-SPH density diffusion", "onoff"),
    "delta": Param(0.1, "delta-SPH coefficient", min=0.0, max=1.0),
    "wall": Param("generalised", "wall treatment: Adami 2012 generalised wall, or the paper's "
                  "Lennard-Jones repulsive force", "choice", ("generalised", "repulsive")),
    "wall_layers": Param(3, "layers of wall particles", "int", min=1, max=8),
    "repulsive_strength": Param(1.0, "Lennard-Jones strength D in units of the reference "
                                "velocity squared (plus g*H when gravity acts)", min=0.0,
                                min_exclusive=True),
    "background_pressure": Param(0.0, "constant added to the pressure, in units of rho0 c_s^2",
                                 min=0.0, max=1.0),
    "clip_tension": Param(False, "floor the Tait pressure at the background pressure, so that "
                          "fluid below rho0 exerts no tension (nor pulls fluid onto a wall); "
                          "separating fluid may then rarefy without bound", "onoff"),
    "shifting": Param(False, "particle shifting (Sun et al. 2017 form)", "onoff"),
    "shifting_coefficient": Param(2.0, "particle shifting strength C (2: Sun et al. 2017's "
                                  "CFL Ma (2h)^2)",
                                  min=0.0, max=100.0),
    "shifting_walls": Param("full", "particle shifting next to walls: the full shift, or along "
                            "the walls only (no wall-normal component)", "choice",
                            ("full", "along")),
    "shifting_correction": Param(True, "Taylor-correct velocity and density for the shift "
                                 "(Xu et al. 2009)", "onoff"),
    "cfl": Param(0.25, "Courant number of the acoustic dt limit (capped at 1.0 unless "
                 "dt_limiter=off)", min=0.0, max=10.0, min_exclusive=True),
    "dt_force": Param(0.25, "coefficient of the force dt limit", min=0.0, max=2.0,
                      min_exclusive=True),
    "dt_viscous": Param(0.125, "coefficient of the viscous dt limit", min=0.0, max=2.0,
                        min_exclusive=True),
    "dt": Param(0.0, "fixed time step (0 = adaptive)", min=0.0),
    "integrator": Param("kdk", "time integrator: kick-drift-kick (two neighbour sweeps a step) "
                        "or verlet (DualSPHysics leapfrog, one sweep, dissipation lagged; "
                        "dt_viscous <= 0.17)", "choice", tuple(INTEGRATORS)),
    "euler_interval": Param(40, "verlet: an Euler step every this many steps", "int", min=1),
    "dt_limiter": Param(True, "cap a fixed dt by the stability criteria", "onoff"),
    "reorder": Param(True, "reorder particle data by cell at each list rebuild", "onoff"),
    "skin": Param(0.15, "Verlet list skin as a fraction of the kernel support", min=0.0,
                  max=2.0),
    "list_criterion": Param("relative", "when the Verlet list is rebuilt: relative (nearby "
                            "cells' displacements against each other exceed the skin) or "
                            "absolute (2 max displacement > skin)", "choice",
                            ("relative", "absolute")),
    "closure": Param("none", "turbulence closure (an eddy viscosity added to the viscous "
                     "term): none, Smagorinsky sub-particle scale (paper eq. 6-7), Prandtl "
                     "mixing length with Escudier's limit, or standard k-epsilon (the last two "
                     "need walls)", "choice", ("none", "sps", "mixing_length", "k_epsilon")),
    "cs": Param(0.2, "closure=sps: Smagorinsky constant C_S (paper eq. 7)", min=0.0, max=1.0),
    "filter_width": Param(1.0, "closure=sps: filter width Delta in smoothing lengths",
                          min=0.1, max=10.0),
    "turbulence_intensity": Param(0.05, "closure=k_epsilon: turbulence intensity of the "
                                  "initial k, fraction of the reference velocity (with "
                                  "0.07 D_h for epsilon)", min=0.0, max=0.5,
                                  min_exclusive=True),
    "density_band": Param(0.05, "instability watch: largest |rho/rho0 - 1| allowed",
                          min=0.0, max=1.0, min_exclusive=True),
    "watch_every": Param(50, "instability watch interval in steps", "int", min=1),
    "seed": Param(1234, "random seed (perturbed starts)", "int", min=0),
}


@dataclass(frozen=True)
class AccuracyLadder:
    """What ``tisph bench accuracy`` runs for a scene to show what its accuracy costs: a
    resolution ladder (four or more rungs, so that an observed order of convergence can be
    fitted), then variants that trade accuracy for time at the second rung, each reporting
    ``metric`` through :meth:`Scene.reference_error`. ``params``: what every run of the
    ladder sets (a step's averaging start, say); a variant is a dict of parameters, with
    ``precision`` taken out as the run's precision."""

    metric: str
    resolutions: tuple[int, ...]
    t_end: float
    variants: tuple[dict, ...] = ()
    params: dict = field(default_factory=dict)

    def runs(self, scene: str) -> list[dict]:
        """The ladder's runs, the base rungs first."""
        rows = [{"scene": scene, "resolution": r, "t_end": self.t_end, "variant": "base",
                 "set": dict(self.params), "precision": None} for r in self.resolutions]
        for v in self.variants:
            sets = dict(v)
            prec = sets.pop("precision", None)
            rows.append({"scene": scene, "resolution": self.resolutions[1],
                         "t_end": self.t_end, "variant": ",".join(f"{k}={v[k]}" for k in v),
                         "set": {**self.params, **sets}, "precision": prec})
        return rows


class Scene(abc.ABC):
    """A case: its parameters, the particles and effects it builds, its outputs and metrics.

    A subclass sets the class attributes ``name`` (the command-line name), ``summary`` (one
    line for ``tisph list``), ``reference`` (what its metrics are compared against),
    ``parameters`` ({name: Param}, added to the engine's ``ENGINE_PARAMS``),
    ``defaults_override`` (new defaults of engine parameters), ``metrics_doc`` ({metric:
    meaning}) and ``dim``, and implements :meth:`build`. Everything else the run, resume,
    render, watch and analysis use is declared here with a default a scene may override:

    - ``t_end_default``: simulated end time when ``--t-end`` is not given;
    - ``reference_velocity`` U and ``reference_length`` L: the scales of the speed of
      sound (c_s = ``cs_factor`` U), shifting, the renderer's colour range and vorticity;
    - ``energy_source``: the flow is driven (a body force, a moving wall, an inflow, gravity),
      so the watch does not treat growing kinetic energy as an instability;
    - ``snapshot_interval`` / ``panel_interval``: sim time between HDF5 snapshots / panel
      tiles (None: t_end/10 and the renderer's own choice);
    - ``render_slice``: the plane a 3D run's pictures show, ``"x=…"``, ``"y=…"`` or ``"z=…"``
      in domain coordinates (None: the mid-plane normal to z);
    - :meth:`check_t_end` (refuse an end time the scene cannot use), :meth:`estimate` (a
      run-time estimate printed before the run), :meth:`initial_state_source` (a shipped
      developed state to start from), :meth:`callbacks` (the scene's samplers),
      :meth:`metrics` and :meth:`finish` (end-of-run metrics and analysis files),
      :meth:`metrics_from_arrays` and :meth:`analyze` (``tisph analyze`` from saved output),
      :meth:`reference_error` (the error ``tisph bench accuracy`` reports),
      :meth:`solids` and :meth:`fluid_region` (what the watch checks particles against).
    """

    name = "scene"
    summary = ""
    reference = ""
    parameters: dict[str, Param] = {}
    metrics_doc: dict[str, str] = {}
    defaults_override: dict = {}
    dim = 2

    def __init__(self, given: dict | None = None):
        for name in given or {}:
            if name in RENAMED:
                raise UserError(f"scene {self.name}: {name} is a closure now: "
                                f"{RENAMED[name]}", param="params")
        self.params = resolve(self.all_parameters(), given or {}, self.name)
        self._validate_all()

    @classmethod
    def all_parameters(cls) -> dict[str, Param]:
        out = dict(ENGINE_PARAMS)
        out.update(cls.parameters)
        for k, v in cls.defaults_override.items():  # engine or inherited scene parameters
            if k not in out:
                raise ValueError(f"{cls.__name__}.defaults_override: no parameter {k!r}")
            p = out[k]
            out[k] = Param(v, p.doc, p.kind, p.choices, p.min, p.max, p.min_exclusive,
                           p.max_exclusive, p.unit)
        return out

    def validate(self) -> None:
        """Cross-parameter checks; raise UserError. None by default."""
        return None

    def _validate_all(self) -> None:
        """The scene's checks, then the engine's (before Taichi starts)."""
        self.validate()
        p = self.params
        if p["integrator"] == "verlet":
            check_viscous_dt(p["dt_viscous"], p["dt_limiter"], f"{self.name}: ")
        if p["closure"] != "none" and p["viscosity"] == "none":
            raise UserError(f"closure={p['closure']} adds an eddy viscosity to the viscous "
                            "term: set viscosity=morris or cleary", param="params")
        if p["closure"] in ("mixing_length", "k_epsilon") and not self.solids():
            raise UserError(f"closure={p['closure']} takes its length from the distance to "
                            f"the walls, and scene {self.name} has none: use closure=sps or "
                            "none", param="params")

    # --- the declared interface (see the class docstring); defaults a scene may override
    t_end_default = 1.0
    reference_velocity = 1.0
    reference_length = 1.0
    energy_source = True
    snapshot_interval: float | None = None
    panel_interval: float | None = None
    render_slice: str | None = None
    #: the file a scene class was loaded from (``python -m tisph FILE``); None if built in
    source: str | None = None
    #: where the class comes from, as ``tisph list`` shows it
    origin = "built-in"

    @abc.abstractmethod
    def build(self) -> ModelSpec:
        """The particles, the domain, the equation of state and the effects of one run, as a
        :class:`~tisph.engine.model.ModelSpec` (:meth:`spec` assembles one from the engine
        parameters). Called before Taichi's fields exist; a ValueError raised here is reported
        as bad input."""

    def check_t_end(self, t_end: float) -> None:
        """Raise UserError for an end time the scene cannot use (e.g. before its averaging
        window starts); called before Taichi starts. Every end time is accepted by default."""
        return None

    def estimate(self, t_end: float) -> str | None:
        """A one-line run-time estimate printed before a long run, or None: of stepping
        ``t_end`` time units (a run from another state's time is given the span it steps)."""
        return None

    def initial_state_source(self, t_end: float) -> str | None:
        """The run folder a fresh run to ``t_end`` starts from when no ``--init-from`` is
        given: a developed state shipped with the scene, taken as ``--init-from`` takes a run
        (``app/init_from.py``). None, the default: the scene's own initial state."""
        return None

    def callbacks(self, sim, out_dir) -> list:
        """The scene's own callbacks (samplers, probes); ``out_dir`` may be None."""
        return []

    def metrics(self, sim) -> dict:
        """Metrics at the end of the run. A metric the run is too short for may be None,
        with its reason under the key ``metrics_null`` ({metric: reason}); raise
        :class:`~tisph.base.errors.TooShortError` when none can be computed."""
        return {}

    def finish(self, sim, run_dir, watch=None) -> dict:
        """End-of-run analysis after :meth:`metrics`: more metrics, and files written into
        ``run_dir`` (None: no output folder). ``watch``: the run's instability watch (its
        ``max_density_variation``), None when the run had none."""
        return {}

    def metrics_from_arrays(self, arrays: dict, t: float) -> dict:
        """The metrics from saved particle arrays at time ``t`` (``tisph analyze``)."""
        raise UserError(f"scene {self.name} has no snapshot analysis: give its class "
                        "metrics_from_arrays(self, arrays, t) (the metrics from a snapshot's "
                        "particle arrays, as numpy) or analyze(self, run_dir)")

    def analyze(self, run_dir) -> dict:
        """``tisph analyze RUN_DIR``: the metrics recomputed from the run's saved output; by
        default :meth:`metrics_from_arrays` on the last snapshot."""
        from tisph.services.io.snapshots import list_snapshots, read_snapshot

        snaps = list_snapshots(run_dir)
        if not snaps:
            raise UserError(f"{run_dir} has no snapshots to analyse (snapshots/ is empty)")
        arrays, attrs = read_snapshot(snaps[-1])
        out = self.metrics_from_arrays(arrays, float(attrs["time"]))
        out["snapshot"] = snaps[-1].name
        return out

    @classmethod
    def accuracy_ladder(cls, quick: bool) -> AccuracyLadder | None:
        """The scene's accuracy ladder for ``tisph bench accuracy`` (``quick``: small, a few
        minutes); None when the scene has no reference to converge to."""
        return None

    def reference_error(self, metric: str, metrics: dict) -> float:
        """The error against the scene's reference that ``tisph bench accuracy`` reports for
        ``metric``: the metric's own value (the built-in metrics it names are errors)."""
        v = metrics.get(metric)
        return float(v) if v is not None else float("nan")

    def solids(self) -> list:
        """The solid regions the fluid must stay out of (walls, obstacles): axis-aligned
        boxes as ``(lo, hi)`` pairs or shapes of :mod:`tisph.geometry` (``cases/solids.py``).
        The watch, the start check, the renderer and ``--init-from`` read them through
        :meth:`solid_boxes` and :meth:`solid_shapes`."""
        return []

    def solid_boxes(self) -> list[tuple[list, list]]:
        """The ``(lo, hi)`` of the boxes among :meth:`solids` (``Box`` shapes included)."""
        return solid_boxes(self.solids(), self.dim, self.name)

    def solid_shapes(self) -> list:
        """The shapes among :meth:`solids` that are not boxes."""
        return solid_shapes(self.solids(), self.dim, self.name)

    def fluid_region(self):
        """(lo, hi) box that every fluid particle must stay inside."""
        return None

    def set_resolution(self, resolution: float | None, particles: str | None) -> None:
        """``--resolution R`` sets the scene's ``resolution``; ``--particles N`` picks the
        resolution whose particle count (walls included) is closest to N."""
        if particles is not None:
            target = parse_particle_count(particles)
            self.params["resolution"] = self.resolution_for(target)
            self._validate_all()
            return
        if resolution is not None:
            if resolution <= 0 or int(resolution) != resolution:
                raise UserError(f"resolution must be a positive integer, got {resolution}",
                                param="resolution")
            spec = self.all_parameters()["resolution"]
            self.params["resolution"] = spec.parse("resolution", int(resolution))
            self._validate_all()

    def particle_count(self) -> int:
        return len(self.build().particles["x"])

    def resolution_for(self, target: int) -> int:
        """Bisection on the (monotone) particle count over the allowed resolutions."""
        spec = self.all_parameters()["resolution"]
        lo, hi = int(spec.min or 4), int(spec.max or 4000)
        keep = self.params["resolution"]

        def count(r):
            self.params["resolution"] = r
            return self.particle_count()

        try:
            if count(lo) >= target:
                return lo
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if count(mid) < target:
                    lo = mid
                else:
                    hi = mid
            return lo if abs(count(lo) - target) <= abs(count(hi) - target) else hi
        finally:
            self.params["resolution"] = keep

    # --- shared assembly
    def spacing_and_h(self, length: float, resolution: int) -> tuple[float, float]:
        """(dx, h): the particle spacing that puts ``resolution`` particles across
        ``length``, and the smoothing length h = ``h_ratio`` dx."""
        dx = length / resolution
        return dx, self.params["h_ratio"] * dx

    def wall_layer_count(self, dx: float, h: float) -> int:
        """Layers of wall particles: ``wall_layers``, and for the generalised wall at least
        ⌈2h/dx⌉, so that a fluid particle next to the wall finds wall particles across its
        whole support (Adami et al. 2012); the repulsive wall acts at the surface only."""
        nl = self.params["wall_layers"]
        if self.params["wall"] == "generalised":
            nl = max(nl, int(math.ceil(2 * h / dx)))
        return nl

    def make_eos(self, v_ref: float, rho0: float = 1.0) -> TaitEOS:
        """The Tait equation of state (paper eq. 4–5) with the speed of sound c_s =
        ``cs_factor`` × ``v_ref`` (``v_ref``: the largest speed the flow reaches, so that the
        Mach number stays at 1/cs_factor), reference density ``rho0``, exponent ``gamma``
        and the ``background_pressure`` in units of rho0 c_s², floored there with
        ``clip_tension``."""
        c0 = self.params["cs_factor"] * v_ref
        return TaitEOS(rho0, c0, self.params["gamma"],
                       self.params["background_pressure"] * rho0 * c0 ** 2,
                       clip_tension=self.params["clip_tension"])

    def make_wall(self, dx: float, v_ref: float, body_force=None,
                  gh: float = 0.0) -> WallTreatment:
        """The wall treatment the ``wall`` parameter names. ``body_force``: the acceleration
        acting on the fluid (gravity, a driving force; a list of d components, or None), which
        the generalised wall's pressure extrapolation needs for its hydrostatic term (Adami et
        al. 2012, eq. 27). ``gh``: g times the fluid depth, the hydrostatic speed² that the
        repulsive wall's strength adds to ``v_ref``² (Monaghan 1994), so that a deep tank's
        walls hold the column. A wall moves by the velocity its particles are given in the
        particle arrays (a lid: set ``v`` of those wall particles); the walls never move
        position."""
        if self.params["wall"] == "generalised":
            return GeneralisedWall(body_force)
        return RepulsiveWall(self.params["repulsive_strength"] * (v_ref ** 2 + gh), dx)

    def fluid_effects(self, nu: float, wall, body_force=None, extra=(),
                      viscous_walls: bool = True) -> list:
        """The fluid's effects from the engine parameters: continuity, δ-SPH, pressure
        gradient, the viscous term (with fluid–wall pairs unless ``viscous_walls`` is off,
        where a wall function carries the wall shear stress), body force, ``extra``,
        shifting."""
        p = self.params
        walls_have_density = wall is None or wall.pressure_from_walls
        eff = [ContinuityEquation()]
        if p["density_diffusion"]:
            eff.append(DensityDiffusion(p["delta"], include_walls=walls_have_density))
        eff.append(PressureGradient(include_walls=walls_have_density))
        if p["viscosity"] == "cleary":
            eff.append(ClearyViscosity(nu, xi=p["xi"] or None, eta2_factor=p["eta2"],
                                       skip_walls=not viscous_walls))
        elif p["viscosity"] == "morris":
            eff.append(MorrisViscosity(nu, eta2_factor=p["eta2"], skip_walls=not viscous_walls))
        if body_force is not None and any(abs(c) > 0 for c in body_force):
            eff.append(BodyForce(body_force))
        eff += list(extra)
        if p["shifting"]:
            eff.append(ParticleShifting(p["shifting_coefficient"], self.reference_velocity,
                                        correct=p["shifting_correction"],
                                        along_walls=p["shifting_walls"] == "along"))
        return eff

    # ---- the turbulence closure (``closure``), for any scene with walls and a viscosity
    def closure(self, h: float, nu: float, wall_values: bool):
        """The eddy-viscosity effect ``closure`` names, or None: Smagorinsky with Δ =
        :meth:`filter_delta`; the mixing length and k–ε with :meth:`wall_geometry`'s wall
        distance; k–ε starting from :meth:`turbulence_reference`, with log-law wall values
        where the scene's walls carry the wall function (``wall_values``)."""
        c = self.params["closure"]
        if c == "none":
            return None
        if c == "sps":
            return SmagorinskyViscosity(self.params["cs"], self.filter_delta(h))
        if c == "mixing_length":
            return MixingLengthViscosity(self.wall_geometry())
        k0, eps0 = self.turbulence_reference()
        return KEpsilonViscosity(self.wall_geometry(), k0, eps0, nu, wall_values=wall_values)

    def filter_delta(self, h: float) -> float:
        """The SPS filter width Δ (paper eq. 7): ``filter_width`` smoothing lengths (the
        paper's Δ = h)."""
        return self.params["filter_width"] * h

    def wall_geometry(self):
        """The wall distance d(x) and layer thickness δ(x) of the mixing length and k–ε: the
        nearest of :meth:`solids`' boxes, δ half the reference length (a channel's
        half-height, a cavity's half-side). A scene with other walls overrides it."""
        if self.solid_shapes():
            raise UserError(f"closure={self.params['closure']}: the wall distance is taken "
                            f"from solid boxes, and scene {self.name} declares other shapes "
                            "among its solids(); use closure=sps or none, or override "
                            "Scene.wall_geometry", param="params")
        return BoxWalls(self.solid_boxes(), 0.5 * self.reference_length)

    def hydraulic_diameter(self) -> float:
        """D_h of the scene's stream (``k_epsilon.hydraulic_diameter``): a 2D channel of
        height L = ``reference_length`` (2L), a 3D square duct of side L (L)."""
        L = self.reference_length
        return hydraulic_diameter(L, None) if self.dim == 2 else hydraulic_diameter(L * L, 4 * L)

    def turbulence_reference(self) -> tuple[float, float]:
        """k and ε of the initial state of k–ε: intensity ``turbulence_intensity`` of the
        reference velocity, length 0.07 D_h (``k_epsilon.inflow_turbulence``)."""
        return inflow_turbulence(self.params["turbulence_intensity"], self.reference_velocity,
                                 inflow_length(self.hydraulic_diameter()))

    def dt_params(self) -> dict:
        p = self.params
        return {"cfl": p["cfl"], "force": p["dt_force"], "viscous": p["dt_viscous"],
                "fixed_dt": p["dt"] or None, "limiter": p["dt_limiter"]}

    def spec(self, dx: float, h: float, domain: Domain, particles: dict, eos: TaitEOS,
             effects: list, wall: WallTreatment | None = None,
             turbulence=None) -> ModelSpec:
        """The :class:`~tisph.engine.model.ModelSpec` of this scene: the spacing and smoothing
        length, the ``domain`` (its box and periodic axes; a closed box needs no padding
        beyond its wall layers), the ``particles`` (from
        :func:`~tisph.services.geometry.arrays.particle_arrays` or a ``Layout``), the
        equation of state, the fluid's ``effects`` (:meth:`fluid_effects`), the wall
        treatment (:meth:`make_wall`) and a turbulence closure (by default the one the
        ``closure`` parameter names, :meth:`closure`), with the engine parameters
        (kernel, time-step rule, neighbour list, integrator) filled in from ``params``. A
        closed domain with particle shifting needs ``VolumeConstraint`` among the effects
        (``cavity``): without a free surface or open boundary nothing else holds the mean
        density."""
        p = self.params
        if turbulence is None and p["closure"] != "none":
            viscous = [e for e in effects if isinstance(e, (ClearyViscosity, MorrisViscosity))]
            if not viscous:
                raise UserError(f"closure={p['closure']}: scene {self.name} has no viscous "
                                "term to add the eddy viscosity to", param="params")
            turbulence = self.closure(h, viscous[0].nu,
                                      any(isinstance(e, WallFunction) for e in effects))
        return ModelSpec(dim=self.dim, dx=dx, h=h, domain=domain, particles=particles,
                         eos=eos, effects=effects, kernel=p["kernel"], wall=wall,
                         turbulence=turbulence, dt=self.dt_params(), reorder=p["reorder"],
                         skin=p["skin"], list_criterion=p["list_criterion"],
                         integrator=p["integrator"],
                         euler_interval=p["euler_interval"])


def parse_particle_count(text) -> int:
    """``40k``, ``1.5M``, ``20000`` → an integer particle count (UserError otherwise)."""
    key = str(text).strip().lower()
    mult = {"k": 1000, "m": 1000000}.get(key[-1:], 1)
    try:
        n = int(float(key[:-1] if mult > 1 else key) * mult)
    except ValueError:
        raise UserError(f"particles {text}: give a count such as 20000, 40k or 1.5M",
                        param="particles") from None
    if n < 100:
        raise UserError(f"particles {text}: too few particles (at least 100)", param="particles")
    return n


def as_domain(lo, hi, periodic) -> Domain:
    """The :class:`~tisph.engine.model.Domain` of the box [lo, hi] with the given periodic
    axes (a list of d booleans)."""
    return Domain(list(lo), list(hi), list(periodic))
