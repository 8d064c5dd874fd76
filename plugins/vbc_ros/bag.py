"""ROS bags in and out, through ``rosbags`` (pure Python; no ROS installation needed).

* :class:`BagSource` — the frames of one image topic (``sensor_msgs/Image`` or
  ``sensor_msgs/CompressedImage``) of a ROS 2 bag (sqlite3 or mcap) or a ROS 1 bag. Frame
  times are the messages' **header stamps** (when the camera took the frame), not the times
  the recorder received them; ``t`` counts from the first frame's stamp, which is the
  source's ``time_origin`` (epoch seconds). A message with an unset stamp (0) falls back to
  its receive time; a frame whose time does not increase is skipped (both logged).
* :class:`BagFrameSink` — frames written as an image topic (``vbc simulate --out-bag``).
* :class:`BagEventSink` — decoded parse events written as ``std_msgs/String`` messages on
  ``/vbc/events``, one JSON line each (the ``vbc decode --json`` line), stamped with the
  event's time on the camera's clock (``time_origin + t``), so that ``ros2 bag play`` of both
  bags replays the events next to the camera.

Bags are written as ROS 2 bags (rosbag2 metadata version 8), sqlite3 by default, mcap on
request; an existing path is never overwritten.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self

import numpy as np

from vbc_core.report import event_to_json

from .images import ImageError, bgr_to_compressed, bgr_to_image_fields, compressed_to_bgr
from .images import image_to_bgr as _image_to_bgr

log = logging.getLogger(__name__)

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
STRING = "std_msgs/msg/String"
#: ROS 1 spells message types without ``/msg/``.
_ROS1 = {"sensor_msgs/Image": IMAGE, "sensor_msgs/CompressedImage": COMPRESSED}
#: Where ``vbc decode --out-bag`` puts the decoded events.
EVENTS_TOPIC = "/vbc/events"
#: Where ``vbc simulate --out-bag`` puts the frames.
IMAGE_TOPIC = "/camera/image_raw"
STORAGES = ("sqlite3", "mcap")
#: Frames read at opening to learn the frame size and rate.
_PEEK = 31
DEFAULT_FPS = 30.0


class BagError(RuntimeError):
    """A bag that cannot be read or written (missing, no image topic, exists already)."""


def _typestore() -> Any:
    # The message definitions vbc uses (Image, CompressedImage, String, Header) are the same
    # in every ROS 2 distribution; Humble's store also reads what later ones recorded.
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def is_bag(path: str) -> bool:
    """Whether ``path`` looks like a bag: a folder holding ``metadata.yaml``, or an ``.mcap``,
    ``.db3`` or (ROS 1) ``.bag`` file."""
    p = Path(path)
    if p.is_dir():
        return (p / "metadata.yaml").is_file()
    return p.suffix.lower() in (".mcap", ".db3", ".bag") and p.is_file()


def _stamp_ns(msg: Any) -> int | None:
    """The header stamp in integer nanoseconds (None: no header, or the stamp is unset)."""
    stamp = getattr(getattr(msg, "header", None), "stamp", None)
    if stamp is None:
        return None
    sec = int(getattr(stamp, "sec", getattr(stamp, "secs", 0)))
    nsec = int(getattr(stamp, "nanosec", getattr(stamp, "nsecs", 0)))
    return sec * 10**9 + nsec if (sec or nsec) else None


def frame_of(msg: Any, msgtype: str) -> np.ndarray:
    """The BGR frame of a deserialised image message."""
    if _ROS1.get(msgtype, msgtype) == COMPRESSED:
        return compressed_to_bgr(msg.format, msg.data)
    return _image_to_bgr(msg.height, msg.width, msg.encoding, msg.step, msg.data,
                         bool(msg.is_bigendian))


class BagSource:
    """The frames of one image topic of a bag: ``for index, t, frame in source``.

    ``topic`` None: the bag's only image topic (several: :class:`BagError` listing them).
    """

    def __init__(self, path: str | Path, topic: str | None = None) -> None:
        from rosbags.highlevel import AnyReader

        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"no bag at {self.path}")
        try:
            self._reader: Any = AnyReader([self.path], default_typestore=_typestore())
            self._reader.open()
        except Exception as exc:  # rosbags raises its own error types, and OSError
            raise BagError(f"cannot read the bag {self.path}: {exc}") from None
        try:
            self._pick(topic)
            self._peek()
        except BaseException:
            self.close()
            raise

    def _pick(self, topic: str | None) -> None:
        images = [c for c in self._reader.connections if _ROS1.get(c.msgtype, c.msgtype)
                  in (IMAGE, COMPRESSED)]
        topics = sorted({c.topic for c in images})
        if topic is None:
            if len(topics) != 1:
                raise BagError(f"{self.path}: " + (
                    f"several image topics, give --topic ({', '.join(topics)})" if topics
                    else "no sensor_msgs/Image or CompressedImage topic"))
            topic = topics[0]
        self.topic = topic
        self._connections = [c for c in images if c.topic == topic]
        if not self._connections:
            others = sorted({f"{c.topic} ({c.msgtype})" for c in self._reader.connections})
            raise BagError(f"{self.path}: no image topic {topic!r} "
                           f"(topics: {', '.join(others) or 'none'})")
        self.msgtype = _ROS1.get(self._connections[0].msgtype, self._connections[0].msgtype)
        self.frame_count: int | None = sum(c.msgcount for c in self._connections) or None

    def _peek(self) -> None:
        """Frame size from the first frame, frame rate from the first stamps, and the clock."""
        stamps: list[int] = []
        self.width = self.height = 0
        for msg, when in self._messages(limit=_PEEK):
            if not stamps:
                frame = frame_of(msg, self.msgtype)
                self.height, self.width = frame.shape[:2]
            stamps.append(when)
        if not stamps:
            raise BagError(f"{self.path}: the topic {self.topic} holds no message")
        self._origin_ns = stamps[0]
        self.time_origin = stamps[0] * 1e-9
        steps = np.diff(np.asarray(stamps, np.int64))
        steps = steps[steps > 0]
        self.fps = float(1e9 / np.median(steps)) if steps.size else DEFAULT_FPS
        if not (math.isfinite(self.fps) and 0.1 <= self.fps <= 1000.0):
            self.fps = DEFAULT_FPS

    def _messages(self, limit: int | None = None) -> Iterator[tuple[Any, int]]:
        """(message, its time in epoch nanoseconds: header stamp, else receive time)."""
        n = 0
        warned = False
        stream = self._reader.messages(connections=self._connections)
        while True:
            try:
                conn, received_ns, raw = next(stream)
            except StopIteration:
                return
            except Exception as exc:  # a bag damaged past this point: keep what was read
                raise BagError(f"{self.path}: reading {self.topic} stopped after {n} "
                               f"messages: {exc}") from None
            try:
                msg = self._reader.deserialize(raw, conn.msgtype)
            except Exception as exc:
                log.warning("%s: message %d of %s cannot be read (%s): skipped", self.path, n,
                            self.topic, exc)
                continue
            when = _stamp_ns(msg)
            if when is None:
                if not warned:
                    log.warning("%s: %s has messages without header stamps: their receive "
                                "times are used", self.path, self.topic)
                    warned = True
                when = int(received_ns)
            yield msg, when
            n += 1
            if limit is not None and n >= limit:
                return

    def __iter__(self) -> Iterator[tuple[int, float, np.ndarray]]:
        if self._reader is None:
            raise BagError(f"{self.path} already closed")
        index = 0
        last: float | None = None
        dropped = 0
        for msg, when in self._messages():
            t = (when - self._origin_ns) * 1e-9
            if last is not None and t <= last:
                dropped += 1
                log.warning("%s: frame at %.6f s does not come after %.6f s: skipped",
                            self.topic, t, last)
                continue
            try:
                frame = frame_of(msg, self.msgtype)
            except ImageError as exc:
                dropped += 1
                log.warning("%s: frame %d skipped: %s", self.topic, index, exc)
                continue
            last = t
            yield index, t, frame
            index += 1
        if dropped:
            log.warning("%s: %d of %d frames skipped", self.topic, dropped, index + dropped)

    def close(self) -> None:
        reader, self._reader = getattr(self, "_reader", None), None
        if reader is not None:
            reader.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def parse_target(target: str) -> tuple[Path, dict[str, str]]:
    """``OUT?key=value&...`` -> (OUT, options): the sinks' options ride on the target."""
    path, _, query = str(target).partition("?")
    options = {}
    for part in filter(None, query.split("&")):
        key, sep, value = part.partition("=")
        if not sep:
            raise BagError(f"bag option {part!r} needs a value (key=value)")
        options[key] = value
    return Path(path), options


class _BagWriter:
    """A rosbag2 writer for one topic, refusing to overwrite anything."""

    def __init__(self, path: Path, topic: str, msgtype: str, storage: str) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        if storage not in STORAGES:
            raise BagError(f"unknown bag storage {storage!r} (known: {', '.join(STORAGES)})")
        if path.exists():
            raise BagError(f"{path} exists already: remove it or choose another bag name")
        if not path.parent.is_dir():
            raise BagError(f"output folder {path.parent} does not exist")
        self.path, self.topic = path, topic
        self._store = _typestore()
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer: Any = Writer(path, version=8, storage_plugin=plugin)
        try:
            self._writer.open()
            self._conn = self._writer.add_connection(topic, msgtype, typestore=self._store)
        except Exception as exc:
            raise BagError(f"cannot write the bag {path}: {exc}") from None
        self._msgtype = msgtype
        self.count = 0

    def _write(self, msg: Any, stamp_ns: int) -> None:
        if self._writer is None:
            raise BagError(f"{self.path} already closed")
        try:
            self._writer.write(self._conn, stamp_ns,
                               self._store.serialize_cdr(msg, self._msgtype))
        except Exception as exc:  # rosbags' WriterError, a full disk...
            raise BagError(f"cannot write to the bag {self.path}: {exc}") from None
        self.count += 1

    def _header(self, stamp_ns: int, frame_id: str) -> Any:
        types = self._store.types
        stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9,
                                                     nanosec=stamp_ns % 10**9)
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def close(self) -> None:
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.close()  # writes metadata.yaml: only then is the bag playable
            except Exception as exc:
                raise BagError(f"cannot finish the bag {self.path}: {exc}") from None
            log.info("wrote %d messages on %s to %s", self.count, self.topic, self.path)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


class BagFrameSink(_BagWriter):
    """Frames as ``sensor_msgs/Image`` (``format="raw"``, ``encoding`` bgr8/rgb8/mono8) or
    ``sensor_msgs/CompressedImage`` (``format`` jpeg/png) on ``topic``, each stamped
    ``time_origin + t`` in its header and as its receive time. ``time_origin`` None: the
    wall clock when the sink opens (a simulated session "recorded now")."""

    def __init__(self, path: Path, *, topic: str = IMAGE_TOPIC, format: str = "raw",
                 encoding: str = "bgr8", frame_id: str = "camera", storage: str = "sqlite3",
                 time_origin: float | None = None, quality: int = 95) -> None:
        if format not in ("raw", "jpeg", "png"):
            raise BagError(f"unknown image format {format!r} (raw, jpeg or png)")
        self.format, self.encoding, self.frame_id = format, encoding, frame_id
        self.quality = int(quality)
        self.time_origin = time.time() if time_origin is None else float(time_origin)
        super().__init__(path, topic, IMAGE if format == "raw" else COMPRESSED, storage)

    def write(self, frame: np.ndarray, t: float) -> None:
        stamp = _ns(self.time_origin + float(t))
        header = self._header(stamp, self.frame_id)
        types = self._store.types
        if self.format == "raw":
            msg = types[IMAGE](header=header, **bgr_to_image_fields(frame, self.encoding))
        else:
            fmt, data = bgr_to_compressed(frame, self.format, self.quality)
            msg = types[COMPRESSED](header=header, format=fmt, data=data)
        self._write(msg, stamp)


class BagEventSink(_BagWriter):
    """Parse events as ``std_msgs/String`` JSON lines on ``topic`` (``/vbc/events``), each
    written at ``time_origin + event t``: the frame time the event was decoded at."""

    def __init__(self, path: Path, *, topic: str = EVENTS_TOPIC, storage: str = "sqlite3",
                 time_origin: float = 0.0) -> None:
        self.time_origin = float(time_origin)
        super().__init__(path, topic, STRING, storage)

    def write(self, event: Any) -> None:
        data = event_to_json(event)
        t = data.get("t")
        stamp = _ns(self.time_origin + (float(t) if t is not None else 0.0))
        self._write(self._store.types[STRING](data=json.dumps(data)), stamp)


def read_events(path: str | Path, topic: str = EVENTS_TOPIC) -> list[tuple[int, dict]]:
    """(receive time ns, event) of every event a :class:`BagEventSink` wrote, in bag order."""
    from rosbags.highlevel import AnyReader

    with AnyReader([Path(path)], default_typestore=_typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(ns, json.loads(reader.deserialize(raw, c.msgtype).data))
                for c, ns, raw in reader.messages(connections=conns)]
