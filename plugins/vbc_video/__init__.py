"""vbc_video: frame sources (video files, cameras, in-memory frames, replayed videos)."""

from .sources import (
    CameraLostError,
    CameraSource,
    FileSource,
    FramesSource,
    ReplaySource,
    VideoOpenError,
    VideoSourceError,
    VideoTruncatedError,
    open_source,
)

__all__ = [
    "CameraLostError",
    "CameraSource",
    "FileSource",
    "FramesSource",
    "ReplaySource",
    "VideoOpenError",
    "VideoSourceError",
    "VideoTruncatedError",
    "open_source",
]

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): the frame
#: sources and the video writer, besides the names in ``__all__``.
PUBLIC_MODULES: tuple[str, ...] = ("sources", "writer")
