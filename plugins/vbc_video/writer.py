"""Writing videos (annotated decodes, simulator output) and the choice of container and codec.

What vbc writes must stay readable when the recording is cut short (a full disk, a killed
process, a copy that stopped): an MP4's index (``moov``) is written when the file is closed, so
a cut MP4 cannot even be opened. Matroska (``.mkv``) needs no index: a cut ``.mkv`` reads up to
the cut. It is the default (:data:`DEFAULT_SUFFIX`); ``.mkv`` and ``.mp4`` both carry the same
MPEG-4 Part 2 (``mp4v``) frames, so the pixels a decoder sees do not depend on the container.
``.mp4`` stays available when asked for by name. The measurements behind this choice are in
docs/video-io.md.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np

log = logging.getLogger(__name__)

#: The container vbc writes when it chooses: readable up to the cut when a file is truncated.
DEFAULT_SUFFIX = ".mkv"

#: Containers written with the mp4v codec. Matroska survives truncation; the MP4 family does
#: not (its index is written last).
_MP4V = {".mkv": True, ".mp4": False, ".m4v": False, ".mov": False}


class VideoWriteError(RuntimeError):
    """The video could not be opened or written."""


def survives_truncation(path: str | Path) -> bool:
    """Whether a video vbc writes at ``path`` can still be read up to the cut if cut short."""
    return _MP4V.get(Path(path).suffix.lower(), True)


def writer_attempts(path: str | Path) -> list[tuple[Path, str]]:
    """(path, fourcc) to try in order for a video at ``path``: mp4v for ``.mkv`` and the MP4
    family, MJPG otherwise; MJPG in an ``.avi`` beside it if this OpenCV cannot write mp4v."""
    out = Path(path)
    if out.suffix.lower() in _MP4V:
        return [(out, "mp4v"), (out.with_suffix(".avi"), "MJPG")]
    return [(out, "MJPG")]


def open_cv_writer(path: str | Path, fps: float, size: tuple[int, int]
                   ) -> tuple[Any, Path, str]:
    """An opened ``cv2.VideoWriter`` for ``path`` (see :func:`writer_attempts`), the path it
    really writes and its codec. Raises :class:`VideoWriteError` if none opens."""
    for where, codec in writer_attempts(path):
        writer = cv2.VideoWriter(str(where), cv2.VideoWriter_fourcc(*codec), float(fps),
                                 (int(size[0]), int(size[1])))
        if writer.isOpened():
            if where != Path(path):
                log.warning("cannot write %s with mp4v; writing %s to %s", path, codec, where)
            return writer, where, codec
        writer.release()
    raise VideoWriteError(f"cannot open {path} for writing")


class VideoWriter:
    """A context-managed ``cv2.VideoWriter`` that checks it really opened (see
    :func:`open_cv_writer`); :attr:`path` says where the video is really written."""

    def __init__(self, path: str | Path, fps: float, size: tuple[int, int]):
        self.size = (int(size[0]), int(size[1]))
        self._w, self.path, self.codec = open_cv_writer(path, fps, self.size)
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
