"""Total-volume constraint for a closed fluid domain (fully periodic box, no free surface).

With the continuity equation the density of each particle is integrated, so nothing ties
the total particle volume Σ m_a/ρ_a to the volume the fluid fills. The discrete divergence
Σ_b m_b v_ab · ∇_a W_ab is biased on a rearranging particle set: summed over particles it
is the rate of change of Σ_ab W_ab along the momentum velocity, which grows at second order
whenever the arrangement is deformed, while the transport-velocity (or shifting) motion that
undoes the deformation does not enter it. On Taylor–Green (50 x 50, t = 1, shifting or
transport velocity) the mean density creeps up by 0.7-2 % (measured), a uniform pressure
offset of 0.007-0.02 ρ0 c² that acts like a background pressure in the momentum equation.

After every step this pass rescales the fluid densities by one common factor so that
Σ m_a/ρ_a keeps its initial value (mass is exact, so this fixes the mean density M/V). It
only moves the uniform mode of ρ: pressure differences and gradients are unchanged to first
order. Valid only where the fluid volume is fixed (closed or fully periodic domains, or the
fixed fluid region between open-boundary buffers).

With ``relaxation_time`` τ > 0 the factor is applied as (V/V0)^(Δt/τ): the volume error
relaxes over τ instead of being removed at once, which filters the one-particle jumps of V
as particles cross an open boundary (used by the BFS, whose particle packing otherwise
drifts: a 10-across run gained 10 % of its fluid in 155 time units and ran out of spares).
The sum runs in parallel over fixed blocks of particles, added in block order
(``engine/fields/blocked.py``), so runs stay bit-reproducible on any thread count."""


import taichi as ti

from tisph.engine.fields.blocked import BlockedScan
from tisph.engine.fields.state import FLUID
from tisph.engine.physics.effect import Effect, Pass


@ti.data_oriented
class VolumeConstraint(Effect):
    name = "volume_constraint"
    doc = "keep the total particle volume sum m/rho at its initial value (closed domains)"

    def __init__(self, relaxation_time: float = 0.0):
        if relaxation_time < 0:
            raise ValueError("volume relaxation time must be >= 0")
        self.tau = float(relaxation_time)

    def setup(self, model) -> None:
        self.state = model.state
        self.lagged = model.state.has("rho_prev")
        self.scan = BlockedScan(model.state.n)
        self.volume0 = self._volume()
        if not self.volume0 > 0:
            raise ValueError("volume_constraint needs fluid particles")

    @ti.func
    def _sum_volume(self):
        s = self.state
        scan = self.scan
        for b in range(scan.blocks):  # parallel over blocks, in index order inside each
            t = ti.cast(0.0, ti.f64)
            for i in range(scan.lo(b), scan.hi(b)):
                if s.kind[i] == FLUID:
                    t += ti.cast(s.m[i] / s.rho[i], ti.f64)
            scan.partial[b] = t
        scan.total_partial()

    @ti.kernel
    def _sum(self):
        self._sum_volume()

    def _volume(self) -> float:
        self._sum()
        return float(self.scan.sum[None])

    @ti.kernel
    def _constrain(self, exponent: ti.f64, volume0: ti.f64):
        """The blocked sum, the factor (V/V0)^exponent and the scaling, in one launch."""
        s = self.state
        self._sum_volume()
        f = ti.cast((self.scan.sum[None] / volume0) ** exponent, s.dtype)
        for i in range(s.n):
            if s.kind[i] == FLUID:
                s.rho[i] *= f
                if ti.static(self.lagged):
                    s.rho_prev[i] *= f  # keep the leapfrog's two levels consistent

    def _run(self, model, dt):
        self._constrain(min(1.0, dt / self.tau) if self.tau > 0 else 1.0, self.volume0)

    def passes(self):
        return [Pass("volume_constraint", "post_step", self._run,
                     "rho *= (sum m/rho) / V0: total particle volume fixed",
                     writes_motion=False)]

    def describe(self):
        return {"name": self.name, "doc": self.doc, "volume0": self.volume0,
                "relaxation_time": self.tau}
