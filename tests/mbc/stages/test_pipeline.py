"""``StagedDecoder`` end to end through ``process`` / ``finish``, and as ``vbc`` runs it."""

from __future__ import annotations

import json

import numpy as np
import pytest
from vbc_mbc.inputs import DecoderInputError
from vbc_mbc.plugin import make_decoder
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.cli import main
from vbc_core.interfaces import Decoder
from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle


def _decode(frames, dec=None):
    dec = dec or StagedDecoder()
    events = []
    for i, t, f in frames:
        events.extend(dec.process(f, t, i))
    return dec, events, dec.finish()


def test_a_clean_session_is_read_whole(session_clip):
    dec, events, last = _decode(session_clip.frames)
    events += last
    opens = [e for e in events if isinstance(e, Toggle) and e.info.get("opens")]
    closes = [e for e in events if isinstance(e, Toggle) and not e.info.get("opens")]
    assert len(opens) == 1 and len(closes) == 1
    assert [e.lvu for e in events if isinstance(e, Symbol)] == session_clip.truth.lvus
    assert not [e for e in events if isinstance(e, SignalLost)]
    assert all(e.channel == "mbc" for e in events)
    assert events.index(opens[0]) < events.index(closes[0]) == len(events) - 1
    # the session opened after the cross was drawn, and the window was read alone since
    assert opens[0].frame >= session_clip.segments("tc_open")[-1]["frame_end"]
    assert not dec.locked and dec.frames_roi > 0 and dec.sessions_opened == 1
    rows = dec.trace()
    assert [r["kind"] for r in rows].count("cross") == 7
    assert [r["lvu"] for r in rows if r["kind"] == "arc"] == session_clip.truth.lvus


def test_a_stream_cut_mid_session_keeps_what_was_read(session_clip):
    cut = session_clip.segments("lead_out")[0]["frame_start"] - 2
    dec = StagedDecoder()
    events = []
    for i, t, f in session_clip.frames[:cut]:
        events.extend(dec.process(f, t, i))
    assert dec.locked
    last = dec.finish()
    got = [e.lvu for e in events + last if isinstance(e, Symbol)]
    # the last arc had ended, but nothing after it showed that: it is a Gap, not a guess
    assert got == session_clip.truth.lvus[:-1]
    assert any(isinstance(e, Gap) for e in last) and isinstance(last[-1], SignalLost)
    assert "stream ended" in last[-1].reason
    assert not dec.locked


def test_people_walking_through_an_empty_view_open_no_session(crowd_clip):
    _, events, last = _decode(crowd_clip.frames)
    assert events + last == []


def test_bad_input_is_one_clear_error(session_clip):
    dec = StagedDecoder()
    frame = session_clip.frames[0][2]
    with pytest.raises(DecoderInputError, match="8-bit"):
        dec.process(frame.astype(np.float32), 0.0, 0)
    dec.process(frame, 1.0, 0)
    with pytest.raises(DecoderInputError, match="backwards"):
        dec.process(frame, 0.5, 1)
    with pytest.raises(DecoderInputError, match="size"):
        dec.process(frame[:100], 2.0, 2)


def test_the_factory_builds_it_as_a_decoder_and_refuses_unknown_ones():
    dec = make_decoder(decoder="staged")
    assert isinstance(dec, StagedDecoder) and isinstance(dec, Decoder)
    with pytest.raises(ValueError, match="removed"):
        make_decoder(decoder="legacy")
    with pytest.raises(ValueError, match="unknown mbc decoder"):
        make_decoder(decoder="neural")
    with pytest.raises(ValueError, match="search"):
        make_decoder(decoder="staged", search={"scale": 7.0})


def test_vbc_decode_runs_it_with_decoder_staged(session_clip, tmp_path, capsys):
    import cv2

    out = tmp_path / "s.mp4"
    gt = session_clip.truth
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"mp4v"), gt.fps,
                             (gt.width, gt.height))
    for _, _, f in session_clip.frames:
        writer.write(f)
    writer.release()
    capsys.readouterr()
    main(["decode", "--modality", "mbc", "--decoder", "staged", str(out), "--json",
          "--no-progress"])
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [x["event"] for x in lines if x["event"] in ("session_start", "symbol",
                                                        "session_end")] == \
        ["session_start", "symbol", "symbol", "session_end"]
    assert [x["lvu"] for x in lines if x["event"] == "symbol"] == gt.lvus
    # an unknown decoder name: one error line naming it, non-zero exit
    assert main(["decode", "--modality", "mbc", "--decoder", "neural", str(out),
                 "--no-progress"]) != 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "unknown mbc decoder 'neural'" in err[0]
