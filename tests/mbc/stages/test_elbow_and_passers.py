"""Two staged features on synthetic frames, through the stages' interfaces:

* the elbow: at 1 m the arm's elbow is a blob of its own that draws a cross a third of the
  tool's size, ending a frame or two before it. Probes that saw a whole cross wait
  ``probe_wait_frames`` for a larger one (``ProbeSet.update``), and the search holds a
  track's whole cross while a probe ``probe_larger`` times its size is under way
  (``probe_hold``, ``SearchStage.update``): the tool's cross is proposed, not the elbow's;
* the window's passer-by measures (``WindowStage.update``): motion faster than a sender
  (``max_speed``) is left out of the sender's blob with ``intruder_margin`` px around it,
  ``intruded`` says such a region of ``intruder_min_px`` px is in the window, and corners
  are then not seeded on the blob.

The frames are drawn here (textured squares moved over a noisy flat background), fixed
seeds: the paths are exact, so the assertions can be tight.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from vbc_mbc.params import MotionParams
from vbc_mbc.stages.config import SearchConfig, WindowConfig
from vbc_mbc.stages.frames import FrameBuffer
from vbc_mbc.stages.probes import Hypothesis, ProbeSet
from vbc_mbc.stages.search import SearchStage
from vbc_mbc.stages.window import WindowStage, window_box
from vbc_mbc.toggle import CROSS_POINTS

H, W = 240, 320
DT = 1.0 / 30.0
MOVE, REST = 11, 4  # frames per cross stroke and per rest, as the simulator draws a cross


def _texture(size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(20, 235, (size, size)).astype(np.uint8)


def _cross_path(centre, d: float, start: int, frames: int) -> np.ndarray:
    """(frames, 2) positions: at the top tip, then the cross's seven strokes (``MOVE``
    frames each, ``REST`` between) from frame ``start``, then at rest at the centre."""
    c = np.asarray(centre, float)
    pts = [c + d * CROSS_POINTS[0]] * start
    for j in range(7):
        a, b = c + d * CROSS_POINTS[j], c + d * CROSS_POINTS[j + 1]
        pts += list(a + (b - a) * (np.arange(1, MOVE + 1) / MOVE)[:, None])
        pts += [b] * REST
    pts += [c] * max(0, frames - len(pts))
    return np.asarray(pts[:frames])


def _frames(movers, frames: int, seed: int = 3):
    """Grey frames with each mover (texture, (frames, 2) top-left positions or a callable
    index -> position or None) drawn at its sub-pixel place over a flat background with a
    little noise."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(frames):
        g = np.clip(120 + rng.normal(0, 1.5, (H, W)), 0, 255).astype(np.uint8)
        for tex, path in movers:
            p = path(i) if callable(path) else path[i]
            if p is None:
                continue
            m = np.float32([[1, 0, p[0]], [0, 1, p[1]]])
            cv2.warpAffine(tex, m, (W, H), dst=g, flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_TRANSPARENT)
        out.append((i, i * DT, g))
    return out


# -- the elbow ------------------------------------------------------------------------------

TOOL_C, TOOL_D, ELBOW_C, ELBOW_D = (80.0, 120.0), 18.0, (250.0, 120.0), 6.0
START = 15


def _elbow_scene(frames: int = 170):
    """The tool's cross and, apart, the elbow's (a third of its size) ending 2 frames
    before it; each mover a textured square whose centre follows its path."""
    tool = _cross_path(TOOL_C, TOOL_D, START, frames) - 16.0  # a 32 px square's corner
    elbow = _cross_path(ELBOW_C, ELBOW_D, START - 2, frames) - 5.0  # a 10 px square's
    return _frames([(_texture(32, 1), tool), (_texture(10, 2), elbow)], frames)


def _hypothesis(centre, d: float, start: int) -> Hypothesis:
    """What a search track's strokes 3 and 4 of the cross (right, down) would propose."""
    f3 = start + 2 * (MOVE + REST)
    f4_end = start + 3 * (MOVE + REST) + MOVE
    return Hypothesis(centre=centre, d=d, first=2, count=2, t_start=f3 * DT,
                      t_end=f4_end * DT, frame_start=f3, track_id=1, size=5.0)


def _probe_candidates(wait: int):
    frames = _elbow_scene()
    cfg = dataclasses.replace(SearchConfig(), probe_wait_frames=wait)
    probes = ProbeSet(cfg, WindowConfig(), cfg.cross_params())
    buffer = FrameBuffer(400)
    found = []
    at = START + 4 * (MOVE + REST)  # both probes open after stroke 4
    for i, t, g in frames:
        buffer.push(i, t, g)
        if i == at:
            assert probes.propose(_hypothesis(TOOL_C, TOOL_D, START), t, DT, (H, W),
                                  buffer.since)
            assert probes.propose(_hypothesis(ELBOW_C, ELBOW_D, START - 2), t, DT, (H, W),
                                  buffer.since)
        if probes.probes:
            cand = probes.update(g, t, i)
            if cand is not None:
                found.append((i, cand))
    return found


def tool_end() -> int:
    """The tool's last cross stroke's last moving frame."""
    return START + 6 * (MOVE + REST) + MOVE - 1


def test_probes_wait_for_the_larger_cross_the_tool_draws_beside_the_elbow():
    """The elbow's probe sees its whole cross first; the set waits ``probe_wait_frames``
    and proposes the tool's, where the tool drew it. Without the wait the elbow's cross,
    a third of the size, is proposed first."""
    found = _probe_candidates(wait=SearchConfig().probe_wait_frames)
    assert found, "no cross proposed"
    _, first = found[0]
    assert first.d == pytest.approx(TOOL_D, rel=0.15)
    # placed on the tool's cross (the corners' offset moves it within the tool's square)
    assert np.hypot(*(np.asarray(first.centre) - TOOL_C)) < TOOL_D
    assert len(first.strokes) >= 6 and abs(first.frame_end - tool_end()) <= 3
    hasty = _probe_candidates(wait=0)
    assert hasty[0][1].d == pytest.approx(ELBOW_D, rel=0.2)
    assert hasty[0][0] < found[0][0]


def test_a_probe_sized_for_a_stride_does_not_cover_the_senders_cross_beside_it():
    """A probe sized for a passer-by's stride (3.5 d, proposed by a person's two strides
    behind the sender) is live over the tool's cross. It takes only a cross of its own size
    (``explains``), so it must not keep the tool's probe from opening there: the tool's
    probe opens and proposes the tool's cross. (Before, any probe within two of the larger
    stroke lengths covered the place, whatever its size, and the cross was never seen.)"""
    frames = _elbow_scene(frames=tool_end() + 15)
    cfg = SearchConfig()
    probes = ProbeSet(cfg, WindowConfig(), cfg.cross_params())
    buffer = FrameBuffer(400)
    stride = dataclasses.replace(_hypothesis((TOOL_C[0] + 12.0, TOOL_C[1] + 8.0),
                                             3.5 * TOOL_D, START), track_id=2, size=20.0)
    at = START + 4 * (MOVE + REST)
    found = []
    for i, t, g in frames:
        buffer.push(i, t, g)
        if i == at - 6:
            assert probes.propose(stride, t, DT, (H, W), buffer.since)
        if i == at:
            assert probes.propose(_hypothesis(TOOL_C, TOOL_D, START), t, DT, (H, W),
                                  buffer.since), "the stride's probe covered the tool's"
        if probes.probes:
            cand = probes.update(g, t, i)
            if cand is not None:
                found.append(cand)
    assert found, "no cross proposed"
    assert found[0].d == pytest.approx(TOOL_D, rel=0.15)
    assert np.hypot(*(np.asarray(found[0].centre) - TOOL_C)) < TOOL_D


def _search_candidates(hold: float):
    """The search over the elbow scene, the tool's first three strokes hidden from it (an
    ``unchanged`` box over the tool, as a passer-by breaks the tool's track): the elbow's
    track sees a whole cross, the tool's only its last strokes, which open a probe."""
    frames = _elbow_scene()
    cfg = dataclasses.replace(SearchConfig(), probe_hold=hold)
    buffer = FrameBuffer(400)
    search = SearchStage(cfg, buffer.since, WindowConfig())
    hidden = np.zeros((H, W), np.uint8)
    x, y, r = int(TOOL_C[0]), int(TOOL_C[1]), int(TOOL_D) + 20
    hidden[y - r:y + r, x - r:x + r] = 1
    until = START + 3 * (MOVE + REST)
    found = []
    for i, t, g in frames:
        buffer.push(i, t, g)
        cand = search.update(g, t, i, hidden if i <= until else None)
        if cand is not None:
            found.append((i, cand))
    return found


def test_the_search_holds_the_elbows_cross_while_the_tools_probe_is_under_way():
    """The elbow's track completes its cross first; the search holds it while the tool's
    probe (three times its size) is under way and proposes the tool's cross. Without the
    hold (``probe_hold`` 0) the elbow's cross is proposed first (the search measures it
    at its coarse scale: 8 px for 6)."""
    found = _search_candidates(SearchConfig().probe_hold)
    assert found, "no cross proposed"
    first = found[0][1]
    assert first.d == pytest.approx(TOOL_D, rel=0.15)
    assert np.hypot(*(np.asarray(first.centre) - TOOL_C)) < TOOL_D
    hasty = _search_candidates(0.0)
    i, elbow = hasty[0]
    assert elbow.d < TOOL_D / SearchConfig().probe_larger
    assert np.hypot(*(np.asarray(elbow.centre) - ELBOW_C)) < 2 * ELBOW_D
    assert i < found[0][0]


# -- the window's passer-by measures --------------------------------------------------------

D = 12.0  # the cross's stroke (px): max_speed 12 d/s is 4.8 px/frame at 30 fps
CENTRE = (160.0, 120.0)


def _window(**config) -> WindowStage:
    cfg = WindowConfig(**config)
    box = window_box(CENTRE, D, 5.0, (H, W), cfg, MotionParams())
    return WindowStage(box, D, (CENTRE[0] - 20.0, CENTRE[1]), cfg, MotionParams(), DT)


def _passer_scene(frames: int = 60, passer_from: int = 20):
    """The tool (a 10 px square) at rest, then a move 40 px right at 1.6 px/frame (well
    under a sender's top speed); a person-sized block (30 x 60 px) sweeps through the
    window 25 px below it at 9 px/frame (faster than any sender) from frame
    ``passer_from``."""
    tool = np.array([(CENTRE[0] - 20.0, CENTRE[1])] * frames)
    tool[25:50] = np.linspace(tool[24], tool[24] + (40.0, 0.0), 26)[1:]
    tool[50:] = tool[49]

    def passer(i: int):
        if i < passer_from:
            return None
        return (CENTRE[0] - 90.0 + 9.0 * (i - passer_from), CENTRE[1] + 30.0)

    people = np.random.default_rng(9).integers(20, 235, (60, 30)).astype(np.uint8)
    movers = [(_texture(10, 4), tool - 5.0), (people, passer)]
    return tool, _frames(movers, frames, seed=5)


def _run(stage: WindowStage, frames):
    strokes, intruded, sources = [], [], []
    for i, t, g in frames:
        strokes += stage.update(stage.crop(g), t, i)
        intruded.append(stage.intruded)
        sources.append(stage.source)
    return strokes + stage.flush(), intruded, sources


def test_a_passer_by_faster_than_a_sender_is_flagged_and_kept_off_the_tool():
    """The block is flagged while it is in the window, never before, and the tool's one
    move is one stroke. With the measure off (``intruder_margin`` 0) the dense flow's blob
    takes in the block's smeared rim: a move is cut while the tool is still at rest, and
    the tool point ends farther off (measured on this scene: 11.8 px against 21.2)."""
    tool, frames = _passer_scene()
    stage = _window()
    strokes, intruded, _ = _run(stage, frames)
    x0, _, x1, _ = stage.box
    inside = [i for i in range(20, len(frames))
              if CENTRE[0] - 90.0 + 9.0 * (i - 20) + 30 > x0
              and CENTRE[0] - 90.0 + 9.0 * (i - 20) < x1]
    assert inside
    assert sum(intruded[i] for i in inside) >= len(inside) // 2
    assert not any(intruded[:20])
    moves = [s for s in strokes if s.chord > 0.5 * D]
    assert len(moves) == 1 and moves[0].frame_start >= 23  # the tool moves from frame 25
    err = np.hypot(*(stage.point - tool[-1]))
    off = _window(intruder_margin=0)
    off_strokes, _, _ = _run(off, frames)
    off_moves = [s for s in off_strokes if s.chord > 0.5 * D]
    assert len(off_moves) == 2 and off_moves[0].frame_end < 25  # cut while at rest
    assert np.hypot(*(off.point - tool[-1])) > 1.5 * err


def test_no_passer_by_no_flag_and_the_measure_can_be_switched_off():
    _, frames = _passer_scene(passer_from=10_000)  # the block never comes
    _, intruded, _ = _run(_window(), frames)
    assert not any(intruded)
    _, frames = _passer_scene()
    _, intruded, _ = _run(_window(intruder_margin=0), frames)
    assert not any(intruded)  # off: the block is never flagged


def test_no_corners_are_seeded_while_a_passer_by_is_in_the_window():
    """With the block in the window when the tool starts moving, the dense flow follows
    the tool (corners seeded on a blob beside a passer-by may be the passer-by's); with
    the measure off, corners are seeded at once."""
    def first_corners(stage: WindowStage, frames) -> int:
        _, _, sources = _run(stage, frames)
        return next(i for i, s in enumerate(sources) if s == "corners")

    _, frames = _passer_scene(passer_from=18)
    guarded = first_corners(_window(), frames)
    unguarded = first_corners(_window(intruder_margin=0), frames)
    assert unguarded < guarded
