"""The search stage: full frames in, the sender's opening cross out as a candidate."""

from __future__ import annotations

from vbc_mbc.stages.config import SearchConfig
from vbc_mbc.stages.search import SearchStage


def _candidates(frames, stage=None):
    stage = stage or SearchStage()
    return [c for i, t, g in frames if (c := stage.update(g, t, i)) is not None]


def test_the_opening_cross_is_proposed_where_and_when_it_was_drawn(session_clip):
    found = _candidates(session_clip.grey)
    assert found, "no candidate"
    cand = found[0]
    gt = session_clip.truth
    opening = session_clip.segments("tc_open")
    assert cand.frame_end - opening[-1]["frame_end"] in range(-3, 4)
    assert cand.index >= cand.frame_end  # proposed once its last stroke ended
    assert abs(cand.d / gt.d_px - 1.0) < 0.25
    # where: the search places the cross by the arm's fast blob, within the window's pad
    dx, dy = (cand.centre[0] - gt.roi_centre_px[0], cand.centre[1] - gt.roi_centre_px[1])
    assert (dx * dx + dy * dy) ** 0.5 < 3 * gt.d_px
    # every matched stroke lies in one of the cross's strokes
    for f0, f1 in cand.strokes:
        assert any(s["frame_start"] - 3 <= f0 and f1 <= s["frame_end"] + 3 for s in opening)


def test_reset_forgets_the_tracks(session_clip):
    stage = SearchStage()
    assert _candidates(session_clip.grey[:140], stage)
    stage.reset()
    assert stage.tracks == []
    # the rest of the clip after a reset: at most the closing cross
    rest = _candidates(session_clip.grey[140:], stage)
    closing = session_clip.segments("tc_close")
    assert all(c.frame_start >= closing[0]["frame_start"] - 3 for c in rest)


def test_a_still_view_proposes_nothing(session_clip):
    still = [(i, i / 30.0, session_clip.grey[0][2]) for i in range(60)]
    assert _candidates(still) == []


def test_whole_crosses_only_when_partial_ones_are_off(session_clip):
    found = _candidates(session_clip.grey, SearchStage(SearchConfig(partial_min_strokes=0)))
    assert found and all(len(c.strokes) >= 5 for c in found)


def test_the_search_flow_patch_stride_is_the_presets_unless_set(session_clip):
    """``patch_stride`` 0 is the DIS preset's own (4 for ultrafast); another stride
    computes another flow."""
    frames = session_clip.grey[40:70]

    def flows(cfg):
        stage = SearchStage(cfg)
        out = []
        for i, t, g in frames:
            stage.update(g, t, i)
            out.append(stage.last_flow[0].copy())
        return out

    default, four, eight = (flows(SearchConfig(patch_stride=s)) for s in (0, 4, 8))
    assert any(f.size for f in default)
    assert all(a.shape == b.shape and (a == b).all() for a, b in zip(default, four, strict=True))
    assert any(a.shape != b.shape or not (a == b).all()
               for a, b in zip(default, eight, strict=True))
