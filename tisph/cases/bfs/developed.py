"""The developed state the turbulent step ships with, and when a run starts from it.

From rest, the default step takes until t ≈ 100 to develop: the reattachment's batch means
trend until then (``docs/results.md`` §6), so a run that averages only after its own
transient spends most of its time getting there. The package ships the default run's state
at t = 200, well past that transient (``developed/bfs-r30``: a ``scene.json`` and one
snapshot of every particle's position, kind, identity, mass, density, velocity and inflow
target), made by::

    python -m tisph bfs --arch cpu --set initial_state=rest --t-end 300 --out DIR --no-movie
    python benchmarks/developed_state.py DIR --time 200 --out tisph/cases/bfs/developed/bfs-r30

A run starts from it as ``--init-from`` starts from a run of the same particles
(``app/init_from.py``: the particles as they are, their disorder included) and averages
only after ``relaxation_time`` past it.

``initial_state`` chooses:

* ``auto`` (the default): the developed state when the run is of the set-up it was made
  with (every parameter that shapes the flow equal, :data:`NOT_SHAPING` aside) and ends after
  it; the scene's own initial state otherwise. Which one a run started from is printed and
  recorded (``init_from`` in ``summary.json``).
* ``developed``: the developed state, refused in one line when the set-up differs;
* ``rest``: the scene's own initial state, a run from rest.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from tisph.base.errors import UserError

#: the shipped developed state of the default step, a run folder as ``--init-from`` reads one
DEVELOPED_RUN = Path(__file__).resolve().parent / "developed" / "bfs-r30"

#: parameters that only say how a run is analysed or started, not how its flow develops: a
#: run that differs from the shipped state's run in these alone is of the same set-up
NOT_SHAPING = frozenset({"averaging_start", "transient_time", "sample_interval", "batch_span",
                         "grid_spacing", "initial_state", "relaxation_time", "watch_every"})


@lru_cache(maxsize=1)
def developed_metadata() -> dict:
    """The shipped state's ``scene.json``: its scene, parameters and time."""
    path = DEVELOPED_RUN / "scene.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f"the shipped developed state {path} is missing or corrupt ({exc}); "
                        "reinstall tisph, or use --set initial_state=rest") from None


def first_difference(scene_name: str, params: dict, meta: dict) -> str | None:
    """The first way a run of ``scene_name`` with ``params`` differs from the set-up of the
    state described by ``meta`` ("closure=k_epsilon, not sps"), or None for the same set-up."""
    if meta.get("scene") != scene_name:
        return f"the scene is {scene_name}, not {meta.get('scene')}"
    theirs = meta.get("params", {})
    for name in sorted(set(params) | set(theirs)):
        if name in NOT_SHAPING:
            continue
        mine, other = params.get(name), theirs.get(name)
        if json.loads(json.dumps(mine)) != other:
            return f"{name}={mine}, not {other}"
    return None


def developed_source(scene_name: str, params: dict, t_end: float) -> str | None:
    """The folder a run of ``scene_name`` with ``params`` to ``t_end`` starts from, under
    its ``initial_state`` choice; None for the scene's own initial state. Raises UserError
    for ``initial_state=developed`` when the set-up differs or the run ends before the state."""
    choice = params.get("initial_state", "rest")
    if choice == "rest":
        return None
    meta = developed_metadata()
    diff = first_difference(scene_name, params, meta)
    t_state = float(meta["state_time"])
    earliest = t_state + float(params["relaxation_time"])
    if diff is None and not t_end > earliest:
        if choice == "developed":
            raise UserError(f"--set initial_state=developed: the shipped state is at t = "
                            f"{t_state:g}; give a --t-end past {earliest:g} (its time plus "
                            "relaxation_time), or use initial_state=rest", param="t_end")
        return None
    if diff is None:
        return str(DEVELOPED_RUN)
    if choice == "developed":
        raise UserError(f"--set initial_state=developed: the shipped state is of the default "
                        f"step, and this run differs ({diff}); use initial_state=rest, or "
                        "--init-from a run of this set-up", param="params")
    return None
