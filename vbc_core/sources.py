"""Frame-source URLs -> the plugin that opens them (like pyserial's ``serial_for_url``).

``video.mp4`` or ``file://video.mp4`` -> the ``file`` source; ``camera:0`` or ``0`` -> the
``camera`` source; ``SCHEME://REST`` -> whichever plugin registered ``SCHEME``.
"""

from __future__ import annotations

import re
from typing import Any

from .interfaces import FrameSource
from .plugins import PluginManager, get_plugin_manager

_URL = re.compile(r"^(?P<scheme>[a-z][a-z0-9+.-]*)://(?P<rest>.*)$")
_CAMERA = re.compile(r"^camera:(?P<index>\d+)$")


def split_source(target: str | int) -> tuple[str, Any]:
    """(scheme, argument) for a frame-source target."""
    if isinstance(target, int):
        return "camera", target
    text = str(target)
    m = _CAMERA.match(text)
    if m:
        return "camera", int(m.group("index"))
    m = _URL.match(text)
    if m:
        return m.group("scheme"), m.group("rest")
    return "file", text


def open_frames(target: str | int, pm: PluginManager | None = None, **options: Any
                ) -> FrameSource:
    scheme, arg = split_source(target)
    spec = (pm or get_plugin_manager()).frame_source(scheme)
    return spec.open(arg, **options)
