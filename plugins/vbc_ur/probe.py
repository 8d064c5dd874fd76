"""Plain-socket exchanges with a UR controller, each bounded by a deadline (an I/O edge).

The ur_rtde client waits without a bound, holding the interpreter lock, when a controller
accepts its connection and then says nothing. So before the client is started, vbc asks the
controller the same first questions itself: the RTDE protocol-version handshake (port 30004)
and the dashboard server's greeting (29999, which ur_rtde's control interface also uses).
The other exchange is the last-resort stop: the dashboard's ``stop`` (it stops the running
program, which is ur_rtde's control script), sent when the client's process had to be killed
while it may have been commanding the arm. The packets themselves are built and read by the
sans-I/O :mod:`vbc_ur.rtde_protocol`.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable

from . import rtde_protocol as rp
from .actuator import URConnectionError

RTDE_PORT = 30004
DASHBOARD_PORT = 29999
#: What a UR dashboard server says first (e-Series and CB3 alike), up to the newline.
DASHBOARD_GREETING = "Connected: Universal Robots Dashboard Server"


def _connect(host: str, port: int, what: str, deadline: float, budget: float) -> socket.socket:
    left = max(deadline - time.monotonic(), 1e-3)
    try:
        return socket.create_connection((host, port), timeout=left)
    except TimeoutError:
        raise URConnectionError(
            f"cannot reach the UR controller at {host}:{port} ({what}) within {budget:g} s"
        ) from None
    except OSError as exc:
        raise URConnectionError(
            f"cannot connect to the UR controller at {host}:{port} ({what}): {exc.strerror or exc}"
        ) from None


def _read_until(sock: socket.socket, deadline: float, done: Callable[[bytes], bool]) -> bytes:
    """Bytes read until ``done(buf)``; ``TimeoutError`` at the deadline, ``EOFError`` if the
    peer closes first."""
    buf = b""
    while not done(buf):
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(4096)
        if not chunk:
            raise EOFError
        buf += chunk
    return buf


def _exchange(
    host: str,
    port: int,
    what: str,
    request: bytes,
    done: Callable[[bytes], bool],
    deadline: float,
    budget: float,
) -> bytes:
    """Connect, send ``request`` (may be empty), read until ``done``; one-line errors."""
    sock = _connect(host, port, what, deadline, budget)
    try:
        if request:
            sock.settimeout(max(deadline - time.monotonic(), 1e-3))
            sock.sendall(request)
        return _read_until(sock, deadline, done)
    except TimeoutError:
        raise URConnectionError(
            f"the UR controller at {host}:{port} ({what}) accepted the connection but did not"
            f" answer within {budget:g} s"
        ) from None
    except EOFError:
        raise URConnectionError(
            f"the UR controller at {host}:{port} ({what}) closed the connection without answering"
        ) from None
    except OSError as exc:
        raise URConnectionError(
            f"the UR controller at {host}:{port} ({what}): {exc.strerror or exc}"
        ) from None
    finally:
        sock.close()


def _first_line(buf: bytes) -> str:
    return buf.split(b"\n", 1)[0].decode(errors="replace").strip()


def probe_controller(host: str, timeout: float = 2.0) -> None:
    """Raise :class:`URConnectionError` (one line) unless, within ``timeout`` seconds in all,
    the RTDE server accepts protocol version 2 and the dashboard server greets."""
    deadline = time.monotonic() + timeout

    def version_answered(buf: bytes) -> bool:
        return any(t == rp.REQUEST_PROTOCOL_VERSION for t, _ in rp.split_packets(buf)[0])

    try:
        buf = _exchange(
            host,
            RTDE_PORT,
            "RTDE",
            rp.protocol_version_request(2),
            version_answered,
            deadline,
            timeout,
        )
        packets, _ = rp.split_packets(buf)
    except ValueError as exc:
        raise URConnectionError(f"{host}:{RTDE_PORT} does not speak RTDE ({exc})") from None
    answer = next(p for t, p in packets if t == rp.REQUEST_PROTOCOL_VERSION)
    if not rp.protocol_version_accepted(answer):
        raise URConnectionError(
            f"the UR controller at {host} refused RTDE protocol version 2 (PolyScope too old?)"
        )
    line = _first_line(
        _exchange(host, DASHBOARD_PORT, "dashboard", b"", lambda b: b"\n" in b, deadline, timeout)
    )
    if not line.startswith(DASHBOARD_GREETING):
        raise URConnectionError(
            f"{host}:{DASHBOARD_PORT} is not a UR dashboard server (it said {line[:60]!r})"
        )


def dashboard_stop(host: str, timeout: float = 0.3) -> str:
    """Send the dashboard's ``stop``; the controller's answer (``"Stopped"``), or raise
    :class:`URConnectionError`. Waits for the greeting first: the server reads commands only
    after it."""
    deadline = time.monotonic() + timeout
    sock = _connect(host, DASHBOARD_PORT, "dashboard", deadline, timeout)
    try:
        _read_until(sock, deadline, lambda b: b"\n" in b)
        sock.sendall(b"stop\n")
        return _first_line(_read_until(sock, deadline, lambda b: b"\n" in b))
    except (TimeoutError, EOFError, OSError) as exc:
        why = "no answer" if isinstance(exc, TimeoutError | EOFError) else str(exc)
        raise URConnectionError(
            f"dashboard stop to {host}:{DASHBOARD_PORT} failed: {why} within {timeout:g} s"
        ) from None
    finally:
        sock.close()
