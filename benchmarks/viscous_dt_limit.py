"""How far the viscous time-step limit sits from the scheme's real stability bound.

The limiter takes Δt_ν = C_ν h² / (ν_max · s) with s = 3ξ/(d+2) (the rate at which Cleary's
term diffuses a compressive mode, ``ClearyViscosity.stiffness``) and C_ν = ``dt_viscous``
(0.125 by default). Two measures of the bound:

1. Lattice (von Neumann) analysis. On a square lattice the Cleary term of paper eq. 3 acts on
   a Fourier mode v̂ e^{ik·x} as −M(k) v̂ with
       M(k) = Σ_b V_b 2ξν (−F_b) x_b ⊗ x_b / (r_b² + η²) · (1 − cos k·x_b),  F = (1/r) dW/dr.
   The kick–drift–kick step applies it to the half-step velocity as forward Euler
   (u_{n+1} = (1 − Δt λ) u_n for each eigenvalue λ), so it is stable for Δt λ_max < 2.
2. Measured: Poiseuille flow at Re = 0.05 (viscous-limited time step, generalised walls),
   0.2 time units at increasing ``dt_viscous``; the instability watch stops a run that blows up.

    python benchmarks/viscous_dt_limit.py        # writes results/viscous_dt_limit.md
"""

import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "results" / "viscous_dt_limit.md"


def lattice_bound(h_ratio: float, xi_fn=None, eta2: float = 0.01) -> dict:
    """C_ν at which Δt λ_max = 2 on the lattice, for Wendland C2 in 2D (dx = 1)."""
    sys.path.insert(0, str(ROOT))
    from tisph.engine.physics.kernel import WendlandC2
    from tisph.engine.physics.momentum import lattice_viscosity_factor

    k = WendlandC2(2, h_ratio)
    h = k.h
    xi = 4.0 / lattice_viscosity_factor(k, 1.0, "cleary")  # the scene default ξ = (d+2)/λ
    g = np.arange(-5, 6)
    X, Y = np.meshgrid(g, g, indexing="ij")
    P = np.stack([X.ravel(), Y.ravel()], 1).astype(float)
    r = np.hypot(P[:, 0], P[:, 1])
    keep = (r > 0) & (r < 2 * h)
    P, r = P[keep], r[keep]
    q = r / h
    F = -5.0 * k.sigma * q * (1 - q / 2) ** 3 / h / r
    lam_max = 0.0
    for kx in np.linspace(0, np.pi, 61):
        for ky in np.linspace(0, np.pi, 61):
            c = 1 - np.cos(P[:, 0] * kx + P[:, 1] * ky)
            w = -2 * xi * F / (r * r + eta2 * h * h) * c
            M = np.einsum("b,bi,bj->ij", w, P, P)
            lam_max = max(lam_max, float(np.linalg.eigvalsh(M).max()))
    stiffness = 3 * xi / 4
    dt_bound = 2.0 / lam_max  # in units of h^0 dx^2 / nu; convert to h^2/nu
    return {"h_ratio": h_ratio, "xi": xi, "lambda_max_h2_over_nu": lam_max * h * h,
            "dt_bound_h2_over_nu": dt_bound / (h * h),
            "c_nu_bound": dt_bound / (h * h) * stiffness}


def poiseuille(c_nu: float) -> str:
    cmd = [sys.executable, "-m", "tisph", "poiseuille", "--quiet", "--no-render", "--force",
           "--out", f"/tmp/tisph_viscous_dt_{c_nu}", "--t-end", "0.2", "--set", "re=0.05",
           "--set", f"dt_viscous={c_nu}"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode == 0:
        line = [x for x in r.stdout.splitlines() if x.startswith("poiseuille:")][-1]
        steps = line.split(",")[1].strip()
        l2 = line.split("l2_error=")[1].split(",")[0]
        return f"stable, {steps}, L2 = {float(l2):.4f}"
    msg = (r.stderr.strip().splitlines() or ["?"])[-1]
    at = msg.split("unstable at ")[1].split(":")[0] if "unstable at " in msg else msg[:80]
    return f"**unstable** at {at}"


def main() -> None:
    lines = [f"Command: `python benchmarks/viscous_dt_limit.py`, {platform.platform()}, "
             f"{time.strftime('%Y-%m-%d %H:%M')}", "",
             "Viscous limit Δt_ν = C_ν h² / (ν s), s = 3ξ/(d+2); default C_ν = 0.125.", "",
             "## Lattice bound (Wendland C2, 2D, Cleary term, KDK = forward Euler on "
             "the half-step velocity)", "",
             "| h/dx | ξ | λ_max h²/ν | Δt bound (h²/ν) | C_ν bound |", "|---|---|---|---|---|"]
    for hr in (1.3, 1.6):
        b = lattice_bound(hr)
        lines.append(f"| {hr} | {b['xi']:.3f} | {b['lambda_max_h2_over_nu']:.2f} | "
                     f"{b['dt_bound_h2_over_nu']:.4f} | {b['c_nu_bound']:.3f} |")
    lines += ["", "## Measured: Poiseuille, Re = 0.05, h = 1.3 dx, generalised walls, "
              "t = 0.2", "", "| C_ν (dt_viscous) | result |", "|---|---|"]
    for c in (0.125, 0.25, 0.3, 0.33, 0.36, 0.4):
        lines.append(f"| {c} | {poiseuille(c)} |")
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
