"""ROS image messages <-> BGR frames: pure conversions, no bag and no ROS needed.

Decoders take BGR ``uint8`` frames (``H x W x 3``), so every supported encoding is turned into
that: ``bgr8``, ``rgb8``, ``bgra8``, ``rgba8``, ``mono8``, ``mono16`` (scaled to 8 bits by its
high byte), ``yuv422`` (UYVY, as ROS names it), ``yuv422_yuy2`` / ``yuyv`` (YUYV); and
``sensor_msgs/CompressedImage`` in JPEG or PNG. Anything else raises :class:`ImageError`
naming the encoding.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np


class ImageError(ValueError):
    """An image message vbc cannot turn into a frame (encoding, size, corrupt data)."""


#: encoding -> (channels, bytes per channel)
_LAYOUT: dict[str, tuple[int, int]] = {
    "bgr8": (3, 1), "rgb8": (3, 1), "bgra8": (4, 1), "rgba8": (4, 1), "mono8": (1, 1),
    "8uc1": (1, 1), "8uc3": (3, 1), "mono16": (1, 2), "16uc1": (1, 2),
    "yuv422": (2, 1), "uyvy": (2, 1), "yuv422_yuy2": (2, 1), "yuyv": (2, 1),
}
_TO_BGR = {
    "rgb8": cv2.COLOR_RGB2BGR, "bgra8": cv2.COLOR_BGRA2BGR, "rgba8": cv2.COLOR_RGBA2BGR,
    "mono8": cv2.COLOR_GRAY2BGR, "8uc1": cv2.COLOR_GRAY2BGR, "mono16": cv2.COLOR_GRAY2BGR,
    "16uc1": cv2.COLOR_GRAY2BGR, "yuv422": cv2.COLOR_YUV2BGR_UYVY,
    "uyvy": cv2.COLOR_YUV2BGR_UYVY, "yuv422_yuy2": cv2.COLOR_YUV2BGR_YUY2,
    "yuyv": cv2.COLOR_YUV2BGR_YUY2,
}

#: Encodings :func:`image_to_bgr` reads (``vbc plugins`` / docs/ros.md list them).
ENCODINGS: tuple[str, ...] = ("bgr8", "rgb8", "bgra8", "rgba8", "mono8", "mono16", "yuv422",
                              "yuv422_yuy2")


def image_to_bgr(height: int, width: int, encoding: str, step: int, data: Any,
                 is_bigendian: bool = False) -> np.ndarray:
    """The BGR ``uint8`` frame of a ``sensor_msgs/Image`` (its fields, as in the message).

    ``step`` is the row length in bytes (rows may be padded beyond ``width`` pixels).
    """
    enc = str(encoding).lower()
    if enc not in _LAYOUT:
        raise ImageError(f"unsupported image encoding {encoding!r} "
                         f"(supported: {', '.join(ENCODINGS)})")
    channels, depth = _LAYOUT[enc]
    height, width, step = int(height), int(width), int(step)
    row = width * channels * depth
    buf = np.frombuffer(memoryview(data).cast("B") if not isinstance(data, np.ndarray)
                        else data.astype(np.uint8, copy=False).reshape(-1), np.uint8)
    if height <= 0 or width <= 0 or step < row or buf.size < step * (height - 1) + row:
        raise ImageError(f"image message of {buf.size} bytes does not hold {width}x{height} "
                         f"{encoding} (step {step})")
    rows = np.lib.stride_tricks.as_strided(buf, (height, row), (step, 1))
    if depth == 2:
        dtype = np.dtype(">u2" if is_bigendian else "<u2")
        pixels = np.ascontiguousarray(rows).view(dtype).reshape(height, width)
        pixels = (pixels >> 8).astype(np.uint8)  # the high byte: 16 bits shown in 8
    else:
        pixels = np.ascontiguousarray(rows).reshape(height, width, channels)
        if channels == 1:
            pixels = pixels[:, :, 0]
    code = _TO_BGR.get(enc)
    return np.ascontiguousarray(pixels) if code is None else cv2.cvtColor(pixels, code)


def compressed_to_bgr(fmt: str, data: Any) -> np.ndarray:
    """The BGR ``uint8`` frame of a ``sensor_msgs/CompressedImage`` (JPEG or PNG)."""
    kind = str(fmt).lower()
    if "jpeg" not in kind and "jpg" not in kind and "png" not in kind:
        raise ImageError(f"unsupported compressed image format {fmt!r} (jpeg or png)")
    raw = np.frombuffer(bytes(data), np.uint8)
    frame = cv2.imdecode(raw, cv2.IMREAD_COLOR) if raw.size else None
    if frame is None:
        raise ImageError(f"corrupt {fmt} image ({raw.size} bytes)")
    return frame


def bgr_to_image_fields(frame: np.ndarray, encoding: str = "bgr8") -> dict[str, Any]:
    """The ``sensor_msgs/Image`` fields (but the header) of a BGR frame, as ``bgr8``,
    ``rgb8`` or ``mono8``."""
    frame = _bgr(frame)
    if encoding == "bgr8":
        pixels = frame
    elif encoding == "rgb8":
        pixels = cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
    elif encoding == "mono8":
        pixels = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    else:
        raise ImageError(f"cannot write images as {encoding!r} (bgr8, rgb8 or mono8)")
    h, w = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    return {"height": h, "width": w, "encoding": encoding, "is_bigendian": 0,
            "step": w * channels, "data": np.ascontiguousarray(pixels).reshape(-1)}


def bgr_to_compressed(frame: np.ndarray, fmt: str = "jpeg", quality: int = 95
                      ) -> tuple[str, np.ndarray]:
    """(format, data) of a ``sensor_msgs/CompressedImage`` holding a BGR frame."""
    if fmt not in ("jpeg", "png"):
        raise ImageError(f"cannot compress images as {fmt!r} (jpeg or png)")
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)] if fmt == "jpeg" else []
    ok, data = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", _bgr(frame), params)
    if not ok:
        raise ImageError(f"OpenCV could not encode a {fmt} image")
    return fmt, data.reshape(-1)


def _bgr(frame: np.ndarray) -> np.ndarray:
    frame = np.asarray(frame)
    if frame.dtype != np.uint8:
        raise ImageError(f"frames to write must be uint8, got {frame.dtype}")
    if frame.ndim == 2:
        return cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    if frame.ndim != 3 or frame.shape[2] != 3:
        raise ImageError(f"frames to write must be BGR (H x W x 3), got shape {frame.shape}")
    return frame
