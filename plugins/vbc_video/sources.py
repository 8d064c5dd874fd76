"""Frame sources: a video file, a live camera, or frames already in memory.

Every source is a context manager yielding ``(index, t, frame)`` with ``t`` in seconds, and
releases its OpenCV handle in ``finally`` whatever happens. Failures are raised as
:class:`VideoSourceError` subclasses *after* everything readable was yielded, so a decoder
never loses frames it could have used (a truncated recording still decodes up to the cut).
"""

from __future__ import annotations

import logging
import math
import os
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Iterator
from typing import Any, Self

import cv2
import numpy as np

log = logging.getLogger(__name__)

#: Frame rate assumed when a file or camera does not report a usable one.
DEFAULT_FPS = 30.0


class VideoSourceError(RuntimeError):
    """A frame source could not be opened or failed while streaming."""


class VideoOpenError(VideoSourceError):
    """The file / camera could not be opened (missing, unreadable, not a video)."""


class VideoTruncatedError(VideoSourceError):
    """A file ended before the frame count its container announced."""


class CameraLostError(VideoSourceError):
    """A camera stopped delivering frames mid-stream (unplugged, driver failure)."""


def _sane_fps(value: float) -> float:
    """The reported fps if plausible, else :data:`DEFAULT_FPS` (some containers report 0)."""
    if math.isfinite(value) and 1.0 <= value <= 500.0:
        return float(value)
    return DEFAULT_FPS


def _read_frames(cap: Any, limit: int | None = None) -> Iterator[np.ndarray]:
    """Frames from an OpenCV capture until a read fails (or ``limit`` frames were read)."""
    n = 0
    while limit is None or n < limit:
        ok, frame = cap.read()
        if not ok or frame is None:
            return
        yield frame
        n += 1


class _CaptureSource(ABC):
    """What file and camera sources share: an OpenCV capture that is released when the stream
    ends, fails, or its consumer stops, and an idempotent :meth:`close`."""

    _cap: Any = None
    #: Epoch seconds of ``t == 0`` (``FrameSource.time_origin``): a file has no wall clock.
    time_origin: float = 0.0

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Release the capture handle (idempotent)."""
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    @abstractmethod
    def _closed_message(self) -> str:
        """The error text for iterating a source that was already released."""

    @abstractmethod
    def _stream(self, cap: Any) -> Iterator[tuple[int, float, np.ndarray]]:
        """``(index, t, frame)`` from ``cap``; raise after the last frame if the end is an error."""

    def __iter__(self) -> Iterator[tuple[int, float, np.ndarray]]:
        if self._cap is None:
            raise VideoSourceError(self._closed_message())
        try:
            yield from self._stream(self._cap)
        finally:
            self.close()


class FileSource(_CaptureSource):
    """Frames of a video file OpenCV can read.

    ``index`` is the frame's place in the file, not a count of frames yielded: frames that
    cannot be read (damage in the middle of a file) are skipped and the index jumps over
    them, so a consumer sees a hole as a jump (``vbc decode`` reports it as lost frames).
    A hole is known from read failures or, where the container drops damaged frames
    silently (Matroska), from a timestamp step of more than 1.5 frame periods.

    Timestamps come from ``CAP_PROP_POS_MSEC`` while it is sane (finite and strictly
    increasing); from the first insane value on, ``index / fps`` continued from the last good
    timestamp is used, so a broken container clock never makes time run backwards.
    Reading goes on after unreadable frames while frames may remain: up to the frame count
    the container announces, or ``max_unreadable`` failed reads in a row when it announces
    none. ``truncation_tolerance`` frames may be missing at the end without an error (frame
    counts of some containers are estimates).

    ``threads``: the video decoder's threads (FFmpeg's; 0: its own choice, one per core).
    One by default: the frames are the same, and a receiver's decoder, not the video's,
    is what takes the time, so the video library's frame threads only cost their
    hand-over (a fifth of the video's CPU time on a 640x480 clip; docs/video-io.md).
    """

    def __init__(self, path: str | os.PathLike[str], truncation_tolerance: int = 1,
                 max_unreadable: int = 300, threads: int = 1) -> None:
        self.path = os.fspath(path)
        self.truncation_tolerance = int(truncation_tolerance)
        self.max_unreadable = int(max_unreadable)
        self._cap: Any = None
        _check_video_path(self.path)
        cap = _open_capture(self.path, int(threads))
        if not cap.isOpened():
            cap.release()
            raise VideoOpenError(f"cannot read video file (corrupt or unsupported"
                                 f"{_mp4_hint(self.path)}): {self.path}")
        self._cap = cap
        self.fps = _sane_fps(cap.get(cv2.CAP_PROP_FPS))
        self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        count = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self.frame_count: int | None = int(count) if math.isfinite(count) and count > 0 else None
        #: Frames skipped as unreadable so far, and the holes they made: (first, last) index.
        self.unreadable = 0
        self.holes: list[tuple[int, int]] = []
        self.threads = int(threads)
        self._grey = False
        #: In grey mode: the look-up table from the decoder's luma plane to grey levels
        #: (None: the frames are converted from BGR); set when the stream starts.
        self.luma_lut: np.ndarray | None = None

    def prefer_grey(self) -> None:
        """Yield grey frames (2-D uint8) instead of BGR ones, for a consumer that reads
        grey only. Where the video decodes to 8-bit YUV, the luma plane straight from the
        decoder, mapped to the grey levels ``cv2.COLOR_BGR2GRAY`` gives on the first
        frame (:func:`luma_lut`: limited or full range, whatever the file's tags say):
        the decoder's YUV-to-BGR conversion and the grey conversion are skipped (about
        half the video's CPU time at 640x480, docs/video-io.md). Otherwise, or when the
        luma plane does not match the first frame's grey, BGR frames converted to grey.
        Call before iterating."""
        self._grey = True

    def _closed_message(self) -> str:
        return f"video source already closed: {self.path}"

    def _start_grey(self, cap: Any) -> None:
        """Switch ``cap`` (nothing read from it yet) to the raw luma plane if the first
        frame's luma maps onto the grey of its BGR (each read through a capture of its own:
        a capture switched back to BGR after a raw read does not convert right)."""
        if cap.get(cv2.CAP_PROP_CODEC_PIXEL_FORMAT) not in _LUMA_FIRST:
            return
        first: list[Any] = []
        for raw in (False, True):
            probe = _open_capture(self.path, self.threads)
            try:
                if raw:
                    probe.set(cv2.CAP_PROP_CONVERT_RGB, 0)
                ok, frame = _read_luma(probe) if raw else probe.read()
            finally:
                probe.release()
            if not ok or frame is None:
                return
            first.append(frame)
        bgr, luma = first
        if (bgr.ndim != 3 or bgr.shape[2] != 3 or luma.dtype != np.uint8
                or luma.shape != bgr.shape[:2]):
            return
        self.luma_lut = luma_lut(luma, cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
        if self.luma_lut is not None:
            cap.set(cv2.CAP_PROP_CONVERT_RGB, 0)
            log.debug("%s: grey frames from the decoder's luma plane", self.path)

    def _more(self, next_index: int, failures: int) -> bool:
        """Whether to read on after ``failures`` failed reads in a row at ``next_index``."""
        if self.frame_count is not None:
            return next_index + failures < self.frame_count
        return failures <= self.max_unreadable

    def _stream(self, cap: Any) -> Iterator[tuple[int, float, np.ndarray]]:
        index = 0  # the next frame's place in the file
        last_t = -math.inf
        clock_ok = True
        failures = 0
        if self._grey:
            self._start_grey(cap)
        lut = self.luma_lut
        while True:
            ok, frame = _read_luma(cap) if lut is not None else cap.read()
            if ok and frame is not None and self._grey:
                frame = (cv2.LUT(frame, lut) if lut is not None
                         else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY))
            if not ok or frame is None:
                failures += 1
                if not self._more(index, failures):
                    break
                continue
            t = cap.get(cv2.CAP_PROP_POS_MSEC) / 1000.0
            if clock_ok and not (math.isfinite(t) and t > last_t and (index == 0 or t > 0)):
                clock_ok = False
                log.warning("%s: container timestamps unusable from frame %d; using index/fps",
                         self.path, index)
            skipped = failures
            if clock_ok and index > 0:
                # A damaged stretch the demuxer dropped without a failed read.
                skipped = max(skipped, int(round((t - last_t) * self.fps)) - 1)
            if skipped:
                self.unreadable += skipped
                self.holes.append((index, index + skipped - 1))
                log.info("%s: frames %d-%d unreadable, skipped", self.path, index,
                         index + skipped - 1)
                index += skipped
            failures = 0
            if not clock_ok:
                t = max(index / self.fps, last_t + 1.0 / self.fps)
            last_t = t
            yield index, t, frame
            index += 1
        if last_t == -math.inf:
            raise VideoTruncatedError(f"no decodable frame in video file: {self.path}")
        if self.frame_count is not None and index < self.frame_count - self.truncation_tolerance:
            raise VideoTruncatedError(
                f"video file truncated: {self.path} ended after {index} of "
                f"{self.frame_count} frames"
            )


#: Pixel formats (OpenCV's ``CAP_PROP_CODEC_PIXEL_FORMAT`` tags) whose first plane is an
#: 8-bit luma plane of the frame's size: planar and semi-planar YUV.
_LUMA_FIRST = frozenset(cv2.VideoWriter_fourcc(*tag) for tag in (
    "I420", "IYUV", "Y42B", "444P", "NV12", "NV21", "YV12", "J420", "J422", "J444"))

#: A luma look-up table is used only when it reproduces the first frame's grey within
#: this mean (and 99th percentile) absolute difference, grey levels.
LUMA_MAX_MEAN_ERROR = 1.0
LUMA_MAX_P99_ERROR = 3.0
#: The line is fitted on every ``LUMA_FIT_STEP``-th pixel of every ``LUMA_FIT_STEP``-th row
#: (a quarter of the pixels, plenty for a line's two unknowns, at a quarter of the fitting
#: work); the line is then checked on every pixel.
LUMA_FIT_STEP = 2
#: Fewer fitted pixels than this: no line is trusted (a frame of a few pixels; two
#: unknowns need many more points than two to tell a mapping from rounding noise).
LUMA_MIN_PIXELS = 16
#: A fitted luma spread (standard deviation, levels) under this is a flat frame: grey's
#: rounding to whole levels (up to half a level) is then no small part of the spread, so
#: the slope is not known (a flat first frame leaves the plain BGR-to-grey path in use).
LUMA_MIN_STD = 4.0
#: Slopes a luma-to-grey line can have: 1 (full range) or 255/219 (limited range, 16-235,
#: stretched), with margin; a slope outside half to double is no such conversion (another
#: plane, or another frame).
LUMA_MIN_SLOPE = 0.5
LUMA_MAX_SLOPE = 2.0


def _read_luma(cap: Any) -> tuple[bool, Any]:
    """``cap.read()`` of a capture switched to its raw first plane, OpenCV's warnings
    muted for the call: it warns (once it may) that it hands the planar frame over as one
    8-bit plane, which is what was asked for."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        return cap.read()
    finally:
        cv2.utils.logging.setLogLevel(level)


def luma_lut(luma: np.ndarray, grey: np.ndarray) -> np.ndarray | None:
    """The 256-entry uint8 look-up table taking a decoder's luma plane ``luma`` to the grey
    levels ``grey`` (``cv2.COLOR_BGR2GRAY`` of the same frame decoded to BGR): the least
    squares line through their pixels, rounded and clipped (limited-range luma, 16-235,
    is stretched to 0-255; full-range luma is kept). None when that line does not
    reproduce ``grey`` within ``LUMA_MAX_MEAN_ERROR`` / ``LUMA_MAX_P99_ERROR`` (not a
    luma plane, or a conversion no line explains), or the frame is flat (no slope; the
    ``LUMA_*`` constants above give each bound's reason)."""
    step = LUMA_FIT_STEP
    y = luma[::step, ::step].ravel().astype(np.float64)
    g = grey[::step, ::step].ravel().astype(np.float64)
    if y.size < LUMA_MIN_PIXELS or float(y.std()) < LUMA_MIN_STD:
        return None
    slope, offset = np.polyfit(y, g, 1)
    if not LUMA_MIN_SLOPE <= slope <= LUMA_MAX_SLOPE:
        return None
    lut = np.clip(np.round(slope * np.arange(256) + offset), 0, 255).astype(np.uint8)
    err = np.abs(cv2.LUT(luma, lut).astype(np.int16) - grey)
    if (float(err.mean()) > LUMA_MAX_MEAN_ERROR
            or float(np.percentile(err, 99)) > LUMA_MAX_P99_ERROR):
        return None
    return lut


def _open_capture(path: str, threads: int) -> Any:
    """An OpenCV capture of the file at ``path`` whose decoder runs ``threads`` threads
    where the backend takes that setting; a backend that refuses it opens the file with
    its own."""
    if threads > 0:
        cap = cv2.VideoCapture(path, cv2.CAP_ANY, [cv2.CAP_PROP_N_THREADS, threads])
        if cap.isOpened():
            return cap
        cap.release()
    return cv2.VideoCapture(path)


def _check_video_path(path: str) -> None:
    """Raise :class:`VideoOpenError` saying what ``path`` is when it cannot be a video."""
    if not os.path.lexists(path):
        raise VideoOpenError(f"no such video file: {path}")
    if not os.path.exists(path):
        raise VideoOpenError(f"broken symbolic link, no video behind it: {path}")
    if os.path.isdir(path):
        raise VideoOpenError(f"a directory, not a video file: {path}")
    if not os.path.isfile(path):
        raise VideoOpenError(f"not a regular file (a device or a pipe), not a video: {path}")
    if os.path.getsize(path) == 0:
        raise VideoOpenError(f"empty file, not a video: {path}")


def _mp4_hint(path: str) -> str:
    """For an MP4 that will not open: the likeliest cause when it was cut short."""
    if os.path.splitext(path)[1].lower() not in (".mp4", ".m4v", ".mov"):
        return ""
    return "; an MP4 cut short has lost its index and cannot be read at all"


class CameraSource(_CaptureSource):
    """A live camera (``cv2.VideoCapture(N)``); timestamps from the monotonic clock.

    A camera that stops delivering frames raises :class:`CameraLostError`; ``max_frames``
    bounds the stream (None: until the camera stops or the consumer breaks out).
    """

    def __init__(self, device: int = 0, width: int | None = None, height: int | None = None,
                 max_frames: int | None = None) -> None:
        self.device = int(device)
        self.max_frames = max_frames
        cap = cv2.VideoCapture(self.device)
        if not cap.isOpened():
            cap.release()
            raise VideoOpenError(f"cannot open camera {self.device}")
        if width:
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
        if height:
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self._cap: Any = cap
        self.fps = _sane_fps(cap.get(cv2.CAP_PROP_FPS))
        self.width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.frame_count: int | None = None

    def _closed_message(self) -> str:
        return f"camera {self.device} already closed"

    def _stream(self, cap: Any) -> Iterator[tuple[int, float, np.ndarray]]:
        t0 = time.monotonic()
        self.time_origin = time.time()  # the wall clock at t == 0
        index = 0
        for frame in _read_frames(cap, self.max_frames):
            yield index, time.monotonic() - t0, frame
            index += 1
        if self.max_frames is None or index < self.max_frames:
            raise CameraLostError(f"camera {self.device} stopped delivering frames "
                                  f"after {index} frames")


class FramesSource:
    """Frames already in memory (tests, simulators): arrays, or ``(index, t, frame)`` tuples.

    Bare arrays get ``t = index / fps``. The first frame fixes ``width``/``height``; a frame
    of another shape or a non-image raises :class:`VideoSourceError`.
    """

    time_origin: float = 0.0

    def __init__(self, frames: Iterable[Any], fps: float = DEFAULT_FPS,
                 frame_count: int | None = None) -> None:
        if not (math.isfinite(fps) and fps > 0):
            raise VideoSourceError(f"fps must be a positive number, got {fps!r}")
        self.fps = float(fps)
        self._frames = frames
        try:
            n = len(frames)  # type: ignore[arg-type]
        except TypeError:
            n = None
        self.frame_count = frame_count if frame_count is not None else n
        first = self._peek_shape(frames)
        self.height, self.width = first if first else (0, 0)

    @staticmethod
    def _peek_shape(frames: Iterable[Any]) -> tuple[int, int] | None:
        """Shape of the first frame when it can be seen without consuming an iterator."""
        if isinstance(frames, (list, tuple)) and frames:
            f = frames[0]
            f = f[2] if isinstance(f, tuple) else f
            if isinstance(f, np.ndarray) and f.ndim >= 2:
                return int(f.shape[0]), int(f.shape[1])
        return None

    def __enter__(self) -> FramesSource:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def __iter__(self) -> Iterator[tuple[int, float, np.ndarray]]:
        shape: tuple[int, ...] | None = None
        for i, item in enumerate(self._frames):
            if isinstance(item, tuple):
                if len(item) != 3:
                    raise VideoSourceError(f"frame {i}: expected (index, t, frame), got "
                                           f"a {len(item)}-tuple")
                index, t, frame = int(item[0]), float(item[1]), item[2]
            else:
                index, t, frame = i, i / self.fps, item
            if not isinstance(frame, np.ndarray) or frame.ndim not in (2, 3):
                raise VideoSourceError(f"frame {index}: not an image array")
            if shape is None:
                shape = frame.shape
                self.height, self.width = int(frame.shape[0]), int(frame.shape[1])
            elif frame.shape != shape:
                raise VideoSourceError(f"frame {index}: shape {frame.shape} differs from {shape}")
            yield index, t, frame


class ReplaySource:
    """A video file replayed like a live camera: looped ``loops`` times (None: for ever),
    paced in real time (``speed`` times faster; ``speed=0``: as fast as it can be read),
    for soak runs of live decoding without a camera.

    ``index`` and ``t`` run on across loops (a loop starts one frame period after the last
    frame of the one before; holes in the file stay holes). ``frame_count`` is None, as for
    a camera. When the consumer is slower than real time, no frame is dropped: the stream
    falls behind, and :attr:`late_max` says by how many seconds at most.
    """

    def __init__(self, path: str | os.PathLike[str], loops: int | None = None,
                 speed: float = 1.0) -> None:
        self.path = os.fspath(path)
        if loops is not None and loops < 1:
            raise VideoSourceError(f"replay: loops must be >= 1, got {loops}")
        if not (math.isfinite(speed) and speed >= 0):
            raise VideoSourceError(f"replay: speed must be a number >= 0, got {speed!r}")
        self.loops, self.speed = loops, float(speed)
        with FileSource(self.path) as probe:  # opens it once: a bad file fails here
            self.fps, self.width, self.height = probe.fps, probe.width, probe.height
        self.frame_count: int | None = None
        #: Loops begun so far, and the most the stream fell behind real time (s).
        self.loops_done = 0
        self.late_max = 0.0

    def __enter__(self) -> ReplaySource:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def __iter__(self) -> Iterator[tuple[int, float, np.ndarray]]:
        start = time.monotonic()
        base_index, base_t = 0, 0.0
        while self.loops is None or self.loops_done < self.loops:
            self.loops_done += 1
            last_index, last_t = -1, -1.0 / self.fps
            with FileSource(self.path) as src:
                for i, t, frame in src:
                    index, now = base_index + i, base_t + t
                    if self.speed > 0:
                        wait = start + now / self.speed - time.monotonic()
                        if wait > 0:
                            time.sleep(wait)
                        else:
                            self.late_max = max(self.late_max, -wait)
                    yield index, now, frame
                    last_index, last_t = i, t
            base_index += last_index + 1
            base_t += last_t + 1.0 / self.fps


def open_replay(target: str, **options: Any) -> ReplaySource:
    """``PATH`` or ``PATH?loops=N&speed=X`` (the ``replay://`` URL's rest) -> a
    :class:`ReplaySource`; keyword options override the query."""
    path, _, query = target.partition("?")
    args: dict[str, Any] = {}
    for item in filter(None, query.split("&")):
        key, _, value = item.partition("=")
        try:
            if key == "loops":
                args["loops"] = int(value)
            elif key == "speed":
                args["speed"] = float(value)
            else:
                raise VideoSourceError(f"replay: unknown option {key!r} (loops, speed)")
        except ValueError:
            raise VideoSourceError(f"replay: {key}={value!r} is not a number") from None
    return ReplaySource(path, **{**args, **options})


def open_source(url_or_path: str | int | os.PathLike[str], **options: Any) -> Any:
    """Open ``camera:N`` / ``camera://N`` / a bare integer, ``file:PATH`` / ``file://PATH``
    or a plain path. Raises :class:`VideoOpenError` when it cannot be opened."""
    if isinstance(url_or_path, int):
        return CameraSource(url_or_path, **options)
    text = os.fspath(url_or_path)
    scheme, sep, rest = text.partition(":")
    if sep and scheme == "camera":
        rest = rest.removeprefix("//")
        try:
            return CameraSource(int(rest), **options)
        except ValueError:
            raise VideoOpenError(f"camera URL needs a device number, got {text!r}") from None
    if sep and scheme == "file":
        return FileSource(rest.removeprefix("//"), **options)
    if text.isdigit():
        return CameraSource(int(text), **options)
    return FileSource(text, **options)
