"""tisph: Smoothed Particle Hydrodynamics on Taichi, built around Ting et al. (2006)'s
backward-facing step.

The Python API::

    import tisph
    r = tisph.run("poiseuille", t_end=0.2, out="runs/p", params={"re": 10})
    r.summary["metrics"]["l2_error"], r.out     # summary.json as a dict; the run folder
    tisph.scenes()                              # name -> Scene class

:func:`run` takes a scene name, a ``.py`` file that defines a Scene subclass, or a Scene
class or instance; :func:`scenes` lists the built-in scenes and those of the ``tisph.scenes``
entry points. The lower level is public too: a :class:`Scene` builds a :class:`ModelSpec`,
a :class:`Model` is built from it, a :class:`Simulation` advances the model and calls its
:class:`Callback` objects on their schedules (:class:`IterationInterval`,
:class:`TimeInterval`, :class:`WallTimeInterval`). :func:`sweep` runs a study's runs as
tasks on Dask ``distributed`` (``tisph.sweep(spec, client=None)``, :mod:`tisph.app.sweep`).
Importing tisph does not import or start Taichi: the names below load on first use, and the
backend starts with the first run.
"""

import os as _os
import sys as _sys

# keep stdout for results (e.g. --explain JSON): no Taichi banner
_os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

from tisph.app import runner as _runner  # noqa: E402  (light: no Taichi, no numpy)
from tisph.app.api import run, scenes  # noqa: E402
from tisph.base.errors import InstabilityError, RunStopped, TooShortError, UserError  # noqa: E402
from tisph.base.version import __version__  # noqa: E402,F401

# ``tisph.run`` is the function; the module that holds the run sequence is tisph.app.runner,
# importable under its former name tisph.run too
_sys.modules.setdefault(__name__ + ".run", _runner)

_LAZY = {
    "RunResult": "app.runner", "RunOptions": "app.runner",
    "Scene": "cases.base", "Param": "base.params", "OutputFolderError": "base.errors",
    "Model": "engine.model", "ModelSpec": "engine.model", "Domain": "engine.model",
    "Simulation": "engine.simulation", "Callback": "engine.simulation",
    "IterationInterval": "engine.simulation", "TimeInterval": "engine.simulation",
    "WallTimeInterval": "engine.simulation",
    "FLUID": "engine.fields.kinds", "WALL": "engine.fields.kinds",
    "INLET": "engine.fields.kinds", "OUTLET": "engine.fields.kinds",
    "SPARE": "engine.fields.kinds",
    "sweep": "app.sweep", "SweepResult": "app.sweep",
}

__all__ = ["InstabilityError", "RunStopped", "TooShortError", "UserError", "__version__",
           "run", "scenes", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tisph' has no attribute {name!r}")
