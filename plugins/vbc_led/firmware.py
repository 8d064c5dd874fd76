"""Where the LED firmware sources live, and the two things done with them.

``build_host_program`` compiles the portable protocol core with the host's C compiler into the
test program (``host_main.c``); ``export_sketch`` assembles a self-contained Arduino sketch
folder (Arduino builds only files inside the sketch folder, so the core is copied next to the
``.ino``). Run ``python -m vbc_led.firmware export DIR`` to do the latter from a shell.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import subprocess
import sys
from pathlib import Path

log = logging.getLogger(__name__)

FIRMWARE_DIR = Path(__file__).resolve().parent / "firmware"
CORE_SOURCES = ("vbc_led_proto.c", "vbc_led_proto.h")
SKETCH = Path("vbc_led") / "vbc_led.ino"
HOST_MAIN = "host_main.c"


class FirmwareBuildError(RuntimeError):
    """The host program could not be built (no compiler, compile error)."""


def find_compiler() -> str | None:
    """The first C compiler on PATH (``cc``, ``gcc``, ``clang``), or None."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def build_host_program(out_dir: str | Path, compiler: str | None = None) -> Path:
    """Compile ``host_main.c`` and the protocol core into ``out_dir/vbc_led_host``."""
    cc = compiler or find_compiler()
    if cc is None:
        raise FirmwareBuildError("no C compiler (cc/gcc/clang) on PATH")
    out = Path(out_dir) / "vbc_led_host"
    cmd = [
        cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
        "-o", str(out),
        str(FIRMWARE_DIR / HOST_MAIN), str(FIRMWARE_DIR / "vbc_led_proto.c"),
    ]
    log.debug("building the LED host program: %s", " ".join(cmd))
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        first = (proc.stderr.strip().splitlines() or ["unknown error"])[0]
        raise FirmwareBuildError(f"compiling the LED host program failed: {first}")
    return out


def export_sketch(dest: str | Path) -> Path:
    """Write a flashable sketch folder ``dest/vbc_led`` (the .ino plus the core); return it."""
    folder = Path(dest) / "vbc_led"
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy2(FIRMWARE_DIR / SKETCH, folder / SKETCH.name)
    for name in CORE_SOURCES:
        shutil.copy2(FIRMWARE_DIR / name, folder / name)
    return folder


def main(argv: list[str] | None = None) -> int:
    """``python -m vbc_led.firmware export DIR`` / ``build-host DIR``."""
    parser = argparse.ArgumentParser(prog="python -m vbc_led.firmware")
    sub = parser.add_subparsers(dest="cmd", required=True)
    sub.add_parser("export", help="assemble the Arduino sketch folder").add_argument("dir")
    sub.add_parser("build-host", help="compile the host test program").add_argument("dir")
    args = parser.parse_args(argv)
    try:
        path = export_sketch(args.dir) if args.cmd == "export" else build_host_program(args.dir)
    except (OSError, FirmwareBuildError) as exc:
        sys.stderr.write(f"vbc_led.firmware: {exc}\n")
        return 1
    sys.stdout.write(f"{path}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
