"""Writing videos (annotated decodes, simulator output): mp4v, falling back to MJPG/AVI."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np

log = logging.getLogger(__name__)


class VideoWriteError(RuntimeError):
    """The video could not be opened or written."""


class VideoWriter:
    """A context-managed ``cv2.VideoWriter`` that checks it really opened.

    ``.mp4`` uses the mp4v codec; if this OpenCV build cannot write it, the file is written as
    MJPG in an ``.avi`` next to it and :attr:`path` says where.
    """

    def __init__(self, path: str | Path, fps: float, size: tuple[int, int]):
        self.path = Path(path)
        self.size = (int(size[0]), int(size[1]))
        fourcc = "mp4v" if self.path.suffix.lower() in (".mp4", ".m4v", ".mov") else "MJPG"
        self._w = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*fourcc), float(fps),
                                  self.size)
        if not self._w.isOpened() and fourcc != "MJPG":
            self.path = self.path.with_suffix(".avi")
            log.warning("cannot write %s with mp4v; writing MJPG to %s", path, self.path)
            self._w = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"MJPG"),
                                      float(fps), self.size)
        if not self._w.isOpened():
            raise VideoWriteError(f"cannot open {path} for writing")
        self.frames = 0

    def write(self, frame: np.ndarray, t: float | None = None) -> None:
        """Append ``frame`` (resized to the video's size); ``t`` is not used: a video's frames
        are ``1 / fps`` apart (``vbc_core.interfaces.FrameSink``)."""
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
        if (frame.shape[1], frame.shape[0]) != self.size:
            frame = cv2.resize(frame, self.size)
        self._w.write(frame)
        self.frames += 1

    def close(self) -> None:
        self._w.release()

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
