"""The cross's leader: what traced a found cross in step with it, larger (vbc_mbc.leader)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from vbc_mbc.config import MBCDecoderConfig
from vbc_mbc.decoder import MBCDecoder, _Probe
from vbc_mbc.flow import FlowEngine
from vbc_mbc.leader import leader_of, stroke_spans
from vbc_mbc.shifts import Stroke
from vbc_mbc.toggle import CROSS_POINTS, CrossFit

MOVE, HOLD = 8, 3  # frames per stroke, frames still at each corner


def _cross_path() -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Unit-d positions per frame along the cross (top tip first), and each stroke's frames."""
    pts, spans, f = [CROSS_POINTS[0]] * HOLD, [], HOLD - 1
    for k in range(7):
        a, b = CROSS_POINTS[k], CROSS_POINTS[k + 1]
        pts += [a + (b - a) * (i / MOVE) for i in range(1, MOVE + 1)]
        spans.append((f, f + MOVE))
        pts += [b] * HOLD
        f += MOVE + HOLD
    return np.array(pts), spans


def _scene(passer: bool) -> tuple[list[np.ndarray], list[tuple[int, int]]]:
    """320x240 frames: a tool tracing a d = 12 px cross at (200, 120), its elbow tracing the
    same cross d = 5 px at (90, 150), and (optionally) a larger patch walking right."""
    rng = np.random.default_rng(3)
    background = (rng.random((240, 320)) * 60 + 60).astype(np.uint8)
    tool = (rng.random((18, 18)) * 200 + 30).astype(np.uint8)
    elbow = (rng.random((24, 24)) * 200 + 30).astype(np.uint8)
    walker = (rng.random((60, 30)) * 200 + 30).astype(np.uint8)
    path, spans = _cross_path()
    frames = []
    for i, p in enumerate(path):
        img = background.copy()
        for patch, (cx, cy), d in ((elbow, (90, 150), 5.0), (tool, (200, 120), 12.0)):
            x, y = int(round(cx + d * p[0])) - patch.shape[1] // 2, int(round(cy + d * p[1]))
            y -= patch.shape[0] // 2
            img[y:y + patch.shape[0], x:x + patch.shape[1]] = patch
        if passer:
            x = 10 + 3 * i
            img[20:80, x:x + 30] = walker
        frames.append(img)
    return frames, spans


def _fit(spans: list[tuple[int, int]], d: float) -> CrossFit:
    strokes = tuple(Stroke(frame_start=a, frame_end=b, t_start=a / 30, t_end=b / 30, rho=d,
                           dx=0.0, dy=0.0, points=np.zeros((2, 2))) for a, b in spans)
    return CrossFit(centre=(0.0, 0.0), d=d, residual=0.1, strokes=strokes)


@pytest.mark.parametrize("passer", [False, True])
def test_the_elbow_cross_leads_to_the_tool(passer: bool) -> None:
    frames, spans = _scene(passer)
    flow = FlowEngine("dis", "ultrafast", 1)
    leader = leader_of(_fit(spans, 5.0), (90.0, 150.0), lambda i: frames[i]
                       if 0 <= i < len(frames) else None, flow.compute, 1.0, 1.4)
    assert leader is not None
    # At the cross's centre, where every stroke's map is sampled.
    assert leader.centre == pytest.approx((200.0, 120.0), abs=3.0)
    assert leader.d == pytest.approx(12.0, rel=0.25)
    assert leader.own == pytest.approx(5.0, rel=0.3)
    assert leader.steady > 0.7  # every stroke moved it about d


def test_the_tool_cross_has_no_leader() -> None:
    frames, spans = _scene(passer=True)
    flow = FlowEngine("dis", "ultrafast", 1)
    leader = leader_of(_fit(spans, 12.0), (200.0, 120.0), lambda i: frames[i]
                       if 0 <= i < len(frames) else None, flow.compute, 1.0, 1.4)
    assert leader is None


def test_without_a_left_and_a_right_stroke_nothing_is_told() -> None:
    frames, spans = _scene(passer=True)
    fit = _fit(spans, 5.0)
    # Strokes 1, 4, 5 only (down, down, up): a steady walk is not ruled out.
    part = CrossFit(centre=(0.0, 0.0), d=5.0, residual=0.1,
                    strokes=(fit.strokes[0], fit.strokes[3], fit.strokes[4]), numbers=(1, 4, 5))
    flow = FlowEngine("dis", "ultrafast", 1)
    assert leader_of(part, (90.0, 150.0), lambda i: frames[i], flow.compute, 1.0, 1.4) is None


def test_spans_reach_the_middle_of_the_gaps() -> None:
    _, spans = _cross_path()
    shrunk = [(a + 2, b - 2) for a, b in spans]  # the detector ends strokes early
    out = stroke_spans(_fit(shrunk, 5.0))
    assert [n for n, _, _ in out] == list(range(1, 8))
    gap = shrunk[1][0] - shrunk[0][1]
    assert out[0][2] == shrunk[0][1] + gap // 2 and out[1][1] == shrunk[1][0] - gap // 2
    assert out[0][1] == shrunk[0][0] - 2 and out[-1][2] == shrunk[-1][1] + 2


@pytest.mark.parametrize("from_map", [True, False])
def test_a_leader_whose_window_sees_no_cross_opens_tentatively_on_the_map(
        monkeypatch: pytest.MonkeyPatch, from_map: bool) -> None:
    # The decoder's side: full-resolution frames (the scene at 2x), the elbow's probe ready.
    frames, spans = _scene(passer=True)
    big = [cv2.resize(f, None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR) for f in frames]
    dec = MBCDecoder(MBCDecoderConfig(leader_from_map=from_map))
    dec._shape = (480, 640)
    dec._buffer.extend((i, i / 30, g) for i, g in enumerate(big))
    lock = dec._make_lock(1, np.array([180.0, 300.0]), 10.0, 6.0)
    probe = _Probe(lock=lock, track_id=1, size=6.0, min_n_full=0.0, t_expire=99.0)
    probe.ready = _fit(spans, 10.0)
    probe.ready_index = len(big) - 1
    # A passer-by spoils the tool's cross in its own window too: it sees no stroke.
    monkeypatch.setattr(dec, "_window_step", lambda *a, **k: (np.zeros(2), None))
    got = dec._leader_probe(probe)
    if not from_map:
        assert got is None
        return
    assert got is not None and got.source == "leader"
    assert got.lock.centre == pytest.approx((400.0, 240.0), abs=8.0)  # R is 36 px
    assert got.ready is not None and got.ready.partial  # a tentative session
    assert got.ready.d == pytest.approx(24.0, rel=0.25)
    # It opens where the cross ended and catches up on the buffered frames after it.
    assert got.in_buffer and got.ready_index == spans[-1][1] < len(big) - 1
