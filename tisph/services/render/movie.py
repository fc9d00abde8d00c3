"""Browser-playable H.264 MP4 written frame by frame, and atomic PNG writing.

The movie is encoded by the ffmpeg binary bundled with ``imageio-ffmpeg`` (it has libx264;
OpenCV's wheel has no H.264 encoder): raw RGB frames go to ffmpeg's stdin, which writes
``libx264``, ``-pix_fmt yuv420p`` and ``-movflags +faststart`` (index at the front, so a
browser starts playing before the whole file arrives). yuv420p needs even frame dimensions:
odd frames are padded with white. The file is written under a temporary name beside the target
and renamed on :meth:`MovieWriter.close`; :meth:`MovieWriter.abort` leaves nothing behind.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import cv2
import numpy as np

from tisph.services.io.atomic import atomic_path, write_bytes


def encode_png(rgb: np.ndarray) -> bytes:
    """PNG bytes of an RGB uint8 image."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    ok, buf = cv2.imencode(".png", rgb[..., ::-1] if rgb.ndim == 3 else rgb)
    if not ok:  # pragma: no cover - OpenCV failure
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def write_png(path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 image as PNG under a temporary name, then rename it onto ``path``."""
    path = Path(path)
    write_bytes(path, encode_png(rgb))
    return path


def pad_even(rgb: np.ndarray, fill: int = 255) -> np.ndarray:
    """Pad an image at the bottom/right to even width and height."""
    h, w = rgb.shape[:2]
    ph, pw = h % 2, w % 2
    if not (ph or pw):
        return rgb
    return np.pad(rgb, ((0, ph), (0, pw), (0, 0)), constant_values=fill)


def ffmpeg_exe() -> str:
    """Path of the ffmpeg binary bundled with imageio-ffmpeg."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


class MovieWriter:
    """H.264 MP4 writer fed one RGB uint8 frame at a time (all frames the same size).

    ffmpeg starts at the first frame; ``close()`` finishes the file and renames it onto
    ``path``; ``abort()`` (or an exception inside a ``with`` block) removes the partial file.
    """

    def __init__(self, path, fps: int = 24, crf: int = 23, preset: str = "veryfast",
                 threads: int = 1):
        if fps < 1:
            raise ValueError("fps must be >= 1")
        self.path = Path(path)
        self.fps = int(fps)
        self.crf = int(crf)
        self.preset = preset
        self.threads = int(threads)
        self.frames = 0
        self.size: tuple[int, int] | None = None  # (width, height) after padding
        self._proc = None
        self._ctx = None
        self._tmp = None
        self._log = None
        self.closed = False

    def _start(self, width: int, height: int) -> None:
        self._ctx = atomic_path(self.path)
        self._tmp = self._ctx.__enter__()
        self._log = tempfile.TemporaryFile()
        cmd = [ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error",
               "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
               "-r", str(self.fps), "-i", "-", "-an", "-c:v", "libx264",
               "-preset", self.preset, "-crf", str(self.crf), "-pix_fmt", "yuv420p",
               "-threads", str(self.threads), "-movflags", "+faststart", "-f", "mp4",
               str(self._tmp)]
        self._proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                      stderr=self._log)
        self.size = (width, height)

    def _error(self) -> str:
        if self._log is None:
            return ""
        self._log.seek(0)
        return self._log.read().decode(errors="replace").strip()[-2000:]

    def write(self, rgb: np.ndarray) -> None:
        """Append one frame (H, W, 3) uint8 RGB."""
        if self.closed:
            raise ValueError("the movie is closed")
        rgb = pad_even(np.asarray(rgb, dtype=np.uint8))
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"frames must be (H, W, 3) RGB, got {rgb.shape}")
        h, w = rgb.shape[:2]
        if self._proc is None:
            self._start(w, h)
        elif (w, h) != self.size:
            raise ValueError(f"frame size {w}x{h} differs from the movie's "
                             f"{self.size[0]}x{self.size[1]}")
        try:
            self._proc.stdin.write(np.ascontiguousarray(rgb).tobytes())
        except (BrokenPipeError, OSError) as exc:
            err = self._error()
            self.abort()
            raise RuntimeError(f"ffmpeg stopped while writing {self.path}: {err or exc}") \
                from None
        self.frames += 1

    def close(self) -> Path | None:
        """Finish encoding and rename the movie onto ``path`` (None when no frame came)."""
        if self.closed:
            return self.path if self.path.exists() else None
        self.closed = True
        if self._proc is None:
            return None
        self._proc.stdin.close()
        rc = self._proc.wait()
        err = self._error()
        self._log.close()
        if rc != 0:
            self._ctx.__exit__(RuntimeError, None, None)
            raise RuntimeError(f"ffmpeg failed (exit {rc}) writing {self.path}: {err}")
        self._ctx.__exit__(None, None, None)
        return self.path

    def abort(self) -> None:
        """Stop ffmpeg and remove the partial file."""
        if self.closed:
            return
        self.closed = True
        if self._proc is not None:
            try:
                self._proc.stdin.close()
            except OSError:
                pass
            self._proc.kill()
            self._proc.wait()
            self._log.close()
            try:
                self._ctx.__exit__(RuntimeError, None, None)
            except RuntimeError:
                pass

    def __enter__(self) -> MovieWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


class SegmentedMovie:
    """A movie that survives a killed run: frames go into parts (``<stem>_parts/part_NNNN.mp4``,
    each a complete MP4 written by :class:`MovieWriter`), a part is finished whenever a
    checkpoint is written (:meth:`state_dict`), and :meth:`close` joins the parts into ``path``
    without re-encoding (ffmpeg's concat demuxer, ``-c copy``, ``+faststart``).

    A resumed run loads the checkpoint's part count (:meth:`load_state_dict`), deletes the
    parts made after that checkpoint (their frames are rendered again), and goes on: the
    final movie is frame for frame the one an uninterrupted run makes.
    """

    def __init__(self, path, fps: int = 24, **writer_options):
        if fps < 1:
            raise ValueError("fps must be >= 1")
        self.path = Path(path)
        self.parts_dir = self.path.with_name(self.path.stem + "_parts")
        self.fps = int(fps)
        self.options = writer_options
        self.parts = 0  # finished parts
        self.frames = 0  # frames in finished parts and in the current one
        self._current: MovieWriter | None = None
        self.closed = False

    def _part(self, k: int) -> Path:
        return self.parts_dir / f"part_{k:04d}.mp4"

    def write(self, rgb: np.ndarray) -> None:
        if self.closed:
            raise ValueError("the movie is closed")
        if self._current is None:
            self.parts_dir.mkdir(parents=True, exist_ok=True)
            self._current = MovieWriter(self._part(self.parts), fps=self.fps, **self.options)
        self._current.write(rgb)
        self.frames += 1

    def cut(self) -> None:
        """Finish the current part (its frames are then safe on disk)."""
        cur, self._current = self._current, None
        if cur is not None and cur.close() is not None:
            self.parts += 1

    def state_dict(self) -> dict:
        """Called when a checkpoint is written, and so with a side effect: it finishes the
        current part (a checkpoint must only count frames that are safe on disk). After
        :meth:`close` the counters describe the joined movie at ``path``."""
        if not self.closed:
            self.cut()
        return {"movie_parts": self.parts, "movie_frames": self.frames,
                "movie_joined": self.closed}

    def load_state_dict(self, d: dict) -> None:
        self.frames = int(d["movie_frames"])
        if d.get("movie_joined"):
            # the checkpoint came after the movie was joined (a finished run continued to a
            # later t_end): the joined movie is the first part of the longer one
            if not self.path.exists():
                raise FileNotFoundError(f"{self.path} is missing")
            self.parts_dir.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(self.path, self._part(0))
            self.parts = 1
        else:
            self.parts = int(d["movie_parts"])
        keep = {self._part(k).name for k in range(self.parts)}
        missing = [n for n in sorted(keep) if not (self.parts_dir / n).exists()]
        if missing:
            raise FileNotFoundError(f"movie parts {', '.join(missing)} are missing from "
                                    f"{self.parts_dir}")
        if self.parts_dir.exists():
            for p in self.parts_dir.iterdir():
                if p.name not in keep:  # made after the checkpoint, or a partial temp file
                    p.unlink()

    def close(self, keep_parts: bool = False) -> Path | None:
        """Finish and join the parts onto ``path`` (None when no frame came). The parts are
        removed unless ``keep_parts`` (a run that stopped early may still be resumed)."""
        self.cut()
        self.closed = True
        if self.parts == 0:
            shutil.rmtree(self.parts_dir, ignore_errors=True)
            return None
        listing = self.parts_dir / "parts.txt"
        listing.write_text("".join(f"file '{self._part(k).name}'\n"
                                   for k in range(self.parts)))
        with atomic_path(self.path) as tmp:
            cmd = [ffmpeg_exe(), "-y", "-hide_banner", "-loglevel", "error", "-f", "concat",
                   "-safe", "0", "-i", str(listing), "-c", "copy", "-movflags", "+faststart",
                   "-f", "mp4", str(tmp)]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(f"ffmpeg could not join the movie parts in "
                                   f"{self.parts_dir}: {r.stderr.strip()[-2000:]}")
        listing.unlink()
        if not keep_parts:
            shutil.rmtree(self.parts_dir, ignore_errors=True)
        return self.path

    def abort(self) -> None:
        """Stop and remove every part (rendering was switched off)."""
        if self._current is not None:
            self._current.abort()
            self._current = None
        self.closed = True
        shutil.rmtree(self.parts_dir, ignore_errors=True)
