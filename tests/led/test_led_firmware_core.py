"""The firmware core (vbc_led_proto.c) on the host program's deterministic virtual clock."""

from __future__ import annotations

from collections.abc import Callable

Run = Callable


def test_boot_version_status(run_virtual: Run) -> None:
    out, log = run_virtual([(0, "VERSION"), (5, "status"), (6, "PING")])
    assert out[0].startswith("EVT BOOT vbc_led")
    assert out[1] == "OK VERSION vbc_led fw=1.0.0 proto=1 max_steps=256"
    assert out[2] == "OK STATUS state=IDLE loaded=0 expected=0 index=0 led=0"
    assert out[3] == "OK PONG"
    assert log == [(0, 0)]


def test_schedule_runs_with_exact_timing(run_virtual: Run) -> None:
    steps = [(0, 400_000), (1, 100_000), (0, 100_000), (1, 100_000), (0, 400_000)]
    script = [(0, f"LOAD {len(steps)}")] + [(0, f"STEP {lv} {us}") for lv, us in steps]
    script += [(1000, "START"), (1000 + 1_200_000, "STATUS")]
    out, log = run_virtual(script)
    assert out[1] == "OK LOAD 5"
    assert out[2:7] == [f"OK STEP {i}" for i in range(5)]
    assert out[7] == "OK START 5"
    assert out[8] == "EVT DONE steps=5 us=1100000"
    assert out[9].startswith("OK STATUS state=DONE")
    assert log == [(0, 0), (1, 401_000), (0, 501_000), (1, 601_000), (0, 701_000)]


def test_late_ticks_do_not_drift(run_virtual: Run) -> None:
    """A loop() polled every 7 ms makes each edge up to 7 ms late, but never later."""
    steps = [(1 - i % 2, 10_000) for i in range(40)]
    script = [(0, f"LOAD {len(steps)}")] + [(0, f"STEP {lv} {us}") for lv, us in steps]
    script += [(0, "START"), (500_000, "")]
    out, log = run_virtual(script, poll_us=7000)
    edges = [t for _, t in log[1:]]
    assert len(edges) == 40
    nominal = list(range(0, 400_000, 10_000))
    lateness = [e - n for e, n in zip(edges, nominal, strict=True)]
    assert all(0 <= d < 7000 for d in lateness)
    # ideal edges for a 7 ms poller: the first poll at or after each nominal boundary
    assert edges[1:] == [-(-n // 7000) * 7000 for n in nominal[1:]]
    assert out[-1] == "EVT DONE steps=40 us=406000"


def test_malformed_lines_get_errors_and_nothing_breaks(run_virtual: Run) -> None:
    script = [
        (0, "FLY"),
        (1, "LOAD"),
        (2, "LOAD abc"),
        (3, "LOAD 0"),
        (4, "LOAD 257"),
        (5, "STEP 1 100"),  # outside LOAD
        (6, "START"),  # nothing loaded
        (7, "LOAD 2"),
        (8, "STEP 2 100"),
        (9, "STEP 1 0"),
        (10, "STEP 1 99999999999"),
        (11, "STEP 1"),
        (12, "X" * 80),
        (13, "A B C D E"),
        (14, "STEP 1 1000"),
        (15, "START"),  # only 1 of 2 steps
        (16, "STEP 0 1000"),
        (17, "START"),
        (18, "START"),
        (19, "CLEAR"),
        (20, "LOAD 1"),
        (21, "STOP"),
        (22, "PING"),
    ]
    out, _ = run_virtual(script)
    codes = [line.split()[1] if line.startswith("ERR") else line for line in out[1:]]
    assert codes == [
        "UNKNOWN", "SYNTAX", "SYNTAX", "RANGE", "RANGE", "STATE", "STATE",
        "OK LOAD 2", "RANGE", "RANGE", "SYNTAX", "SYNTAX", "TOOLONG", "SYNTAX",
        "OK STEP 0", "STATE", "OK STEP 1", "OK START 2", "BUSY", "BUSY",
        "BUSY", "OK STOP 0", "OK PONG",
    ]


def test_control_bytes_are_rejected(run_virtual: Run) -> None:
    out, _ = run_virtual([(0, "PI\x01NG"), (1, "PING")])
    assert out[1].startswith("ERR SYNTAX control character")
    assert out[2] == "OK PONG"


def test_stop_darkens_and_start_reruns(run_virtual: Run) -> None:
    script = [(0, "LOAD 1"), (0, "STEP 1 1000000"), (0, "START"), (500, "STOP"), (600, "START")]
    script += [(2_000_000, "STATUS")]
    out, log = run_virtual(script)
    assert out[4] == "OK STOP 0"
    assert log == [(0, 0), (1, 0), (0, 500), (1, 600), (0, 1_000_600)]
    assert out[-2] == "EVT DONE steps=1 us=1000000"


def test_stdio_mode_answers_and_exits_at_end_of_input(host_program) -> None:
    import subprocess

    proc = subprocess.run([str(host_program), "--stdio"], input="PING\nVERSION\n",
                          capture_output=True, text=True, timeout=10, check=True)
    assert proc.stdout.splitlines()[1:] == [
        "OK PONG", "OK VERSION vbc_led fw=1.0.0 proto=1 max_steps=256"
    ]
