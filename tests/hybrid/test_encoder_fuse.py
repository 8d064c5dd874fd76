"""Hybrid encoder output and the redundant-mode cross-check (pure event logic, fast)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_hybrid.encoder import HybridEncodeError, encode, led_schedule_path, static_trajectory
from vbc_hybrid.fuse import FuseError, Fuser, fuse_symbols

from vbc_core.lvu import Gap, SignalLost, Symbol, Toggle


def test_redundant_and_independent_sessions(tmp_path):
    same = encode([3, 1, 2])
    assert same.redundant and same.lvus == same.lbc_lvus == (3, 1, 2)
    other = encode([3, 1, 2], lbc_lvus=[1, 1])
    assert not other.redundant and other.lbc_lvus == (1, 1)
    assert other.duration == max(other.trajectory.duration, other.schedule.duration)
    out = same.write_csv(tmp_path / "s.csv")
    assert out.read_text().splitlines()[0] == "t,x,y"
    assert led_schedule_path(out).read_text().splitlines()[0] == "t,on"
    summary = same.summary()
    assert summary["mbc"]["symbols"] == 3 and summary["lbc"]["symbols"] == 3


@pytest.mark.parametrize("bad", [[], [0], [1, -2], [True]])
def test_bad_lvus(bad):
    with pytest.raises(HybridEncodeError):
        encode(bad)


def test_static_trajectory_holds_still():
    tr = static_trajectory(2.5, (0.01, -0.02))
    assert tr.duration == pytest.approx(2.5)
    assert (tr.position([0.0, 1.0, 9.0]) == [0.01, -0.02]).all()


def _session(ch, lvus, t0, conf=None, close=True, lost=False):
    evs = [Toggle(t=t0, frame=int(t0 * 30), channel=ch)]
    for i, k in enumerate(lvus):
        c = 1.0 if conf is None else conf[i]
        evs.append(Symbol(k, raw=float(k), confidence=c, t_start=t0 + i + 1, t_end=t0 + i + 1.5,
                          channel=ch))
    if lost:
        evs.append(SignalLost("gone", t=t0 + len(lvus) + 2, channel=ch))
    elif close:
        evs.append(Toggle(t=t0 + len(lvus) + 2, channel=ch))
    return evs


def _time(e):
    return e.t_end if isinstance(e, Symbol | Gap) else e.t


def _with_gap(evs, after):
    """``evs`` with a Gap right after its symbol ``after``."""
    sym = [e for e in evs if isinstance(e, Symbol)][after]
    gap = Gap("hidden", t_start=sym.t_end + 0.1, t_end=sym.t_end + 0.4, channel=sym.channel)
    i = evs.index(sym) + 1
    return evs[:i] + [gap] + evs[i:]


def _run(fuser, *streams):
    """Feed events in time order; returns the fused events."""
    evs = sorted((e for s in streams for e in s), key=_time)
    out = []
    for e in evs:
        out += fuser.feed(e, _time(e))
    return out + fuser.finish(1e9)


def _lvus(evs):
    return [e.lvu for e in evs if isinstance(e, Symbol)]


def test_agreeing_channels_fuse_to_one_session():
    out = _run(Fuser("redundant"), _session("mbc", [2, 1, 3], 0.0), _session("lbc", [2, 1, 3], 0.3))
    assert [type(e) for e in out] == [Toggle, Symbol, Symbol, Symbol, Toggle]
    assert all(e.channel == "hybrid" for e in out) and _lvus(out) == [2, 1, 3]
    check = out[-1].info["cross_check"]
    assert check["agree"] and check["disagreements"] == []


def test_disagreement_is_reported_and_soft_information_decides():
    mbc = _session("mbc", [2, 4, 3], 0.0, conf=[0.9, 0.2, 0.9])  # unsure of its 4
    lbc = _session("lbc", [2, 1, 3], 0.1, conf=[0.9, 0.95, 0.9])
    out = _run(Fuser("redundant"), mbc, lbc)
    assert _lvus(out) == [2, 1, 3]
    check = out[-1].info["cross_check"]
    assert not check["agree"]
    assert check["disagreements"] == [{"position": 1, "mbc": 4, "lbc": 1, "chosen": 1,
                                       "confidence": {"mbc": 0.2, "lbc": 0.95}}]
    # the other way round: the motion channel is the sure one
    out = _run(Fuser("redundant"), _session("mbc", [2, 4, 3], 0.0, conf=[1, 0.95, 1]),
               _session("lbc", [2, 1, 3], 0.1, conf=[1, 0.1, 1]))
    assert _lvus(out) == [2, 4, 3]


def test_two_sure_or_two_doubtful_readings_that_differ_are_not_fused():
    for conf in (0.5, 0.3):
        a = Symbol(2, raw=2.0, confidence=conf, channel="mbc")
        b = Symbol(3, raw=3.0, confidence=conf, channel="lbc")
        fused, report = fuse_symbols(a, b)
        assert fused is None and report is not None and report["chosen"] is None
    # in a session: the conflict is reported as a gap there, the agreeing symbols stay
    out = _run(Fuser("redundant"), _session("mbc", [2, 4, 3], 0.0, conf=[1, 0.9, 1]),
               _session("lbc", [2, 1, 3], 0.1, conf=[1, 0.95, 1]))
    assert _lvus(out) == [2, 3]
    gap = next(e for e in out if isinstance(e, Gap))
    assert gap.channel == "hybrid" and "disagree at symbol 1" in gap.reason
    assert not out[0].info["cross_check"]["agree"]  # reported on the opening Toggle too


def test_a_parser_refuses_the_message_a_conflict_breaks(default_grammar):
    from vbc_core.grammar.parser import MessageDecoded, ParseError, Parser

    g = default_grammar
    halt = [1, 1, 1]  # Atomic -> Halt; the light channel sure of a 2 in the middle
    out = _run(Fuser("redundant"), _session("mbc", halt, 0.0),
               _session("lbc", [1, 2, 1], 0.0))
    p = Parser(g, channel="hybrid")
    parsed = p.feed_all(out) + p.close()
    assert not any(isinstance(e, MessageDecoded) for e in parsed)
    assert any(isinstance(e, ParseError) and e.kind == "symbols_missing" for e in parsed)


def test_auto_mode_does_not_fuse_two_different_messages():
    out = _run(Fuser("auto"), _session("mbc", [2, 1, 3, 4], 0.0),
               _session("lbc", [5, 5, 1, 1], 0.0))
    assert out == []
    out = _run(Fuser("auto"), _session("mbc", [2, 1, 3, 4], 0.0), _session("lbc", [2, 1], 0.0))
    assert out == []  # different lengths: independent sessions
    out = _run(Fuser("auto"), _session("mbc", [2, 1, 3, 4], 0.0), _session("lbc", [2, 1, 3, 4], 0))
    assert _lvus(out) == [2, 1, 3, 4]


def test_independent_mode_never_fuses():
    assert _run(Fuser("independent"), _session("mbc", [1], 0), _session("lbc", [1], 0)) == []


def test_length_mismatch_takes_the_clean_channel():
    out = _run(Fuser("redundant"), _session("mbc", [2, 1], 0.0, lost=True),
               _session("lbc", [2, 1, 3], 0.0))
    assert _lvus(out) == [2, 1, 3]
    assert out[-1].info["cross_check"]["chosen"] == "lbc"
    assert out[-1].info["cross_check"]["length_mismatch"]
    # both closed cleanly: they contradict each other, nothing is read, a gap says why
    out = _run(Fuser("redundant"), _session("mbc", [2, 1], 0.0),
               _session("lbc", [2, 1, 3], 0.0))
    assert _lvus(out) == [] and out[-1].info["cross_check"]["chosen"] is None
    assert [type(e).__name__ for e in out] == ["Toggle", "Gap", "Toggle"]


def test_a_gap_stays_unless_the_other_channel_read_every_symbol():
    # the motion channel missed a symbol behind a passer-by; the light read all three
    mbc = _with_gap(_session("mbc", [2, 3], 0.0), 0)
    out = _run(Fuser("redundant"), mbc, _session("lbc", [2, 1, 3], 0.0))
    assert _lvus(out) == [2, 1, 3] and not any(isinstance(e, Gap) for e in out)
    assert out[-1].info["cross_check"]["chosen"] == "lbc"
    # the same count on both (the gap hid nothing the light did not see): fused, no gap
    out = _run(Fuser("redundant"), _with_gap(_session("mbc", [2, 1, 3], 0.0), 0),
               _session("lbc", [2, 1, 3], 0.0))
    assert _lvus(out) == [2, 1, 3] and not any(isinstance(e, Gap) for e in out)
    # alone, or with a gap on both channels, the gap goes out where it was
    out = _run(Fuser("redundant", wait_s=1.0), _with_gap(_session("mbc", [2, 3], 0.0), 0))
    assert [type(e).__name__ for e in out] == ["Toggle", "Symbol", "Gap", "Symbol", "Toggle"]
    assert all(e.channel == "hybrid" for e in out)
    out = _run(Fuser("redundant"), _with_gap(_session("mbc", [2, 3], 0.0), 0),
               _with_gap(_session("lbc", [2, 1], 0.0), 1))
    # both channels' gaps, and their conflict on the second symbol (3 against 1)
    gaps = [e.reason for e in out if isinstance(e, Gap)]
    assert len(gaps) == 3 and sum("disagree at symbol 1" in r for r in gaps) == 1


def test_missing_channel_waits_then_reports():
    f = Fuser("redundant", wait_s=5.0)
    out = []
    for e in _session("lbc", [1, 2], 0.0):  # closes at t=4
        out += f.feed(e, _time(e))
    assert out == []
    assert f.poll(8.0) == []  # 4 s after the close: still waiting for the motion channel
    late = f.poll(9.5)
    assert _lvus(late) == [1, 2] and late[-1].info["cross_check"]["missing"] == "mbc"


def test_open_other_channel_is_waited_for_beyond_the_timeout():
    f = Fuser("redundant", wait_s=1.0)
    out = []
    for e in _session("lbc", [1], 0.0):  # closes at t=3
        out += f.feed(e, _time(e))
    out += f.feed(Toggle(t=2.0, channel="mbc"), 2.0)  # motion opened, still running
    assert f.poll(20.0) == []
    out += f.feed(Symbol(1, channel="mbc", t_start=5, t_end=6), 6.0)
    out += f.feed(Toggle(t=25.0, channel="mbc"), 25.0)
    assert _lvus(out) == [1] and out[-1].info["cross_check"]["agree"]


def test_sessions_that_do_not_overlap_are_not_paired():
    out = _run(Fuser("redundant", wait_s=0.0), _session("mbc", [1], 0.0),
               _session("lbc", [2], 100.0))
    assert [e.info["cross_check"].get("missing") for e in out
            if isinstance(e, Toggle) and e.info.get("opens") is False] == ["lbc", "mbc"]


def test_a_lone_lost_session_is_not_repeated_on_the_fused_channel():
    # a spurious motion session that never closed, long before the real (light) one
    out = _run(Fuser("redundant", wait_s=1.0), _session("mbc", [4], 0.0, lost=True),
               _session("lbc", [2, 1], 50.0))
    assert _lvus(out) == [2, 1]
    assert [e.channel for e in out] == ["hybrid"] * 4


def test_bad_fuser_options():
    with pytest.raises(FuseError):
        Fuser("both")
    with pytest.raises(FuseError):
        Fuser(wait_s=-1)
    with pytest.raises(FuseError):
        Fuser(trust=0.0)


readings = st.lists(st.tuples(st.integers(1, 6), st.integers(1, 6), st.floats(0, 1),
                              st.floats(0, 1)), min_size=1, max_size=12)


@settings(max_examples=150, deadline=None)
@given(readings)
def test_the_fused_session_only_says_what_the_channels_agree_on(rows):
    """Whatever the two channels read, each fused symbol is a reading both made, or the one
    of the only channel sure of it; every other disagreement is a gap, in its place."""
    mbc = _session("mbc", [a for a, _, _, _ in rows], 0.0, conf=[c for _, _, c, _ in rows])
    lbc = _session("lbc", [b for _, b, _, _ in rows], 0.0, conf=[d for _, _, _, d in rows])
    out = _run(Fuser("redundant"), mbc, lbc)
    body = [e for e in out if isinstance(e, Symbol | Gap)]
    assert len(body) == len(rows)  # one symbol or one gap per position, in order
    for (a, b, ca, cb), ev in zip(rows, body, strict=True):
        sure_a, sure_b = ca >= 0.5, cb >= 0.5
        if a == b:
            assert isinstance(ev, Symbol) and ev.lvu == a
        elif sure_a != sure_b:
            assert isinstance(ev, Symbol) and ev.lvu == (a if sure_a else b)
            assert ev.confidence <= max(ca, cb) + 1e-4  # (rounded to 4 places)
        else:
            assert isinstance(ev, Gap) and "disagree" in ev.reason
    check = out[0].info["cross_check"]
    assert check["agree"] == all(a == b for a, b, _, _ in rows)
