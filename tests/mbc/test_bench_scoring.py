"""How the MBC benchmark scores a clip's events as messages (no rendering: event streams)."""

from __future__ import annotations

from vbc_bench.mbc import _sent_texts, _summarise, default_messages, score_parsed

from vbc_core.bench_messages import bench_messages
from vbc_core.lvu import Symbol, Toggle, session


def test_parsed_scores_read_what_the_receiver_reads(default_grammar):
    g = default_grammar
    msgs = bench_messages(g)
    sent = _sent_texts(g, msgs)
    assert sent is not None and len(sent["M13"]) == 3
    name, lvus, _text = msgs[12]
    ok = score_parsed(g, sent[name], session(lvus, channel="mbc"))
    assert ok["parsed_ok"] and ok["wrong_messages"] == [] and ok["corrections"] == 0
    # one doubtful symbol read one LVU off is mended: the parsed score counts it right
    events = session(lvus, channel="mbc")
    s = events[1]
    events[1] = Symbol(s.lvu + 1, raw=s.lvu + 0.6, confidence=0.2, channel="mbc")
    fixed = score_parsed(g, sent[name], events)
    assert fixed["parsed_ok"] and fixed["corrections"] == 1
    # a stream that reads as another message is a wrong message, not a miss only
    other = score_parsed(g, sent[name], session([1, 1, 1], channel="mbc"))
    assert not other["parsed_ok"] and other["wrong_messages"] == ["Atomic -> Halt"]
    assert score_parsed(g, sent[name], [Toggle(channel="mbc")])["parsed"] == []


def test_stand_in_messages_get_no_parsed_scores(default_grammar):
    assert _sent_texts(default_grammar, default_messages()) is None
    assert _sent_texts(None, bench_messages(default_grammar)) is None


def test_summary_carries_parsed_accuracy_and_wrong_messages():
    msgs = [("M01", [1, 1, 1], "Atomic -> Halt")]
    base = {"message": "M01", "distance": 1.0, "lighting": "nominal", "shifts": 3,
            "correct": 3, "message_ok": True, "corrections": 0}
    clips = [dict(base, distractors=0, parsed_ok=True, wrong_messages=[]),
             dict(base, distractors=2, message_ok=False, parsed_ok=False,
                  wrong_messages=["Atomic -> Yes"])]
    s = _summarise(msgs, clips, (1.0,))["overall"]
    assert s["message_accuracy_parsed"] == 50.0
    assert s["message_accuracy_parsed_without_distractors"] == 100.0
    assert s["wrong_messages"] == 1 and s["clips_with_wrong_messages"] == 1
    plain = _summarise(msgs, [dict(base, distractors=0)], (1.0,))["overall"]
    assert "message_accuracy_parsed" not in plain


def test_decode_clip_times_both_modes_in_wall_and_cpu_seconds():
    """The benchmark's speed figures come from these sums: frames per mode, with the wall
    clock and the CPU time the decoder itself spent (the figure a shared machine cannot
    distort by holding the core)."""
    import numpy as np
    from vbc_bench.mbc import decode_clip
    from vbc_mbc.config import MBCDecoderConfig

    rng = np.random.default_rng(3)
    base = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    frames = [(i, i / 30.0, base) for i in range(20)]
    res = decode_clip(iter(frames), MBCDecoderConfig())
    assert res["n_search"] == 20 and res["n_roi"] == 0
    assert res["t_search"] > 0 and res["c_search"] > 0 and res["c_roi"] == 0.0
    assert res["events"] == []
