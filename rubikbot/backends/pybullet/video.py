"""`--video FILE`: the run as an MP4 (H.264 through imageio-ffmpeg's bundled ffmpeg) or a GIF.

imageio and imageio-ffmpeg are the optional extra `video` (imageio-ffmpeg carries an ffmpeg build of
about 160 MB installed: too heavy for the base install). `check_video_path` refuses a bad suffix, an
unwritable place or the missing extra before any work starts; `VideoWriter` streams frames to the
file as they come (nothing is held in memory) and `read_frames` reads a video back (for tests and the
benchmark).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from rubikbot.extras import MissingExtra, require

SUFFIXES = (".mp4", ".gif")
class VideoPathError(ValueError):
    """The video file cannot be written there (suffix, directory)."""


def _imageio():
    return require("imageio.v2", "video", "--video", "imageio and imageio-ffmpeg")


def check_video_path(path: str | Path) -> Path:
    """The path, checked: a known suffix, a writable existing directory, the libraries present."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise VideoPathError(f"{path}: the video format is given by the suffix: one of "
                             f"{', '.join(SUFFIXES)}, got {path.suffix or 'none'!r}")
    if path.is_dir():
        raise VideoPathError(f"{path} is a directory")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise VideoPathError(f"{path}: no directory {folder}")
    if not os.access(folder, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise VideoPathError(f"{path}: not writable")
    _imageio()
    if path.suffix.lower() == ".mp4":
        imageio_ffmpeg = require("imageio_ffmpeg", "video", "--video FILE.mp4", "imageio-ffmpeg")
        try:
            imageio_ffmpeg.get_ffmpeg_exe()
        except RuntimeError as exc:
            raise MissingExtra(f"--video FILE.mp4: imageio-ffmpeg has no ffmpeg: {exc}") from None
    return path


class VideoWriter:
    """Frames in, a video file out. One frame per `seconds_per_frame` of robot time (the backend
    decides when), played at `fps`: by default 1 s of robot time per frame at 10 frames per second."""

    def __init__(self, path: str | Path, fps: int = 10, seconds_per_frame: float = 1.0,
                 size: tuple[int, int] = (320, 240)) -> None:
        self.path = Path(path)
        self.fps = fps
        self.seconds_per_frame = seconds_per_frame
        self.size = size
        self.frames = 0
        self._writer = None
        self._tmp = self.path.with_name(f".{self.path.stem}.partial{self.path.suffix}")

    def add(self, frame: np.ndarray) -> None:
        if self._writer is None:
            iio = _imageio()
            if self.path.suffix.lower() == ".gif":
                self._writer = iio.get_writer(self._tmp, mode="I", duration=1000.0 / self.fps, loop=0)
            else:
                self._writer = iio.get_writer(self._tmp, fps=self.fps, codec="libx264", quality=7,
                                              macro_block_size=8, ffmpeg_log_level="error")
        self._writer.append_data(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> None:
        """Finish the file and move it into place (a run that dies leaves no half-written video)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            os.replace(self._tmp, self.path)


def read_frames(path: str | Path) -> list[np.ndarray]:
    """Every frame of a video file (H x W x 3 uint8)."""
    iio = _imageio()
    reader = iio.get_reader(path)
    try:
        return [np.asarray(f)[:, :, :3] for f in reader]
    finally:
        reader.close()
