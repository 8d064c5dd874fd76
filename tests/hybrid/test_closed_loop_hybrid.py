"""Closed loop: encode -> camera simulator (arm + blinking LED) -> hybrid decoder.

A one-symbol redundant session at 2 m (about 300 frames, so the file stays short), decoded
with the default settings: both channels must read it and the fused channel must report
agreement.
"""

from __future__ import annotations

import cv2
from vbc_hybrid.decoder import make_decoder
from vbc_hybrid.encoder import encode
from vbc_hybrid.simulate import iter_hybrid_frames, render_session


def _kinds(events, channel):
    return [(type(e).__name__, getattr(e, "lvu", None)) for e in events if e.channel == channel]


def test_hybrid_redundant_session_decodes_on_both_channels():
    session = encode([1])
    dec = make_decoder(fps=30.0, mode="redundant")
    events = []
    for i, t, f in iter_hybrid_frames(session, distance=2.0, seed=1):
        events += dec.process(f, t, i)
    events += dec.finish()
    want = [("Toggle", None), ("Symbol", 1), ("Toggle", None)]
    assert _kinds(events, "lbc") == want
    assert _kinds(events, "mbc") == want
    fused = [e for e in events if e.channel == "hybrid"]
    assert _kinds(events, "hybrid") == want
    assert fused[-1].info["cross_check"]["agree"]


def _decode_file(path, **options):
    """Decode a written clip frame by frame, as ``vbc decode`` does (the file is the interface)."""
    cap = cv2.VideoCapture(str(path))
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    dec = make_decoder(fps=fps, **options)
    events, i = [], 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        events += dec.process(frame, i / fps, i)
        i += 1
    cap.release()
    return events + dec.finish()


def test_independent_channels_through_an_mp4(tmp_path):
    """``vbc simulate "Atomic -> Halt" --modality hybrid --lbc-message "Atomic -> Yes"
    --distance 2``: two messages, one per channel. The LED's bloom, smeared by the moving arm
    and the codec's chroma, fell below the search's saturation threshold and the light
    decoder lost two pulses of the 4 (it read [1, 2, 1]); the locked window now accepts a
    paler bloom around a saturated core."""
    render_session(encode([1, 1, 1]), tmp_path / "x.mp4", lbc_lvus=[1, 4, 2], distance=2.0)
    events = _decode_file(tmp_path / "x.mp4")
    assert _kinds(events, "lbc") == [("Toggle", None), ("Symbol", 1), ("Symbol", 4),
                                     ("Symbol", 2), ("Toggle", None)]
    assert _kinds(events, "mbc") == [("Toggle", None), ("Symbol", 1), ("Symbol", 1),
                                     ("Symbol", 1), ("Toggle", None)]
    assert not [e for e in events if e.channel == "hybrid"]  # two messages: never fused
