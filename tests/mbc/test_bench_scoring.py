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
    from vbc_mbc.stages.config import StagedConfig

    rng = np.random.default_rng(3)
    base = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    frames = [(i, i / 30.0, base) for i in range(20)]
    res = decode_clip(iter(frames), StagedConfig())
    assert res["n_search"] == 20 and res["n_roi"] == 0
    assert res["t_search"] > 0 and res["c_search"] > 0 and res["c_roi"] == 0.0
    assert res["events"] == []


def _sender_session(lvus, sender, centre, frame0):
    """One sender's exact session: its Toggles name its window, its symbols their frames."""
    info = {"opens": True, "roi_centre_px": centre, "window_px": (0, 0, 1, 1), "d_px": 6.0}
    evs = [Toggle(frame=frame0, channel="mbc", info=info, sender=sender)]
    evs += [Symbol(k, frame_start=frame0 + 10 * (i + 1), frame_end=frame0 + 10 * (i + 1) + 8,
                   channel="mbc", sender=sender) for i, k in enumerate(lvus)]
    return evs + [Toggle(frame=frame0 + 10 * (len(lvus) + 2), channel="mbc", sender=sender,
                         info={"opens": False})]


def test_two_senders_are_scored_each_on_its_own_window(default_grammar):
    from vbc_bench.mbc import score_senders

    g = default_grammar
    (n1, lv1, _), (n2, lv2, _) = bench_messages(g)[:2]
    sent = _sent_texts(g, bench_messages(g))
    assert sent is not None

    def truth(lvus, window, frame0):
        return {"window_px": window, "px_per_m": 200.0, "distance": 3.0,
                "shifts": [{"lvu": k, "frame_start": frame0 + 10 * (i + 1),
                            "frame_end": frame0 + 10 * (i + 1) + 8}
                           for i, k in enumerate(lvus)]}

    tr = [truth(lv1, [100.0, 200.0], 0), truth(lv2, [400.0, 200.0], 500)]
    both = (_sender_session(lv1, "s2", (105.0, 198.0), 0)
            + _sender_session(lv2, "s1", (398.0, 203.0), 500))
    got = score_senders(tr, both, g, {0: sent[n1], 1: sent[n2]})
    assert got["both_ok"] and got["wrong_messages"] == 0
    assert [r["sender"] for r in got["senders"]] == ["s2", "s1"]
    # the second sender's session read on the first's window, and nothing where it is
    swapped = (_sender_session(lv1, "s1", (105.0, 198.0), 0)
               + _sender_session(lv2, "s2", (150.0, 200.0), 500))
    bad = score_senders(tr, swapped, g, {0: sent[n1], 1: sent[n2]})
    assert not bad["both_ok"] and bad["senders"][1]["sender"] is None
    assert bad["wrong_messages"] == 1  # what s2 read its sender did not send
