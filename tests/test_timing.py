"""Start-up and steady-state costs (``Simulation``): the first step (where every kernel is
compiled) is start-up, the rest the steady state."""

import time
from types import SimpleNamespace

import pytest

from tisph.engine.simulation import Simulation


class SleepyModel:
    """A model whose first step takes 0.3 s (a stand-in for the JIT compile) and every later
    one 0.02 s; 1,000 particles, Δt = 0.1."""

    def __init__(self):
        self.state = SimpleNamespace(n=1000)
        self.primed = False
        self.dt = 0.1
        self.steps = 0

    def prime(self):
        self.primed = True

    def step(self, dt):
        time.sleep(0.3 if self.steps == 0 else 0.02)
        self.steps += 1

    def next_dt(self):
        pass


def test_startup_is_the_first_step_and_the_rest_is_steady():
    """Ten steps: start-up = the 0.3 s first step plus the 0.2 s spent before run() from the
    origin; steady = 9 steps of 0.02 s. Sleep overshoots by up to a few ms a call on a busy
    machine: tolerances 0.05 s on the start-up, 25 % on the step (the first step counted in
    would make it 0.05 s, +150 %), so the steady rate is 1000/0.02 = 50,000 particle-steps/s
    within 25 % while the whole run's is 1000·10/0.68 ≈ 15,000."""
    sim = Simulation(SleepyModel(), 1.0)
    sim.startup_origin = time.perf_counter()
    time.sleep(0.2)
    sim.run()
    assert sim.iteration == 10
    assert sim.startup_seconds == pytest.approx(0.5, abs=0.05)
    assert sim.steady_steps == 9
    assert sim.steady_seconds / 9 == pytest.approx(0.02, rel=0.25)
    assert sim.particle_steps_per_second_steady == pytest.approx(50_000, rel=0.25)
    assert sim.particle_steps_per_second < 0.5 * sim.particle_steps_per_second_steady


def test_a_kernel_compile_error_still_points_at_the_source_line():
    """The start-up's plain source positions (``backend._plain_source_positions``) keep what a
    compile error must say: this file, the line of the offending expression, that line's
    text, and a caret under the name. The kernel reads an undefined name on a line found
    here by searching this file, so the expected line number is not written twice."""
    import inspect

    import taichi as ti

    @ti.kernel
    def broken() -> ti.f32:
        return undefined_name_for_the_test * 2.0  # noqa: F821

    with pytest.raises(Exception) as err:
        broken()
    msg = str(err.value)
    src, first = inspect.getsourcelines(test_a_kernel_compile_error_still_points_at_the_source_line)
    line = first + next(i for i, s in enumerate(src) if "return undefined_name" in s)
    assert f'{__file__}", line {line}' in msg
    assert "return undefined_name_for_the_test * 2.0" in msg
    lines = msg.splitlines()
    caret = lines[next(i for i, s in enumerate(lines) if "return undefined_name" in s) + 1]
    column = src[line - first].index("undefined")
    assert caret.strip().startswith("^") and caret.index("^") == column
