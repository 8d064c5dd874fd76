"""Registers the built-in frame sources (``file``, ``camera``, ``frames``, ``replay``) and
the video-file frame sink (``file``: ``vbc decode --annotate``) with vbc."""

from __future__ import annotations

from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import FrameSinkSpec, FrameSourceSpec

from .sources import CameraSource, FileSource, FramesSource, open_replay
from .writer import VideoWriter


def _open_file(path: str, **options: Any) -> FileSource:
    return FileSource(path, **options)


def _open_camera(device: int | str = 0, **options: Any) -> CameraSource:
    return CameraSource(int(device), **options)


def _open_frames(frames: Any, **options: Any) -> FramesSource:
    return FramesSource(frames, **options)


@hookimpl
def vbc_frame_sources() -> list[FrameSourceSpec]:
    """The file, camera, in-memory and replayed-video frame sources."""
    return [
        FrameSourceSpec(scheme="file", description="a video file OpenCV can read",
                        open=_open_file),
        FrameSourceSpec(scheme="camera", description="a live camera by device number",
                        open=_open_camera),
        FrameSourceSpec(scheme="frames", description="frames in memory (tests, simulators)",
                        open=_open_frames),
        FrameSourceSpec(scheme="replay", description="a video file replayed live, looping "
                        "(replay://PATH?loops=N&speed=X; soak runs)", open=open_replay),
    ]


def _open_video_writer(path: str, fps: float = 30.0, size: tuple[int, int] = (640, 480),
                       time_origin: float = 0.0) -> VideoWriter:
    """A video file at ``path`` (mp4v, else MJPG); ``time_origin`` has no place in a video."""
    return VideoWriter(path, fps, size)


@hookimpl
def vbc_frame_sinks() -> list[FrameSinkSpec]:
    """Video files (annotated decodes)."""
    return [FrameSinkSpec(scheme="file",
                          description="a video file (mp4v in .mkv/.mp4, MJPG in .avi)",
                          open=_open_video_writer)]
