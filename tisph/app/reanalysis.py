"""``python -m tisph analyze RUN_DIR``: recompute a run's analysis from its saved output.

The scene is rebuilt from ``RUN/scene.json`` and its :meth:`~tisph.cases.base.Scene.analyze`
does the work: by default the scene's metrics from the last saved snapshot; the
backward-facing steps redo their mean-field analysis from ``mean_field.h5``. The result goes
to ``RUN/analysis.json`` (and a scene's figures are redrawn)."""

from pathlib import Path

from tisph.base.errors import UserError
from tisph.services.io.atomic import write_json
from tisph.services.io.jsonfile import load_json


def analyze_run(run_dir) -> dict:
    from tisph.cases import scene_from_metadata

    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} does not exist")
    meta = load_json(run_dir / "scene.json")
    scene = scene_from_metadata(meta)
    out = scene.analyze(run_dir)
    write_json(run_dir / "analysis.json", out)
    return out
