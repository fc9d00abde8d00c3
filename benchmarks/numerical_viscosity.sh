#!/bin/bash
# Numerical (effective) viscosity of the BFS discretisation, measured on a nearly inviscid
# Taylor-Green vortex (Re = 1e5: the physical decay rate 16 pi^2 / Re is 0.0016): the BFS's
# options (Cleary viscosity, delta-SPH, background pressure 0.01, no shifting, no volume
# constraint), at three resolutions and two h/dx. nu_eff = decay_rate / (16 pi^2).
#   bash benchmarks/numerical_viscosity.sh > benchmarks/results/numerical_viscosity.txt
set -e
cd "$(dirname "$0")/.."
PY=${PYTHON:-python}
echo "resolution h/dx decay_rate nu_eff wall_s"
for res in 25 50 100; do for hr in 1.3 1.6; do
  out=benchmarks/runs/tg_numvisc_r${res}_h${hr}
  $PY -m tisph taylor-green --resolution "$res" --t-end 1 --out "$out" --force --quiet \
    --no-movie --set re=100000 --set h_ratio="$hr" --set viscosity=cleary --set shifting=off \
    --set viscosity_renormalise=off --set volume_constraint=off --set background_pressure=0.01 \
    --set density_diffusion=on > /dev/null 2>&1
  $PY -c "import json, math; d = json.load(open('$out/summary.json')); m = d.get('metrics', d); \
r = m['decay_rate']; print($res, $hr, f'{r:.4f}', f'{r / (16 * math.pi ** 2):.2e}', f\"{d['wall_seconds']:.1f}\")"
done; done
