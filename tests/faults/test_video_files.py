"""Fault injection on the video path: damaged, truncated and odd files, outputs that would
overwrite inputs, Ctrl-C during a live decode (issue 30, items 2, 3, 4, 7 and 8)."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from vbc_video.writer import DEFAULT_SUFFIX, VideoWriter

from vbc_core.cli import main

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "plugins")])}


@pytest.fixture(scope="module")
def clip(halt_clip) -> Path:
    """``vbc simulate`` of one short session at 2 m, in the default container."""
    return halt_clip


def _read(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame)
    cap.release()
    return out


@pytest.fixture(scope="module")
def frames(clip) -> list[np.ndarray]:
    return _read(clip)


def _write(path: Path, frames: list[np.ndarray], fourcc: str = "mp4v") -> Path:
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()
    return path


def _decode(*args: str) -> tuple[int, list[dict], list[str]]:
    """``vbc decode ARGS --json`` in a child process (OpenCV loads there afresh, as for a
    user): exit code, JSON events, stderr lines."""
    p = subprocess.run([sys.executable, "-m", "vbc_core.cli", "decode", *args, "--json",
                        "--no-progress"], capture_output=True, text=True, env=ENV, timeout=300)
    return (p.returncode, [json.loads(x) for x in p.stdout.splitlines()],
            p.stderr.splitlines())


def _kinds(events: list[dict], kind: str) -> list[dict]:
    return [e for e in events if e["event"] == kind]


@pytest.fixture(scope="module")
def damaged(tmp_path_factory, frames):
    """``container`` -> (n, exit code, events, stderr) of ``vbc decode`` of three copies of
    the clip's session, random bytes written over the frames of the middle copy's message
    (each container decoded once). An MP4's decoder fails on the damaged frames;
    Matroska's demuxer drops them silently and the hole shows in the timestamps: both
    paths are covered."""
    runs: dict[str, tuple[int, int, list[dict], list[str]]] = {}

    def get(container: str) -> tuple[int, int, list[dict], list[str]]:
        if container not in runs:
            tmp = tmp_path_factory.mktemp("damage")
            session = frames[100:340]  # the session (frames 126-327) and a little around it
            n = len(session)
            video = _write(tmp / f"three{container}", session * 3)
            # where frame n + 60 (the middle copy's message) begins: the size of a video of
            # the frames before it, written alike
            at = _write(tmp / f"before{container}", (session * 2)[: n + 60]).stat().st_size
            data = bytearray(video.read_bytes())
            data[at:at + 30_000] = random.Random(7).randbytes(30_000)
            video.write_bytes(bytes(data))
            runs[container] = (n, *_decode(str(video)))
        return runs[container]
    return get


@pytest.mark.parametrize("container", [".mkv", ".mp4"])
def test_damage_in_the_middle_is_reported_as_one_hole(damaged, container) -> None:
    """The hole in the middle copy is reported once, with its size and span, the session
    it cuts reports its symbols missing there (nothing misread), and the decode goes on to
    the end with no traceback (exit 1: a session had an error)."""
    n, code, events, stderr = damaged(container)
    assert stderr == [] and code == 1
    lost = _kinds(events, "frames_lost")
    assert len(lost) == 1
    hole = lost[0]
    assert hole["count"] == hole["frame"] - hole["frame_start"] + 1 > 0
    assert n + 50 <= hole["frame_start"] <= n + 70 and hole["t_start"] < hole["t"]
    assert all(m["text"] == "Atomic -> Halt" for m in _kinds(events, "message"))
    missing = [e for e in _kinds(events, "error") if e["kind"] == "symbols_missing"]
    assert len(missing) == 1 and missing[0]["frame"] == hole["frame"]


@pytest.mark.xfail(strict=True, reason=(
        "session 34, open: the staged decoder reads no message of this damaged "
        "three-copy clip (the legacy one read the copies before and after; "
        "docs/decoder-staged.md)"))
@pytest.mark.parametrize("container", [".mkv", ".mp4"])
def test_damage_in_the_middle_skips_the_unreadable_frames_and_decodes_on(
        damaged, container) -> None:
    """The copies before and after the hole are decoded and every session is closed
    (the staged decoder opens one session only, at the end of the first copy)."""
    n, code, events, stderr = damaged(container)
    messages = _kinds(events, "message")
    assert sorted(m["frame"] // n for m in messages) == [0, 2]  # before and after
    assert len(_kinds(events, "session_start")) == len(_kinds(events, "session_end")) == 3
    assert events[-1]["event"] == "session_end" and events[-1]["frame"] >= 3 * n - 40


def test_a_truncated_default_video_decodes_up_to_the_cut(tmp_path, clip) -> None:
    """What ``vbc simulate`` writes by default survives a cut: the message before the cut is
    decoded, the session is closed at the last frame read, and the error is one line."""
    cut = tmp_path / f"cut{clip.suffix}"
    data = clip.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.7)])
    code, events, stderr = _decode(str(cut))
    assert code == 1 and len(stderr) == 1
    assert "truncated" in stderr[0] and "decoded up to frame" in stderr[0]
    assert [m["text"] for m in _kinds(events, "message")] == ["Atomic -> Halt"]
    end = events[-1]
    assert end["event"] == "session_end" and end["clean"] is False
    assert isinstance(end["frame"], int) and end["frame"] > 0  # not null
    assert _kinds(events, "error")[-1]["frame"] == end["frame"]


def test_what_vbc_writes_by_default_reads_back_after_truncation(tmp_path, frames) -> None:
    from vbc_video.sources import FileSource, VideoTruncatedError

    with VideoWriter(tmp_path / f"w{DEFAULT_SUFFIX}", 30.0, (640, 480)) as w:
        for f in frames[:120]:
            w.write(f)
    data = w.path.read_bytes()
    w.path.write_bytes(data[: len(data) // 2])
    got = []
    with pytest.raises(VideoTruncatedError, match="ended after"):
        for index, _, _ in FileSource(w.path):
            got.append(index)
    assert got == list(range(len(got))) and 40 <= len(got) < 120


def test_a_truncated_mp4_is_one_line_that_says_why(tmp_path, frames) -> None:
    mp4 = _write(tmp_path / "x.mp4", frames[:60])
    mp4.write_bytes(mp4.read_bytes()[:100_000])
    code, events, stderr = _decode(str(mp4))
    assert code == 1 and events == [] and len(stderr) == 1
    assert "index" in stderr[0]


@pytest.mark.parametrize(("sig", "code", "word"), [(signal.SIGINT, 130, "interrupted"),
                                                  (signal.SIGTERM, 143, "terminated")])
def test_a_signal_during_a_live_decode_closes_the_session(clip, sig, code, word) -> None:
    """SIGINT (Ctrl-C) or SIGTERM (a service manager) while a session is open (a replayed
    stream, paced like a camera): the session is closed and written before the exit, with one
    line and the signal's exit code."""
    p = subprocess.Popen([sys.executable, "-m", "vbc_core.cli", "decode",
                          f"replay://{clip}?speed=2", "--json", "--no-progress"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    assert p.stdout is not None
    lines = []
    for line in p.stdout:
        lines.append(json.loads(line))
        if lines[-1]["event"] == "session_start":
            p.send_signal(sig)
            break
    out, err = p.communicate(timeout=60)
    lines += [json.loads(x) for x in out.splitlines()]
    assert p.returncode == code
    assert err.splitlines() == [err.strip()] and word in err
    assert len(_kinds(lines, "session_start")) == len(_kinds(lines, "session_end")) == 1
    assert lines[-1]["event"] == "session_end" and isinstance(lines[-1]["frame"], int)


def test_frames_too_small_fail_in_one_line(tmp_path) -> None:
    rng = np.random.default_rng(0)
    tiny = _write(tmp_path / "tiny.mkv",
                  [rng.integers(0, 255, (8, 8, 3), dtype=np.uint8) for _ in range(20)])
    code, events, stderr = _decode(str(tiny))
    assert code == 1 and events == [] and len(stderr) == 1 and "OpenCV" in stderr[0]


@pytest.mark.parametrize("kind", ["small", "one_frame"])
def test_no_sender_seen_is_said_with_exit_3(tmp_path, frames, kind) -> None:
    if kind == "small":
        video = _write(tmp_path / "small.mkv",
                       [cv2.resize(f, (160, 120), interpolation=cv2.INTER_AREA)
                        for f in frames])
    else:
        video = _write(tmp_path / "one.mkv", frames[:1])
    code, events, stderr = _decode(str(video))
    assert code == 3 and events == []
    assert len(stderr) == 1 and "no sender seen" in stderr[0]


def test_what_cannot_be_a_video_is_named(tmp_path, clip, capsys) -> None:
    cases = [
        (["--camera", "-1"], 2, "device number >= 0"),
        ([str(clip), "--camera", "99"], 2, "not both"),
        ([str(tmp_path)], 1, "a directory"),
        ([str(tmp_path / "nope.mkv")], 1, "no such video file"),
    ]
    if os.path.exists("/dev/null"):
        cases.append((["/dev/null"], 1, "not a regular file"))
    empty = tmp_path / "empty.mkv"
    empty.write_bytes(b"")
    cases.append(([str(empty)], 1, "empty file"))
    for args, code, text in cases:
        capsys.readouterr()
        assert main(["decode", *args, "--no-progress"]) == code, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and text in err, (args, err)


def test_a_short_soak_finds_every_session_it_replays(clip, default_grammar) -> None:
    """The soak of ``vbc bench --soak`` in short: the clip replayed twice, paced at 4x real
    time, decoded live; every session found and read, memory sampled."""
    from vbc_core.soak import run_soak

    r = run_soak(default_grammar, 0.3, text="Atomic -> Halt", clip=clip, speed=4.0,
                 sample_period=0.5)
    assert r["loops"] == 2 and r["stream_minutes"] >= 0.3
    assert r["sessions_sent"] == r["sessions_found"] == r["sessions_clean"] == 2
    assert r["messages_sent"] == r["messages_decoded"] == 2 and r["messages_wrong"] == 0
    assert r["wall_seconds"] >= 0.9 * r["stream_minutes"] * 60 / 4.0  # paced, not flat out
    assert 0 < r["rss_start_mb"] <= r["rss_max_mb"] and r["rss_samples"]


def test_soak_minutes_must_be_positive(capsys) -> None:
    assert main(["bench", "--soak", "0"]) == 2
    assert "--soak takes minutes > 0" in capsys.readouterr().err


def test_a_hole_in_an_authenticated_session_is_refused_and_decoding_goes_on(
        tmp_path, capsys, fixed_key) -> None:
    """With --key the link receiver gets the stream's holes like the plain parser (it once
    had no channel for them: the decode stopped at the hole with an AttributeError).

    The key is fixed (the tag's bits, hence the clip, depend on it), and this one is a hard
    case: after the hole a stroke reads like the lead-out, so the rest of the damaged copy
    falls in its closing phase; that phase once gave up on the closing cross's first stroke,
    the search took the cross's other six for an opening one, and the second copy was read
    inside that wrong session (CI failed on a random key that did this). The damaged copy
    must end on its own closing cross."""
    key = fixed_key(tmp_path / "pair.key", seed=12)
    one = tmp_path / "one.mkv"
    assert main(["simulate", "--key", str(key), "--counter", "1", "Atomic -> Halt",
                 "--out", str(one), "--distance", "2", "--no-progress"]) == 0
    frames = _read(one)
    two = tmp_path / "two.mkv"
    _write(two, frames * 2)
    # random bytes over the first copy's link header
    _write(tmp_path / "before.mkv", frames[:len(frames) // 2])
    at = (tmp_path / "before.mkv").stat().st_size
    data = bytearray(two.read_bytes())
    data[at:at + 30_000] = random.Random(7).randbytes(30_000)
    two.write_bytes(bytes(data))
    capsys.readouterr()
    code = main(["decode", "--key", str(key), str(two), "--json", "--no-progress"])
    out, err = capsys.readouterr()
    events = [json.loads(line) for line in out.splitlines()]
    assert code == 1 and err == ""
    assert len([e for e in events if e["event"] == "frames_lost"]) == 1
    # the damaged copy is not verified; the copy after the hole is read and verified
    assert "unauthenticated" in [e["kind"] for e in events if e["event"] == "error"]
    assert [e["counter"] for e in events if e["event"] == "authenticated"] == [1]
    assert [e["text"] for e in events if e["event"] == "message"] == ["Atomic -> Halt"]
    # two sessions, the first closed where its closing cross ends, the second where its own
    # opening cross does
    toggles = json.loads(one.with_suffix(".json").read_text())["toggles"]
    starts = [e["frame"] for e in events if e["event"] == "session_start"]
    ends = [e["frame"] for e in events if e["event"] == "session_end"]
    assert len(starts) == len(ends) == 2
    assert abs(ends[0] - toggles[1]["frame_end"]) <= 5
    assert abs(starts[1] - (len(frames) + toggles[0]["frame_end"])) <= 5

