"""RTDE wire format (protocol version 2), as described in Universal Robots' RTDE guide.

Every packet is ``uint16 size`` (including the 3-byte header), ``uint8 type``, payload; all
big-endian. Recipes map comma-separated variable names to a type string; data packages carry
a recipe id and the values in recipe order. This module only encodes and decodes (sans I/O):
the loopback controller owns the state, and :mod:`vbc_ur.probe` owns the sockets.
"""

from __future__ import annotations

import re
import struct

# Packet types.
REQUEST_PROTOCOL_VERSION = ord("V")
GET_URCONTROL_VERSION = ord("v")
TEXT_MESSAGE = ord("M")
DATA_PACKAGE = ord("U")
CONTROL_PACKAGE_SETUP_OUTPUTS = ord("O")
CONTROL_PACKAGE_SETUP_INPUTS = ord("I")
CONTROL_PACKAGE_START = ord("S")
CONTROL_PACKAGE_PAUSE = ord("P")

HEADER = struct.Struct(">HB")

#: struct format per RTDE type name.
TYPE_FORMATS = {
    "BOOL": "?",
    "UINT8": "B",
    "UINT32": "I",
    "UINT64": "Q",
    "INT32": "i",
    "DOUBLE": "d",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}

_V6D = (
    "target_q target_qd target_qdd target_current target_moment actual_q actual_qd actual_qdd"
    " actual_current actual_current_as_torque actual_moment joint_control_output actual_TCP_pose"
    " actual_TCP_speed actual_TCP_force target_TCP_pose target_TCP_speed joint_temperatures"
    " actual_joint_voltage ft_raw_wrench payload_inertia actual_current_window"
    " joint_position_deviation_ratio"
).split()
_V3D = "actual_tool_accelerometer elbow_position elbow_velocity payload_cog".split()
_DOUBLE = (
    "timestamp actual_execution_time speed_scaling target_speed_fraction actual_momentum"
    " actual_main_voltage actual_robot_voltage actual_robot_current standard_analog_input0"
    " standard_analog_input1 standard_analog_output0 standard_analog_output1 io_current"
    " tool_analog_input0 tool_analog_input1 tool_output_current tool_temperature payload"
    " speed_slider_fraction tcp_force_scalar"
).split()
_UINT64 = "actual_digital_input_bits actual_digital_output_bits".split()
_UINT32 = (
    "robot_status_bits safety_status_bits runtime_state analog_io_types tool_mode"
    " output_bit_registers0_to_31 output_bit_registers32_to_63 input_bit_registers0_to_31"
    " input_bit_registers32_to_63 speed_slider_mask euromap67_input_bits euromap67_output_bits"
    " actual_robot_energy_consumed"
).split()
_INT32 = "robot_mode safety_mode safety_status tool_output_voltage".split()
_UINT8 = (
    "standard_digital_output_mask standard_digital_output configurable_digital_output_mask"
    " configurable_digital_output tool_digital_output_mask tool_digital_output"
    " tool_analog_input_types"
    " tool_output_mode tool_digital_output0_mode tool_digital_output1_mode"
    " standard_analog_output_mask standard_analog_output_type"
).split()

VARIABLE_TYPES: dict[str, str] = {}
for _names, _t in (
    (_V6D, "VECTOR6D"),
    (_V3D, "VECTOR3D"),
    (_DOUBLE, "DOUBLE"),
    (_UINT64, "UINT64"),
    (_UINT32, "UINT32"),
    (_INT32, "INT32"),
    (_UINT8, "UINT8"),
):
    VARIABLE_TYPES.update(dict.fromkeys(_names, _t))
VARIABLE_TYPES["joint_mode"] = "VECTOR6INT32"

_REGISTER = re.compile(r"^(input|output)_(int|double|bit)_register_(\d+)$")


def variable_type(name: str) -> str:
    """RTDE type of a variable name, or ``NOT_FOUND`` as a real controller answers."""
    if name in VARIABLE_TYPES:
        return VARIABLE_TYPES[name]
    m = _REGISTER.match(name)
    if m and int(m.group(3)) < (128 if m.group(2) == "bit" else 48):
        return {"int": "INT32", "double": "DOUBLE", "bit": "BOOL"}[m.group(2)]
    return "NOT_FOUND"


def recipe_struct(types: list[str]) -> struct.Struct:
    """A struct for one data package body (after the recipe id)."""
    return struct.Struct(">" + "".join(TYPE_FORMATS[t] for t in types))


def pack(ptype: int, payload: bytes = b"") -> bytes:
    return HEADER.pack(HEADER.size + len(payload), ptype) + payload


def split_packets(buf: bytes) -> tuple[list[tuple[int, bytes]], bytes]:
    """The whole packets at the start of ``buf`` as ``(type, payload)``, and the rest.

    Raises ``ValueError`` for a size field below the header's own size: no RTDE peer sends
    that, and reading on would lose the packet framing.
    """
    out: list[tuple[int, bytes]] = []
    while len(buf) >= HEADER.size:
        size, ptype = HEADER.unpack_from(buf)
        if size < HEADER.size:
            raise ValueError(f"not an RTDE packet (size field {size})")
        if len(buf) < size:
            break
        out.append((ptype, buf[HEADER.size : size]))
        buf = buf[size:]
    return out, buf


def protocol_version_request(version: int = 2) -> bytes:
    """``REQUEST_PROTOCOL_VERSION``: the first thing every RTDE client sends."""
    return pack(REQUEST_PROTOCOL_VERSION, struct.pack(">H", version))


def protocol_version_accepted(payload: bytes) -> bool:
    """The controller's answer to :func:`protocol_version_request`: one byte, 1 = accepted."""
    return len(payload) >= 1 and payload[0] == 1


def text_message(message: str, source: str = "loopback", level: int = 1) -> bytes:
    """A protocol-v2 text message (level 0 exception .. 3 info)."""
    m, s = message.encode()[:255], source.encode()[:255]
    return pack(TEXT_MESSAGE, bytes([len(m)]) + m + bytes([len(s)]) + s + bytes([level]))


def flatten(types: list[str], values: list) -> list:
    """Flatten vector values for ``struct.pack``."""
    out: list = []
    for t, v in zip(types, values, strict=True):
        if t.startswith("VECTOR"):
            out.extend(v)
        else:
            out.append(v)
    return out


def unflatten(types: list[str], flat: tuple) -> list:
    out: list = []
    i = 0
    for t in types:
        n = 6 if t.startswith("VECTOR6") else 3 if t == "VECTOR3D" else 1
        out.append(list(flat[i : i + n]) if n > 1 else flat[i])
        i += n
    return out
