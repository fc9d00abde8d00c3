"""A model: particle state + neighbour search + the effects a scene composed, turned into an
ordered list of passes. The solver loop (``simulation.py``) only calls ``step(dt)``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import taichi as ti

from .fields.neighbours import NeighbourSearch
from .fields.state import KIND_NAMES, ParticleState
from .physics.effect import STAGES, Effect
from .physics.integrator import KickDriftKick, TimeStepLimiter
from .physics.interaction import FusedInteraction
from .physics.kernel import make_kernel


@ti.data_oriented
class NoTurbulence:
    """What a model uses when no turbulence closure is enabled: ν_T = 0, no field."""

    name = "none"

    @ti.func
    def eddy_viscosity(self, i):
        return 0.0


@ti.data_oriented
class NoWall:
    name = "none"
    pressure_from_walls = True

    def __init__(self):
        self.state = None

    @ti.func
    def neighbour_velocity(self, j):
        return self.state.v[j]


@dataclass
class Domain:
    lo: list
    hi: list
    periodic: list

    @property
    def dim(self) -> int:
        return len(self.lo)


@dataclass
class ModelSpec:
    """Everything a scene hands to the engine."""

    dim: int
    dx: float
    h: float
    domain: Domain
    particles: dict  # name -> numpy array (x, v, rho, m, kind, and effect fields)
    eos: Effect
    effects: list  # other effects, in the order their passes run
    kernel: str = "wendland"
    wall: Effect | None = None
    turbulence: Effect | None = None
    dt: dict = field(default_factory=dict)  # cfl, force, viscous, fixed_dt, limiter
    reorder: bool = True
    skin: float = 0.15


class Model:
    def __init__(self, spec: ModelSpec):
        self.spec = spec
        self.dim = spec.dim
        self.dx = spec.dx
        self.h = spec.h
        n = len(spec.particles["x"])
        spec.particles.setdefault("pid", np.arange(n, dtype=np.int32))
        self.state = ParticleState(n, spec.dim)
        self.kernel = make_kernel(spec.kernel, spec.dim, spec.h)
        self.eos = spec.eos
        self.wall = spec.wall if spec.wall is not None else NoWall()
        if isinstance(self.wall, NoWall):
            self.wall.state = self.state
        self.turbulence = spec.turbulence if spec.turbulence is not None else NoTurbulence()
        d = spec.domain
        self.nbrs = NeighbourSearch(self.state, d.lo, d.hi, d.periodic, self.kernel.support,
                                    spec.dx, skin=spec.skin, reorder=spec.reorder)
        self.effects: list[Effect] = [self.eos]
        if spec.wall is not None:
            self.effects.append(spec.wall)
        if spec.turbulence is not None:
            self.effects.append(spec.turbulence)
        self.effects += list(spec.effects)
        names = [e.name for e in self.effects]
        if len(set(names)) != len(names):
            raise ValueError(f"an effect appears twice: {names}")
        dtp = dict(spec.dt)
        self.limiter = TimeStepLimiter(self, cfl=dtp.get("cfl", 0.25),
                                       force=dtp.get("force", 0.25),
                                       viscous=dtp.get("viscous", 0.125),
                                       fixed_dt=dtp.get("fixed_dt"),
                                       limiter=dtp.get("limiter", True))
        for e in self.effects:
            e.allocate(self)
        self.state.from_numpy(spec.particles)
        for e in self.effects:
            e.setup(self)
        self.integrator = KickDriftKick(self)
        dterms, fterms, pterms, gterms = [], [], [], []
        for e in self.effects:
            dterms += e.density_terms()
            fterms += e.force_terms()
            pterms += e.particle_terms()
            gterms += e.velocity_gradient_terms()
        self.interaction = FusedInteraction(self, dterms, fterms, pterms, gterms)
        self.stage_passes = {s: [] for s in STAGES}
        for e in self.effects:
            for p in e.passes():
                if p.stage not in self.stage_passes:
                    raise ValueError(f"effect {e.name}: unknown stage {p.stage}")
                self.stage_passes[p.stage].append(p)
        self.dt = None
        self.reductions = {}
        self.primed = False

    # ---------------------------------------------------------------- the step
    def compute_rates(self, dt: float) -> None:
        """Density pass and density update by dt, then the pressure-side passes and the
        force pass (see ``physics/integrator.py`` for why in this order)."""
        self.interaction.density_pass()
        self.integrator.advance_density(dt)
        for p in self.stage_passes["pre_rates"]:
            p.run(self, dt)
        self.interaction.force_pass()
        for p in self.stage_passes["post_rates"]:
            p.run(self, dt)

    def prime(self) -> None:
        """Neighbour lists and rates at t = 0, and the first Δt. When the density pass sums a
        velocity gradient, the rates are computed twice, so that the walls' ghost velocities
        it reads are extrapolated from the initial flow and not zero."""
        self.nbrs.build()
        if self.interaction.gradient_terms:
            self.compute_rates(0.0)
        self.compute_rates(0.0)
        self.next_dt()
        self.primed = True

    def next_dt(self) -> float:
        self.reductions = self.integrator.reductions()
        self.dt = self.limiter(self.reductions)
        return self.dt

    def step(self, dt: float) -> None:
        it = self.integrator
        it.kick(0.5 * dt)
        it.drift(dt)
        for p in self.stage_passes["post_drift"]:
            p.run(self, dt)
        self.nbrs.update()
        self.compute_rates(dt)
        it.kick(0.5 * dt)
        for p in self.stage_passes["post_step"]:
            p.run(self, dt)

    # ---------------------------------------------------------------- introspection
    def pipeline(self) -> list[dict]:
        """The ordered passes one step runs (what ``--explain`` prints)."""
        out = [{"pass": "kick", "doc": "v += dt/2 a (fluid)"},
               {"pass": "drift", "doc": "x += dt v (fluid), periodic wrap"}]
        out += [{"pass": p.name, "doc": p.doc} for p in self.stage_passes["post_drift"]]
        out.append({"pass": "neighbour_update", "doc": "rebuild Verlet list (and reorder by "
                    "cell) when max displacement > skin/2"})
        desc = self.interaction.describe()
        out.append({"pass": "density_pass", "terms": desc["density_terms"],
                    "velocity_gradient_terms": desc["velocity_gradient_terms"],
                    "doc": "drho/dt at (x^{n+1}, v^{n+1/2})"
                    + (" and the SPH velocity gradient for "
                       + ", ".join(desc["velocity_gradient_terms"])
                       if desc["velocity_gradient_terms"] else "")})
        out.append({"pass": "advance_density", "doc": "rho += dt drho (fluid)"})
        out += [{"pass": p.name, "doc": p.doc} for p in self.stage_passes["pre_rates"]]
        out.append({"pass": "force_pass", "terms": desc["force_terms"],
                    "particle_terms": desc["particle_terms"],
                    "doc": "dv/dt at (x^{n+1}, rho^{n+1}, v^{n+1/2})"})
        out += [{"pass": p.name, "doc": p.doc} for p in self.stage_passes["post_rates"]]
        out.append({"pass": "kick", "doc": "v += dt/2 a (fluid)"})
        out += [{"pass": p.name, "doc": p.doc} for p in self.stage_passes["post_step"]]
        return out

    def describe(self) -> dict:
        kinds = np.bincount(np.asarray(self.spec.particles["kind"]), minlength=5)
        return {
            "dim": self.dim, "particles": self.state.n, "dx": self.dx, "h": self.h,
            "kernel": self.kernel.name,
            "kinds": {KIND_NAMES[k]: int(c) for k, c in enumerate(kinds) if c},
            "effects": [e.describe() for e in self.effects],
            "wall": self.wall.name, "turbulence": self.turbulence.name,
            "pipeline": self.pipeline(),
            "fields": self.state.describe(),
            "neighbours": self.nbrs.describe(),
            "time_step": {"scheme": "kick-drift-kick leapfrog (velocity Verlet), density "
                                    "drifted with positions",
                          **self.limiter.c, "fixed_dt": self.limiter.fixed_dt,
                          "limiter": self.limiter.limiter},
        }
