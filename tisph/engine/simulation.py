"""The solver loop, and outputs as callbacks on a schedule (after Oceananigans' ``Simulation``).

The loop knows nothing of snapshots, movies, averages, probes or checkpoints: each is a
``Callback`` with a schedule (``IterationInterval``, ``TimeInterval``, ``WallTimeInterval``)
that the loop asks after every step.

``stop_requested`` (set by a signal handler) ends the loop between two steps; the run is then
not complete and only the finalizers marked ``on_stop`` run (the checkpoint and the progress
bar), so that a resumed run makes the same end-of-run outputs as an uninterrupted one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable


class Schedule(Protocol):
    def due(self, sim: Simulation) -> bool: ...


@runtime_checkable
class Stateful(Protocol):
    """What a checkpoint saves and a resumed run restores: a callback's ``func``,
    ``schedule`` or ``state``, an effect or an integrator that carries state across steps
    declares both methods (``reliability/checkpoint.py``)."""

    def state_dict(self) -> dict: ...

    def load_state_dict(self, d: dict) -> None: ...


@dataclass
class IterationInterval:
    """Every ``k`` steps."""

    k: int

    def __post_init__(self):
        if self.k < 1:
            raise ValueError("IterationInterval needs k >= 1")

    def due(self, sim) -> bool:
        return sim.iteration % self.k == 0

    def state_dict(self):
        return {}

    def load_state_dict(self, d):
        pass


class TimeInterval:
    """Every ``interval`` units of simulated time, counted from ``start``."""

    def __init__(self, interval: float, start: float = 0.0):
        if interval <= 0:
            raise ValueError("TimeInterval needs a positive interval")
        self.interval = float(interval)
        self.start = float(start)
        self.next = self.start + self.interval

    def due(self, sim) -> bool:
        if sim.time + 1e-12 * max(1.0, abs(sim.time)) >= self.next:
            k = math.floor((sim.time - self.start) / self.interval + 1e-9) + 1
            self.next = self.start + k * self.interval
            return True
        return False

    def state_dict(self):
        return {"next": self.next}

    def load_state_dict(self, d):
        self.next = float(d["next"])


class WallTimeInterval:
    """Every ``seconds`` of wall-clock time."""

    def __init__(self, seconds: float):
        if seconds <= 0:
            raise ValueError("WallTimeInterval needs positive seconds")
        self.seconds = float(seconds)
        self.last = time.perf_counter()

    def due(self, sim) -> bool:
        now = time.perf_counter()
        if now - self.last >= self.seconds:
            self.last = now
            return True
        return False

    def state_dict(self):
        return {}

    def load_state_dict(self, d):
        self.last = time.perf_counter()


class Callback:
    """``func(sim)`` on ``schedule``; ``finalize(sim)`` once at the end (optional).

    ``state``: a :class:`Stateful` object that checkpoints save and a resumed run restores
    (as they do for ``func`` and ``schedule`` when those are :class:`Stateful`).
    ``on_stop``: ``finalize`` runs also when the run is stopped on request (a signal)."""

    def __init__(self, func: Callable, schedule: Schedule, name: str | None = None,
                 finalize: Callable | None = None, at_start: bool = False,
                 state: Stateful | None = None, on_stop: bool = False):
        self.func = func
        self.schedule = schedule
        self.name = name or getattr(func, "__name__", "callback")
        self.finalize = finalize
        self.at_start = at_start
        self.state = state
        self.on_stop = on_stop


class Simulation:
    """Advances a model to ``t_end``; owns time, iteration and the callbacks."""

    def __init__(self, model, t_end: float, callbacks: list[Callback] | None = None,
                 max_steps: int | None = None):
        if not t_end > 0:
            raise ValueError("t_end must be positive")
        self.model = model
        self.t_end = float(t_end)
        self.callbacks = list(callbacks or [])
        self.max_steps = max_steps
        self.time = 0.0
        self.iteration = 0
        self.dt = None
        self.wall_seconds = 0.0
        self.stop_requested = False
        self.completed = False
        self.particle_steps = 0
        self._run_started = None
        #: what the run's samplers record, by name ({"kinetic_energy": [(t, E), ...]}): the
        #: run owns its histories, so a scene object holds no per-run state and the same
        #: scene can be run twice
        self.records: dict[str, list] = {}
        #: a scene's own per-run objects (accumulators, the effects its metrics read), set
        #: by its ``callbacks`` and read by its ``finish``: on the run, not on the scene
        self.scene_state = None
        # start-up against the steady state, per run() call (a resumed run has its own):
        # ``startup_origin`` (a perf_counter time, by default the start of run()) to the end
        # of the first step (imports, set-up, the JIT compile of every kernel the step uses),
        # and the steps after it
        self.startup_origin: float | None = None
        self.startup_seconds: float | None = None
        self.steady_seconds = 0.0
        self.steady_steps = 0

    def add_callback(self, cb: Callback) -> None:
        self.callbacks.append(cb)

    @property
    def elapsed(self) -> float:
        """Wall seconds spent in run() so far, including earlier (resumed) sessions."""
        if self._run_started is None:
            return self.wall_seconds
        return self.wall_seconds + time.perf_counter() - self._run_started

    def run(self) -> Simulation:
        t0 = time.perf_counter()
        self._run_started = t0
        model = self.model
        if not model.primed:
            model.prime()
            if self.iteration == 0:
                for cb in self.callbacks:
                    if cb.at_start:
                        cb.func(self)
        n = model.state.n
        origin = t0 if self.startup_origin is None else self.startup_origin
        t_first, it_first = None, self.iteration
        try:
            while self.time < self.t_end * (1 - 1e-12) and not self.stop_requested:
                if self.max_steps is not None and self.iteration >= self.max_steps:
                    break
                dt = model.dt
                if self.time + dt > self.t_end:
                    dt = self.t_end - self.time
                self.dt = dt
                model.step(dt)
                self.time += dt
                self.iteration += 1
                self.particle_steps += n
                model.next_dt()
                for cb in self.callbacks:
                    if cb.schedule.due(self):
                        cb.func(self)
                if t_first is None:
                    t_first, it_first = time.perf_counter(), self.iteration
                    self.startup_seconds = t_first - origin
        finally:
            end = time.perf_counter()
            self.wall_seconds += end - t0
            self._run_started = None
            if t_first is not None:
                self.steady_seconds = end - t_first
                self.steady_steps = self.iteration - it_first
        self.completed = self.time >= self.t_end * (1 - 1e-12)
        stopped = self.stop_requested and not self.completed
        for cb in self.callbacks:
            if cb.finalize is not None and (cb.on_stop or not stopped):
                cb.finalize(self)
        return self

    @property
    def particle_steps_per_second(self) -> float:
        return self.particle_steps / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def particle_steps_per_second_steady(self) -> float | None:
        """Particle-steps per second after the first step of this session (no start-up)."""
        if self.steady_steps < 1 or self.steady_seconds <= 0:
            return None
        return self.model.state.n * self.steady_steps / self.steady_seconds
