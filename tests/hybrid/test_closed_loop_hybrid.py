"""Closed loop: encode -> camera simulator (arm + blinking LED) -> hybrid decoder.

A one-symbol redundant session at 2 m (about 300 frames, so the file stays short), decoded
with the default settings: both channels must read it and the fused channel must report
agreement.
"""

from __future__ import annotations

from vbc_hybrid.decoder import make_decoder
from vbc_hybrid.encoder import encode
from vbc_hybrid.simulate import iter_hybrid_frames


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
