"""Is there an ffmpeg binary to encode the movie? Asked once before a run starts, so a
missing binary costs the movie only (the PNG frames, the panel and the report are still
made) instead of switching all rendering off at the first frame."""

from __future__ import annotations

import os
import shutil


def ffmpeg_problem() -> str | None:
    """None when an executable ffmpeg is found; else one line saying what is missing and
    how to mend it. ``IMAGEIO_FFMPEG_EXE`` names the binary when set (as imageio-ffmpeg
    reads it); otherwise imageio-ffmpeg's own search is used."""
    mend = ("install imageio-ffmpeg's binary (pip install --force-reinstall imageio-ffmpeg) or "
            "point IMAGEIO_FFMPEG_EXE at an ffmpeg, or pass --no-movie")
    try:
        import imageio_ffmpeg

        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:
        return f"no ffmpeg binary found ({exc}); {mend}"
    found = shutil.which(exe) if os.sep not in exe else exe
    if not found or not os.path.isfile(found) or not os.access(found, os.X_OK):
        return f"the ffmpeg binary {exe} is missing or not executable; {mend}"
    return None
