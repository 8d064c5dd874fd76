"""The Arduino sketch wrapper, built with g++ against a minimal mock of the Arduino core.

This checks the .ino's glue (Serial in, digitalWrite out, micros clock) around the same
protocol core the board runs, without an Arduino toolchain.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from vbc_led.firmware import FIRMWARE_DIR, SKETCH, export_sketch

MOCK_ARDUINO_H = r"""
#pragma once
#include <stdint.h>
#include <string>
#define HIGH 1
#define LOW 0
#define OUTPUT 1
#define LED_BUILTIN 13
struct MockSerial {
    std::string in, out;
    size_t pos = 0;
    void begin(long) {}
    int available() { return (int)(in.size() - pos); }
    int read() { return pos < in.size() ? (unsigned char)in[pos++] : -1; }
    void print(const char *s) { out += s; }
};
extern MockSerial Serial;
extern unsigned long mock_now;
void pinMode(int, int);
void digitalWrite(int pin, int value);
inline unsigned long micros() { return mock_now; }
"""

MOCK_MAIN = r"""
#include <cstdio>
#include "Arduino.h"
#include "vbc_led.ino"
MockSerial Serial;
unsigned long mock_now = 0;
void pinMode(int, int) {}
void digitalWrite(int pin, int value) { std::printf("PIN %d %d %lu\n", pin, value, mock_now); }
int main() {
    Serial.in = "PING\nLOAD 2\nSTEP 1 1000\nSTEP 0 500\nSTART\n";
    setup();
    for (int i = 0; i < 100; i++) { loop(); mock_now += 100; }
    std::printf("%s", Serial.out.c_str());
    return 0;
}
"""


def test_sketch_builds_and_drives_the_pin(tmp_path: Path) -> None:
    cxx = shutil.which("g++") or shutil.which("c++")
    cc = shutil.which("gcc") or shutil.which("cc")
    if not cxx or not cc:
        pytest.skip("no C/C++ compiler (g++/gcc) on PATH: cannot build the sketch mock")
    sketch = export_sketch(tmp_path)
    assert sorted(p.name for p in sketch.iterdir()) == [
        "vbc_led.ino", "vbc_led_proto.c", "vbc_led_proto.h"
    ]
    assert (sketch / "vbc_led.ino").read_text() == (FIRMWARE_DIR / SKETCH).read_text()
    (tmp_path / "Arduino.h").write_text(MOCK_ARDUINO_H)
    (tmp_path / "main.cpp").write_text(MOCK_MAIN)
    core_o = tmp_path / "core.o"
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-c", "-o", str(core_o),
                    str(sketch / "vbc_led_proto.c")], check=True)
    exe = tmp_path / "sketch"
    subprocess.run([cxx, "-Wall", "-Werror", f"-I{tmp_path}", f"-I{sketch}", "-o", str(exe),
                    str(tmp_path / "main.cpp"), str(core_o)], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    lines = out.splitlines()
    pins = [ln for ln in lines if ln.startswith("PIN")]
    assert pins[0] == "PIN 13 0 0"  # setup: LED off
    # START arrives in the first loop() at t=0: on for 1000 us, off at the end of step 2
    assert pins[-3:] == ["PIN 13 1 0", "PIN 13 0 1000", "PIN 13 0 1500"]
    replies = [ln for ln in lines if not ln.startswith("PIN")]
    assert replies[0].startswith("EVT BOOT")
    assert replies[1:] == [
        "OK PONG", "OK LOAD 2", "OK STEP 0", "OK STEP 1", "OK START 2",
        "EVT DONE steps=2 us=1500",
    ]
