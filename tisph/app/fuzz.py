"""Parameter fuzzing: draw valid combinations of a scene's parameters, run a few dozen steps
and sort the outcome.

A combination is drawn from the scene's own parameter specs (``Param``: choices, on/off,
integer and float ranges): a few parameters changed at a time from their defaults, the
resolution near its minimum, and a ``t_end`` from well under one time step to a few dozen
steps. Each must either run with the instability watch silent (the watch looks at every
step) or be refused before it starts with a one-line ``UserError``. Anything else is a
finding: a traceback, a trip of the watch (a NaN or a blow-up the parameter checks let
through), a refusal after the run started, or a refusal of more than one line.

``space(..., wide=False)`` draws from the ranges CI checks (``SUPPORTED``: the region the
benchmark found clean); ``wide=True`` from every value the specs allow (what
``benchmarks/fuzz_params.py`` explores and reports).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

# not drawn: the watch's own settings (every step is watched at its default band), the seed
# (any value is as valid as any other) and the analytic series length
FIXED = {"watch_every": 1}
NOT_DRAWN = {"watch_every", "density_band", "seed", "terms", "resolution"}

# the float ranges CI draws from; a parameter not named here keeps its default in CI
SUPPORTED = {
    "background_pressure": (0.0, 0.05),
    "cfl": (0.05, 0.5),
    "delta": (0.0, 0.2),
    "h_ratio": (1.2, 1.6),
}
RESOLUTION_SPAN = 3  # resolutions drawn from the minimum to the minimum + this
MAX_STEPS = 30
T_END = (1e-5, 1.0)  # log-uniform: from a fraction of one step to many (MAX_STEPS caps)


def _float_range(p, wide: bool, name: str) -> tuple[float, float] | None:
    if not wide:
        return SUPPORTED.get(name)
    lo = p.min if p.min is not None else 0.0
    if p.max is not None:
        hi = p.max
    else:
        hi = max(4.0 * abs(float(p.default)), lo + 1.0)
    return float(lo), float(hi)


def value_strategy(name: str, p, wide: bool):
    """A hypothesis strategy for one parameter's valid values (None: not drawn)."""
    from hypothesis import strategies as st

    if p.kind == "choice":
        return st.sampled_from(p.choices)
    if p.kind == "onoff":
        return st.booleans()
    if p.kind == "int":
        lo = int(p.min if p.min is not None else 0) + (1 if p.min_exclusive else 0)
        hi = int(p.max) if p.max is not None else max(lo, int(p.default)) + 8
        if not wide:
            lo, hi = max(lo, int(p.default) - 1), min(hi, int(p.default) + 1)
        return st.integers(lo, min(hi, lo + 64))
    if p.kind == "float":
        rng = _float_range(p, wide, name)
        if rng is None:
            return None
        lo, hi = rng
        return st.floats(lo, hi, exclude_min=p.min_exclusive and lo == p.min,
                         exclude_max=p.max_exclusive and hi == p.max,
                         allow_nan=False, allow_infinity=False).map(
            lambda v: float(f"{v:.4g}")).filter(lambda v: _valid(name, p, v))
    return None


def _valid(name: str, p, value) -> bool:
    """Whether the parameter's own check takes ``value`` (rounding may step over a bound)."""
    from tisph.base.errors import UserError

    try:
        p.check_range(name, value)
    except UserError:
        return False
    return True


def space(scene_cls, wide: bool = False) -> dict:
    """{name: strategy} of the parameters drawn for ``scene_cls``."""
    out = {}
    for name, p in scene_cls.all_parameters().items():
        if name in NOT_DRAWN:
            continue
        s = value_strategy(name, p, wide)
        if s is not None:
            out[name] = s
    return out


@dataclass
class Combination:
    scene: str
    sets: dict
    resolution: int
    t_end: float

    def command(self) -> str:
        sets = " ".join(f"--set {k}={v}" for k, v in self.sets.items())
        return (f"python -m tisph {self.scene} --resolution {self.resolution} "
                f"--t-end {self.t_end:.4g} {sets}").strip()


def combinations(scene_cls, wide: bool = False, most_changed: int = 4):
    """A hypothesis strategy of ``Combination``s for ``scene_cls``."""
    from hypothesis import strategies as st

    params = space(scene_cls, wide)
    names = sorted(params)
    res = scene_cls.all_parameters()["resolution"]
    r0 = int(res.min)

    @st.composite
    def draw(draw_):
        chosen = draw_(st.lists(st.sampled_from(names), min_size=0, max_size=most_changed,
                                unique=True))
        sets = {k: draw_(params[k]) for k in sorted(chosen)}
        resolution = draw_(st.integers(r0, r0 + RESOLUTION_SPAN))
        log_t = draw_(st.floats(math.log10(T_END[0]), math.log10(T_END[1])))
        return Combination(scene_cls.name, sets, resolution, float(f"{10 ** log_t:.3g}"))

    return draw()


@dataclass
class Outcome:
    kind: str  # ran | refused | unstable | traceback | late_refusal | long_refusal
    message: str = ""
    seconds: float = 0.0
    summary: dict = field(default_factory=dict)

    @property
    def acceptable(self) -> bool:
        return self.kind in ("ran", "refused")


def try_combination(combo: Combination, threads: int | None = 1,
                    max_steps: int = MAX_STEPS) -> Outcome:
    """Run ``combo`` for at most ``max_steps`` steps in a scratch folder; sort the outcome."""
    import json
    import traceback

    from tisph.app.runner import RunOptions, run_scene
    from tisph.base.errors import InstabilityError, UserError

    tmp = Path(tempfile.mkdtemp(prefix="tisph-fuzz-"))
    out = tmp / "run"
    opts = RunOptions(threads=threads, out=str(out), t_end=combo.t_end,
                      resolution=combo.resolution, sets={**combo.sets, **FIXED},
                      progress=False, render=False, max_steps=max_steps,
                      checkpoint_interval=1e9)
    t0 = time.perf_counter()
    try:
        s, _ = run_scene(combo.scene, opts)
        kind, msg = "ran", ""
    except InstabilityError as exc:
        kind, msg, s = "unstable", str(exc), {}
    except UserError as exc:
        s, msg = {}, str(exc)
        if (out / "summary.json").exists():
            kind = "late_refusal"
        else:
            kind = "long_refusal" if "\n" in msg else "refused"
    except Exception as exc:  # a traceback that would reach the user
        kind, s = "traceback", {}
        msg = f"{type(exc).__name__}: {exc} | " + " < ".join(
            f"{fr.name}@{Path(fr.filename).name}:{fr.lineno}"
            for fr in reversed(traceback.extract_tb(exc.__traceback__)[-4:]))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if kind == "ran":
        s = json.loads(json.dumps(s, default=str))
    return Outcome(kind, msg, time.perf_counter() - t0, s)
