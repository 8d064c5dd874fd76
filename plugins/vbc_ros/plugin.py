"""Registers the ``bag`` frame source and the ``bag`` frame and event sinks (``rosbags``).

Without ``rosbags`` installed the plugin still loads and registers nothing, so ``vbc plugins``
and every other command keep working; ``vbc decode BAG`` then says the ``bag`` source is
missing, and ``vbc plugins`` tells why.
"""

from __future__ import annotations

import importlib.util
import logging
from inspect import signature
from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import EventSinkSpec, FrameSinkSpec, FrameSourceSpec

log = logging.getLogger(__name__)

HAVE_ROSBAGS = importlib.util.find_spec("rosbags") is not None
_MISSING = "install the ros extra (pip install 'vbc[ros]') for ROS bags"


def _options(cls: Any, given: dict[str, Any]) -> dict[str, Any]:
    """``given`` checked against ``cls``'s keyword arguments (a bad key: one clear error)."""
    from .bag import BagError

    known = [p for p in signature(cls.__init__).parameters if p not in ("self", "path")]
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise BagError(f"unknown bag option(s) {', '.join(unknown)} (known: {', '.join(known)})")
    return given


def open_source(path: str, topic: str | None = None) -> Any:
    from .bag import BagSource

    return BagSource(path, topic=topic)


def claims(path: str) -> bool:
    from .bag import is_bag

    return is_bag(path)


def open_frame_sink(target: str, fps: float | None = None, size: Any = None,
                    time_origin: float | None = None, **options: Any) -> Any:
    """``OUT[?topic=/cam&format=raw|jpeg|png&encoding=bgr8&storage=sqlite3|mcap]``; ``fps``
    and ``size`` are not needed (each frame carries its stamp and size)."""
    from .bag import BagFrameSink, parse_target

    path, query = parse_target(target)
    given = {**query, **options}
    if time_origin is not None:
        given["time_origin"] = time_origin
    return BagFrameSink(path, **_options(BagFrameSink, given))


def open_event_sink(target: str, time_origin: float = 0.0, **options: Any) -> Any:
    """``OUT[?topic=/vbc/events&storage=sqlite3|mcap]``."""
    from .bag import BagEventSink, parse_target

    path, query = parse_target(target)
    given = {**query, **options, "time_origin": time_origin}
    return BagEventSink(path, **_options(BagEventSink, given))


@hookimpl
def vbc_frame_sources() -> list[FrameSourceSpec]:
    if not HAVE_ROSBAGS:
        log.info("vbc_ros: %s", _MISSING)
        return []
    return [FrameSourceSpec(scheme="bag", description="an image topic of a ROS 2 bag (sqlite3 "
                            "or mcap) or ROS 1 bag; times from the header stamps (--topic)",
                            open=open_source, claims=claims)]


@hookimpl
def vbc_frame_sinks() -> list[FrameSinkSpec]:
    if not HAVE_ROSBAGS:
        return []
    return [FrameSinkSpec(scheme="bag", description="a ROS 2 bag of sensor_msgs/Image (or "
                          "CompressedImage) with header stamps", open=open_frame_sink)]


@hookimpl
def vbc_event_sinks() -> list[EventSinkSpec]:
    if not HAVE_ROSBAGS:
        return []
    return [EventSinkSpec(scheme="bag", description="a ROS 2 bag of the decoded events, "
                          "std_msgs/String JSON lines on /vbc/events", open=open_event_sink)]
