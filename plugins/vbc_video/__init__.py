"""vbc_video: frame sources (video files, cameras, in-memory frames)."""

from .sources import (
    CameraLostError,
    CameraSource,
    FileSource,
    FramesSource,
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
    "VideoOpenError",
    "VideoSourceError",
    "VideoTruncatedError",
    "open_source",
]
