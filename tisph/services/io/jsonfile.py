"""Reading a run folder's JSON files (``scene.json``, ``summary.json``) with one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

from tisph.base.errors import UserError


def load_json(path) -> dict:
    """The JSON object in ``path``; UserError if it is missing or corrupt."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise UserError(f"{path} not found: is this a tisph run folder?") from None
    except ValueError as exc:
        raise UserError(f"{path} is corrupt ({exc}); re-run the scene") from None
