"""One Taichi initialisation for the whole session, f32, on the arch named by
``TISPH_TEST_ARCH`` (default ``cpu``; ``cuda`` for ``benchmarks/gpu_check.sh``) with
``TISPH_TEST_THREADS`` CPU threads (default: 1 per pytest-xdist worker, 2 without)."""

import os
import warnings

import pytest

warnings.filterwarnings("ignore", category=DeprecationWarning)


def worker_threads() -> int:
    """``TISPH_TEST_THREADS``, else 1 in each of pytest-xdist's workers (two share the
    machine's cores) and 2 in a single process."""
    default = "1" if os.environ.get("PYTEST_XDIST_WORKER") else "2"
    return int(os.environ.get("TISPH_TEST_THREADS", default))


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    from tisph.base import backend

    backend.init(os.environ.get("TISPH_TEST_ARCH", "cpu"), "f32", threads=worker_threads())
    yield


def run_scene_inline(scene, t_end, max_steps=None, callbacks=True):
    """Run a scene in-process through the run sequence without an output folder (the
    instability watch on; the scene's own callbacks unless ``callbacks`` is off); returns
    (sim, metrics)."""
    from tisph.app.runner import RunOptions, run_sequence
    from tisph.base import backend

    cur = backend.current()
    opts = RunOptions(arch=cur["arch"], precision=cur["precision"], threads=cur["threads"],
                      max_steps=max_steps, progress=False, render=False)
    r = run_sequence(scene, t_end, opts, scene_callbacks=callbacks)
    return r.sim, r.metrics
