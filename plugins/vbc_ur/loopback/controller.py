"""A fake UR e-Series controller on 127.0.0.1 for protocol-contract tests of the real client.

It speaks enough of the controller's interfaces for ``ur_rtde`` to run a whole session:

* RTDE on 30004 (protocol version, controller version, output/input recipe setup, start/pause,
  data packages at the requested frequency, several clients at once);
* the dashboard server on 29999 (line protocol: robot/safety/program state, stop, play, ...);
* the script ports 30002/30003: a received script "runs" by emulating the register handshake
  of ur_rtde's control script (``input_int_register_0`` carries the command, the script answers
  on ``output_int_register_0``: 1 ready, 2 done) and the commands a vbc session uses (servoL,
  servoStop, moveL, stopL/stopJ, watchdog, stop script and a few queries);
* simulated kinematics (the TCP follows commands, joints from the UR5e analytic IK), and fault
  injection: a protective stop or the controller dying mid-session.

These are protocol tests, not motion validation: the motion model is deliberately simple.
"""

from __future__ import annotations

import logging
import re
import select
import socket
import struct
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import kinematics as kin
from .. import rtde_protocol as rp
from ..window import DEFAULT_WINDOW_POSE, matrix_to_pose, pose_to_matrix

log = logging.getLogger(__name__)

# Runtime states, robot and safety modes as the controller reports them.
RUNTIME_STOPPED, RUNTIME_PLAYING = 1, 2
ROBOT_MODE_RUNNING = 7
SAFETY_NORMAL, SAFETY_PROTECTIVE_STOP = 1, 3

# ur_rtde control-script commands the emulated script understands.
CMD_NONE = 0
CMD_MOVEJ, CMD_MOVEL = 1, 3
CMD_SPEED_STOP, CMD_SERVO_STOP = 15, 16
CMD_SERVOL = 24
CMD_PROTECTIVE_STOP = 31
CMD_STOPL, CMD_STOPJ = 33, 34
CMD_SET_WATCHDOG = 35
CMD_GET_TCP_OFFSET = 40
CMD_FK_DEFAULT = 43
CMD_MOVE_PATH = 45
CMD_IS_STEADY = 47
CMD_STOP_SCRIPT = 255
#: Commands the script executes every cycle without the done/ready handshake.
REALTIME_CMDS = {6, 9, 10, 11, 24, 25, 26, 27, 38, 58, 66, 67, 68, 69, 70, 71}


#: A ``movel`` line that ur_rtde injects into its script for ``moveL(path)``.
_MOVEL_LINE = re.compile(
    r"movel\(p\[([^\]]+)\],\s*a=([-+.\deE]+),\s*v=([-+.\deE]+),\s*r=([-+.\deE]+)\)"
)


class LoopbackError(RuntimeError):
    """The loopback controller could not start (usually: a port is still in use)."""


@dataclass
class Ports:
    rtde: int = 30004
    dashboard: int = 29999
    script: tuple[int, ...] = (30002, 30003)


@dataclass
class _RTDEClient:
    sock: socket.socket
    addr: tuple
    output_names: list[str] = field(default_factory=list)
    output_types: list[str] = field(default_factory=list)
    output_struct: struct.Struct | None = None
    output_id: int = 0
    period: float = 0.002
    next_send: float = 0.0
    inputs: dict[int, tuple[list[str], struct.Struct, list[str]]] = field(default_factory=dict)
    started: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)


class LoopbackController:
    """Start with ``with LoopbackController() as ctl:``; every thread and port is released on exit.

    Observations for tests: ``commands`` (every script command seen, with the session clock),
    ``servo_targets`` (servoL poses), ``scripts`` (uploaded script texts), ``dashboard_log``.
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        ports: Ports | None = None,
        version: tuple[int, int, int, int] = (5, 15, 0, 0),
        q_init: Sequence[float] | None = None,
        tick: float = 0.002,
        watchdog_scale: float = 1.0,
    ) -> None:
        """``watchdog_scale`` stretches the watchdog period the client sets (1: as a real
        controller keeps it); tests that are not about the watchdog stretch it, since a loaded
        test host stalls the client's servo loop longer than its 100 ms."""
        self.host = host
        self.watchdog_scale = float(watchdog_scale)
        self.ports = ports or Ports()
        self.version = version
        self.tick = tick
        if q_init is None:  # at the default window centre, shoulder-up branch
            q_init = kin.inverse(pose_to_matrix(DEFAULT_WINDOW_POSE))[0]
        q0 = np.asarray(q_init, dtype=float)
        self._lock = threading.RLock()
        self.q = q0.copy()
        self.tcp = matrix_to_pose(kin.forward(q0))
        self.tcp_speed = np.zeros(6)
        self.target_tcp = self.tcp.copy()
        self.in_int = [0] * 48
        self.in_double = [0.0] * 48
        self.out_int = [0] * 48
        self.out_double = [0.0] * 48
        self.runtime_state = RUNTIME_STOPPED
        self.safety_mode = SAFETY_NORMAL
        self.t0 = time.monotonic()
        self.commands: list[tuple[float, int]] = []
        self.servo_targets: list[tuple[float, np.ndarray]] = []
        self.scripts: list[str] = []
        self.dashboard_log: list[str] = []
        self.events: list[str] = []
        self._mode = "idle"  # idle | servo | movel | path
        self._path: list[tuple[np.ndarray, float]] = []  # injected moveL(path): (pose, v)
        self._path_index = 0
        self._path_async = False
        self._async_count = 0
        self._async_op = 0
        self._move_speed = 0.25
        self._executing = False
        self._reg_offset = 0
        self._watchdog_period: float | None = None
        self._last_cmd_input = time.monotonic()
        self._listeners: list[socket.socket] = []
        self._clients: list[_RTDEClient] = []
        self._other_socks: list[socket.socket] = []
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()
        self._frozen = threading.Event()

    # -- lifecycle -----------------------------------------------------------------------------

    def __enter__(self) -> LoopbackController:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        try:
            for port, handler in [
                (self.ports.rtde, self._serve_rtde),
                (self.ports.dashboard, self._serve_dashboard),
                *[(p, self._serve_script) for p in self.ports.script],
            ]:
                s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.bind((self.host, port))
                s.listen(8)
                self._listeners.append(s)
                self._spawn(self._accept_loop, s, handler)
        except OSError as exc:
            self.stop()
            raise LoopbackError(f"loopback controller cannot listen: {exc}") from exc
        self._spawn(self._sim_loop)

    def stop(self) -> None:
        """Stop every thread and close every socket (idempotent)."""
        self._stop.set()
        self._close_all()
        for th in self._threads:
            if th is not threading.current_thread():
                th.join(timeout=2.0)
        self._threads.clear()

    def _spawn(self, fn, *args) -> None:  # noqa: ANN001
        th = threading.Thread(target=fn, args=args, daemon=True, name=f"loopback-{fn.__name__}")
        self._threads.append(th)
        th.start()

    def _close_all(self) -> None:
        for s in self._listeners + [c.sock for c in self._clients] + self._other_socks:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
        self._listeners.clear()
        self._clients.clear()
        self._other_socks.clear()

    # -- fault injection -----------------------------------------------------------------------

    def inject_protective_stop(self) -> None:
        """What a collision does: motion halts, the program stops, safety mode PROTECTIVE_STOP."""
        with self._lock:
            self.safety_mode = SAFETY_PROTECTIVE_STOP
            self._halt("protective stop")
            self.runtime_state = RUNTIME_STOPPED

    def die(self) -> None:
        """The controller vanishes: every connection is reset, nothing answers any more."""
        self.events.append(f"{self.now():.3f} died")
        self._stop.set()
        self._close_all()

    def freeze(self) -> None:
        """The controller hangs: connections stay open but nothing is sent or answered."""
        self.events.append(f"{self.now():.3f} frozen")
        self._frozen.set()

    def now(self) -> float:
        return time.monotonic() - self.t0

    # -- accept loops --------------------------------------------------------------------------

    def _accept_loop(self, listener: socket.socket, handler) -> None:  # noqa: ANN001
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([listener], [], [], 0.05)
                if not r:
                    continue
                conn, addr = listener.accept()
            except (OSError, ValueError):
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._spawn(handler, conn, addr)

    def _recv_exact(self, sock: socket.socket, n: int) -> bytes | None:
        buf = b""
        while len(buf) < n and not self._stop.is_set():
            try:
                r, _, _ = select.select([sock], [], [], 0.05)
                if not r:
                    continue
                chunk = sock.recv(n - len(buf))
            except (OSError, ValueError):
                return None
            if not chunk:
                return None
            buf += chunk
        return buf if len(buf) == n else None

    # -- RTDE ----------------------------------------------------------------------------------

    def _serve_rtde(self, sock: socket.socket, addr: tuple) -> None:
        client = _RTDEClient(sock, addr)
        with self._lock:
            self._clients.append(client)
        next_input_id = 1
        while not self._stop.is_set():
            head = self._recv_exact(sock, rp.HEADER.size)
            if head is None:
                break
            size, ptype = rp.HEADER.unpack(head)
            payload = self._recv_exact(sock, size - rp.HEADER.size) if size > 3 else b""
            if payload is None:
                break
            if self._frozen.is_set():
                continue
            reply: bytes | None = None
            if ptype == rp.REQUEST_PROTOCOL_VERSION:
                (ver,) = struct.unpack(">H", payload[:2])
                reply = rp.pack(ptype, bytes([1 if ver in (1, 2) else 0]))
            elif ptype == rp.GET_URCONTROL_VERSION:
                reply = rp.pack(ptype, struct.pack(">IIII", *self.version))
            elif ptype == rp.CONTROL_PACKAGE_SETUP_OUTPUTS:
                (freq,) = struct.unpack(">d", payload[:8])
                names = [n for n in payload[8:].decode().split(",") if n]
                types = [rp.variable_type(n) for n in names]
                ok = "NOT_FOUND" not in types and 0 < freq <= 500
                with client.lock:
                    if ok:
                        client.output_names, client.output_types = names, types
                        client.output_struct = rp.recipe_struct(types)
                        client.output_id += 1
                        client.period = 1.0 / freq
                self.events.append(f"output recipe {names} @ {freq} Hz ok={ok}")
                rid = client.output_id if ok else 0
                reply = rp.pack(ptype, bytes([rid]) + ",".join(types).encode())
            elif ptype == rp.CONTROL_PACKAGE_SETUP_INPUTS:
                names = [n for n in payload.decode().split(",") if n]
                types = [rp.variable_type(n) for n in names]
                ok = "NOT_FOUND" not in types
                rid = 0
                if ok:
                    rid = next_input_id
                    next_input_id += 1
                    client.inputs[rid] = (names, rp.recipe_struct(types), types)
                reply = rp.pack(ptype, bytes([rid]) + ",".join(types).encode())
            elif ptype == rp.CONTROL_PACKAGE_START:
                client.started = True
                client.next_send = time.monotonic()
                reply = rp.pack(ptype, b"\x01")
            elif ptype == rp.CONTROL_PACKAGE_PAUSE:
                client.started = False
                reply = rp.pack(ptype, b"\x01")
            elif ptype == rp.DATA_PACKAGE:
                self._apply_inputs(client, payload)
            else:
                self.events.append(f"unknown RTDE packet type {ptype}")
            if reply is not None:
                self._send(client, reply)
        with self._lock:
            if client in self._clients:
                self._clients.remove(client)
        try:
            sock.close()
        except OSError:
            pass

    def _send(self, client: _RTDEClient, data: bytes) -> None:
        with client.lock:
            try:
                client.sock.sendall(data)
            except OSError:
                client.started = False

    def _apply_inputs(self, client: _RTDEClient, payload: bytes) -> None:
        rid = payload[0]
        if rid not in client.inputs:
            self.events.append(f"data package for unknown input recipe {rid}")
            return
        names, st, types = client.inputs[rid]
        values = rp.unflatten(types, st.unpack(payload[1 : 1 + st.size]))
        with self._lock:
            for name, value in zip(names, values, strict=True):
                if name.startswith("input_int_register_"):
                    idx = int(name.rsplit("_", 1)[1])
                    self.in_int[idx] = int(value)
                    if idx == self._reg_offset:
                        self._last_cmd_input = time.monotonic()
                elif name.startswith("input_double_register_"):
                    self.in_double[int(name.rsplit("_", 1)[1])] = float(value)
            o = self._reg_offset
            if self.in_int[o] == CMD_SERVOL and f"input_int_register_{o}" in names:
                # Every servoL package as it arrives: the commanded path, one row per period.
                od = 24 if o == 24 else 0
                self.servo_targets.append((self.now(), np.asarray(self.in_double[od : od + 6])))
                if self.runtime_state == RUNTIME_PLAYING:
                    # A real controller's servo thread takes every package; a starved simulation
                    # tick must not drop the last ones when servoStop follows quickly.
                    self._process(CMD_SERVOL)

    def _output_value(self, name: str, typ: str):  # noqa: ANN202
        if name.startswith("output_int_register_"):
            return self.out_int[int(name.rsplit("_", 1)[1])]
        if name.startswith("output_double_register_"):
            return self.out_double[int(name.rsplit("_", 1)[1])]
        if name.startswith("input_int_register_"):
            return self.in_int[int(name.rsplit("_", 1)[1])]
        if name.startswith("input_double_register_"):
            return self.in_double[int(name.rsplit("_", 1)[1])]
        running = self.runtime_state == RUNTIME_PLAYING
        special = {
            "timestamp": self.now(),
            "actual_q": self.q.tolist(),
            "target_q": self.q.tolist(),
            "actual_TCP_pose": self.tcp.tolist(),
            "target_TCP_pose": self.target_tcp.tolist(),
            "actual_TCP_speed": self.tcp_speed.tolist(),
            "target_TCP_speed": self.tcp_speed.tolist(),
            "robot_mode": ROBOT_MODE_RUNNING,
            "safety_mode": self.safety_mode,
            "safety_status": self.safety_mode,
            "runtime_state": self.runtime_state,
            "robot_status_bits": 0b1 | (0b10 if running else 0),
            "safety_status_bits": (1 << 0) if self.safety_mode == SAFETY_NORMAL else (1 << 2),
            "speed_scaling": 1.0,
            "target_speed_fraction": 1.0,
            "joint_mode": [255] * 6,
            "actual_main_voltage": 48.0,
            "actual_robot_voltage": 48.0,
        }
        if name in special:
            return special[name]
        if typ.startswith("VECTOR6"):
            return [0] * 6 if "INT" in typ else [0.0] * 6
        if typ == "VECTOR3D":
            return [0.0, 0.0, 0.0]
        return 0.0 if typ == "DOUBLE" else (False if typ == "BOOL" else 0)

    def _publish(self, now: float) -> None:
        for client in list(self._clients):
            if not client.started or client.output_struct is None or now < client.next_send:
                continue
            client.next_send = max(client.next_send + client.period, now - client.period)
            with self._lock:
                values = [
                    self._output_value(n, t)
                    for n, t in zip(client.output_names, client.output_types, strict=True)
                ]
            body = client.output_struct.pack(*rp.flatten(client.output_types, values))
            self._send(client, rp.pack(rp.DATA_PACKAGE, bytes([client.output_id]) + body))

    # -- dashboard -----------------------------------------------------------------------------

    def _serve_dashboard(self, sock: socket.socket, addr: tuple) -> None:
        self._other_socks.append(sock)
        try:
            sock.sendall(b"Connected: Universal Robots Dashboard Server\n")
        except OSError:
            return
        buf = b""
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([sock], [], [], 0.05)
                if not r:
                    continue
                chunk = sock.recv(4096)
            except (OSError, ValueError):
                return
            if not chunk:
                return
            buf += chunk
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                cmd = line.decode(errors="replace").strip()
                self.dashboard_log.append(cmd)
                if self._frozen.is_set():
                    continue
                answer = self._dashboard_answer(cmd)
                try:
                    sock.sendall(answer.encode() + b"\n")
                except OSError:
                    return
                if cmd == "quit":
                    sock.close()
                    return

    def _dashboard_answer(self, cmd: str) -> str:
        low = cmd.lower()
        major, minor, bugfix, build = self.version
        with self._lock:
            running = self.runtime_state == RUNTIME_PLAYING
            safety = "NORMAL" if self.safety_mode == SAFETY_NORMAL else "PROTECTIVE_STOP"
            if low == "robotmode":
                return "Robotmode: RUNNING"
            if low in ("safetystatus", "safetymode"):
                return f"{'Safetystatus' if low == 'safetystatus' else 'Safetymode'}: {safety}"
            if low == "programstate":
                return ("PLAYING" if running else "STOPPED") + " <unnamed>"
            if low == "running":
                return f"Program running: {'true' if running else 'false'}"
            if low == "is in remote control":
                return "true"
            if low == "polyscopeversion":
                return f"URSoftware {major}.{minor}.{bugfix}.{build} (loopback)"
            if low == "version":
                return f"Version: {major}.{minor}.{bugfix}.{build}"
            if low == "stop":
                self._halt("dashboard stop")
                self.runtime_state = RUNTIME_STOPPED
                return "Stopped"
            if low == "pause":
                return "Pausing program"
            if low == "unlock protective stop":
                self.safety_mode = SAFETY_NORMAL
                return "Protective stop releasing"
            if low == "close safety popup":
                return "closing safety popup"
            if low in ("power on", "brake release", "power off"):
                return {
                    "power on": "Powering on",
                    "brake release": "Brake releasing",
                    "power off": "Powering off",
                }[low]
            if low.startswith("popup") or low == "close popup":
                return "showing popup" if low.startswith("popup") else "closing popup"
            if low == "get serial number":
                return "20255500001"
            if low == "get robot model":
                return "UR5"
            if low == "quit":
                return "Disconnected"
        return f"could not understand: '{cmd}'"

    # -- script ports --------------------------------------------------------------------------

    def _serve_script(self, sock: socket.socket, addr: tuple) -> None:
        self._other_socks.append(sock)
        buf = b""
        last = time.monotonic()
        while not self._stop.is_set():
            try:
                r, _, _ = select.select([sock], [], [], 0.02)
                chunk = sock.recv(65536) if r else b"-"
            except (OSError, ValueError):
                return
            if chunk == b"":
                break
            if chunk != b"-":
                buf += chunk
                last = time.monotonic()
            elif buf and time.monotonic() - last > 0.05:
                self._run_script(buf.decode(errors="replace"))
                buf = b""
        if buf:
            self._run_script(buf.decode(errors="replace"))

    def _run_script(self, text: str) -> None:
        """A script arrived: ur_rtde's control script starts its handshake; others just log."""
        if self._frozen.is_set():
            return
        self.scripts.append(text)
        is_control = "rtde_cmd" in text and "signal_ready" in text
        self.events.append(f"{self.now():.3f} script ({len(text)} chars, control={is_control})")
        if not is_control:
            return
        # ur_rtde injects the register offset right after the "# int register offset" comment.
        offset = (
            24 if ("int register offset\n24" in text or "global reg_offset_int = 24" in text) else 0
        )
        with self._lock:
            if self.safety_mode != SAFETY_NORMAL:
                self.events.append("script refused: not in normal safety mode")
                return
            self._reg_offset = offset
            self._path = [
                (np.array([float(v) for v in m.group(1).split(",")]), float(m.group(3)))
                for m in _MOVEL_LINE.finditer(text.split("def exec_move_path", 1)[-1])
            ]
            self._executing = False
            self._watchdog_period = None
            self.runtime_state = RUNTIME_PLAYING
            self.out_int[offset] = 1  # signal_ready()

    # -- simulation ----------------------------------------------------------------------------

    def _sim_loop(self) -> None:
        next_tick = time.monotonic()
        last = next_tick
        while not self._stop.is_set():
            now = time.monotonic()
            if now < next_tick:
                time.sleep(min(next_tick - now, 0.002))
                continue
            next_tick = max(next_tick + self.tick, now - self.tick)
            if self._frozen.is_set():
                continue
            dt, last = now - last, now
            with self._lock:
                # Motion first: over the elapsed interval the arm followed the target it had; a
                # command read now (servoStop, say) takes effect from now on.
                self._motion_step(dt)
                if self.runtime_state == RUNTIME_PLAYING:
                    self._script_step(now)
            self._publish(now)

    def _script_step(self, now: float) -> None:
        o = self._reg_offset
        if self._watchdog_period is not None and now - self._last_cmd_input > self._watchdog_period:
            self.events.append(f"{self.now():.3f} watchdog expired")
            self._halt("watchdog")
            self.runtime_state = RUNTIME_STOPPED
            return
        cmd = self.in_int[o]
        if cmd in REALTIME_CMDS:
            self._process(cmd)
            self.out_int[o] = 1
        elif cmd == CMD_NONE:
            self._executing = False
            self.out_int[o] = 1
        else:
            if not self._executing:
                self._process(cmd)
            self._executing = True
            # A synchronous move blocks the script: "done" only once the arm has arrived.
            moving = not self._path_async and (
                (cmd == CMD_MOVEL and self._mode == "movel")
                or (cmd == CMD_MOVE_PATH and self._mode == "path")
            )
            self.out_int[o] = 1 if moving else 2
        if self.runtime_state != RUNTIME_PLAYING:
            self.out_int[o] = 0

    def _process(self, cmd: int) -> None:
        t = self.now()
        if not self.commands or self.commands[-1][1] != cmd or cmd != CMD_SERVOL:
            self.commands.append((t, cmd))
        d = self.in_double
        od = 24 if self._reg_offset == 24 else 0
        if cmd == CMD_SERVOL:
            self.target_tcp = np.asarray(d[od : od + 6], dtype=float)
            self._mode = "servo"
        elif cmd == CMD_MOVEL:
            self.target_tcp = np.asarray(d[od : od + 6], dtype=float)
            self._move_speed = max(float(d[od + 6]), 1e-3)
            self._mode = "movel"
            # The async flag; an async move reports on the progress register like a path.
            self._path_async = bool(self.in_int[self._reg_offset + 1])
            self._write_async(0)
        elif cmd == CMD_MOVE_PATH:
            self._path_async = bool(self.in_int[self._reg_offset + 1])
            self._path_index = 0
            if self._path:
                self._mode = "path"
                self._set_path_target()
            self._write_async(0)
        elif cmd in (CMD_SERVO_STOP, CMD_STOPL, CMD_STOPJ, CMD_SPEED_STOP):
            self._halt(f"command {cmd}")
        elif cmd == CMD_SET_WATCHDOG:
            freq = float(d[od])
            self._watchdog_period = self.watchdog_scale / freq if freq > 0 else None
            self._last_cmd_input = time.monotonic()
        elif cmd in (CMD_FK_DEFAULT,):
            self.out_double[od : od + 6] = self.tcp.tolist()
        elif cmd == CMD_GET_TCP_OFFSET:
            self.out_double[od : od + 6] = [0.0] * 6
        elif cmd == CMD_IS_STEADY:
            self.out_int[self._reg_offset + 1] = int(self._mode == "idle")
        elif cmd == CMD_PROTECTIVE_STOP:
            self.safety_mode = SAFETY_PROTECTIVE_STOP
            self._halt("protective stop command")
            self.runtime_state = RUNTIME_STOPPED
        elif cmd == CMD_STOP_SCRIPT:
            self._halt("stop script")
            self.runtime_state = RUNTIME_STOPPED
        else:
            self.events.append(f"{t:.3f} command {cmd} acknowledged without effect")

    def _set_path_target(self) -> None:
        pose, v = self._path[self._path_index]
        self.target_tcp = pose.copy()
        self._move_speed = max(v, 1e-3)

    def _write_async(self, value: int | None) -> None:
        """The script's async progress register: counter, op id, running bit 15, progress."""
        self._async_count = (self._async_count + 1) % 128
        if value == 0:
            self._async_op = (self._async_op + 1) % 128
        reg = self._async_count * 65536 + self._async_op * 16777216
        if value is not None:
            reg += min(value, 32767) + 32768
        self.out_int[self._reg_offset + 2] = reg

    def _halt(self, why: str) -> None:
        if self._mode in ("path", "movel"):
            self._write_async(None)
        self._mode = "idle"
        self.target_tcp = self.tcp.copy()
        self.tcp_speed[:] = 0.0
        self.events.append(f"{self.now():.3f} halt: {why}")

    def _motion_step(self, dt: float) -> None:
        """Move the TCP toward its target: servo = track, moveL = constant speed line."""
        if self._mode == "idle" or dt <= 0:
            self.tcp_speed[:] = 0.0
            return
        delta = self.target_tcp[:3] - self.tcp[:3]
        dist = float(np.linalg.norm(delta))
        vmax = 1.0 if self._mode == "servo" else self._move_speed  # blends are not modelled
        step = min(dist, vmax * dt)
        new = self.tcp.copy()
        if dist > 0:
            new[:3] += delta / dist * step
        new[3:] = self.target_tcp[3:]
        sols = kin.inverse(pose_to_matrix(new))
        q = kin.nearest_solution(sols, self.q)
        if np.all(np.isfinite(q)):
            self.q = q
            self.tcp_speed[:3] = (new[:3] - self.tcp[:3]) / dt
            self.tcp = new
        else:
            self.safety_mode = SAFETY_PROTECTIVE_STOP
            self._halt("unreachable target")
            self.runtime_state = RUNTIME_STOPPED
        if self._mode == "movel" and dist <= step:
            self._mode = "idle"
            self._write_async(None)
        elif self._mode == "path" and dist <= step:
            self._path_index += 1
            if self._path_index < len(self._path):
                self._set_path_target()
                self._write_async(self._path_index)
            else:
                self._mode = "idle"
                self._write_async(None)
