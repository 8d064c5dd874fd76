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
