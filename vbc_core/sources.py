"""Frame-source and sink targets -> the plugin that opens them (like pyserial's
``serial_for_url``).

``video.mp4`` or ``file://video.mp4`` -> the ``file`` source; ``camera:0`` or ``0`` -> the
``camera`` source; ``SCHEME://REST`` -> whichever plugin registered ``SCHEME``; a plain path a
source claims (``FrameSourceSpec.claims``: a bag directory, say) -> that source. Sinks: a
``SCHEME://REST`` target -> that scheme's sink, a plain path -> the caller's default scheme.
"""

from __future__ import annotations

import re
from typing import Any

from .interfaces import EventSink, FrameSink, FrameSource
from .plugins import PluginManager, get_plugin_manager

_URL = re.compile(r"^(?P<scheme>[a-z][a-z0-9+.-]*)://(?P<rest>.*)$")
_CAMERA = re.compile(r"^camera:(?P<index>\d+)$")


def split_source(target: str | int, pm: PluginManager | None = None) -> tuple[str, Any]:
    """(scheme, argument) for a frame-source target (``pm``: to ask sources' ``claims``)."""
    if isinstance(target, int):
        return "camera", target
    text = str(target)
    m = _CAMERA.match(text)
    if m:
        return "camera", int(m.group("index"))
    m = _URL.match(text)
    if m:
        return m.group("scheme"), m.group("rest")
    if pm is not None:
        for scheme, spec in pm.frame_sources().items():
            if spec.claims is not None and spec.claims(text):
                return scheme, text
    return "file", text


def open_frames(target: str | int, pm: PluginManager | None = None, **options: Any
                ) -> FrameSource:
    pm = pm or get_plugin_manager()
    scheme, arg = split_source(target, pm)
    spec = pm.frame_source(scheme)
    return spec.open(arg, **options)


def _split_sink(target: str, default_scheme: str) -> tuple[str, str]:
    m = _URL.match(str(target))
    return (m.group("scheme"), m.group("rest")) if m else (default_scheme, str(target))


def open_frame_sink(target: str, pm: PluginManager | None = None, *,
                    default_scheme: str = "file", **options: Any) -> FrameSink:
    """A frame sink for ``target`` (options: ``fps``, ``size``, ``time_origin``, ...)."""
    scheme, arg = _split_sink(target, default_scheme)
    return (pm or get_plugin_manager()).frame_sink(scheme).open(arg, **options)


def open_event_sink(target: str, pm: PluginManager | None = None, *,
                    default_scheme: str, **options: Any) -> EventSink:
    """An event sink for ``target`` (options: ``time_origin``, ...)."""
    scheme, arg = _split_sink(target, default_scheme)
    return (pm or get_plugin_manager()).event_sink(scheme).open(arg, **options)
