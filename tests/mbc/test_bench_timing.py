"""The MBC bench draws the sender's timing per clip, keeps its truth right and reports it.

The draw of a clip's factors is a pure function of its seed; the splits' seeds, messages and
layouts never meet, and every drawn value stays in its declared range.
"""

from __future__ import annotations

import functools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_bench.mbc import (
    DISTANCES,
    PROTOCOL_SPEED_SHARE,
    RETIME_SHARE,
    SPEED_SCALE_RANGE,
    TIMING_KEYS,
    bench_scene,
    by_factor,
    clip_specs,
    draw_scene,
    draw_timing,
    timing_row,
)
from vbc_mbc.params import MotionParams
from vbc_mbc.timing import SenderTiming
from vbc_sim import SimParams

from vbc_core.bench_messages import SPLITS, bench_messages, split_seed
from vbc_core.grammar_files import resolve_grammar


@functools.cache
def _messages(split: str) -> list:
    return bench_messages(resolve_grammar("default"), split)


def _layout(spec: dict) -> str:
    """What lays a clip out: its scene seed (window, passers-by, other arms, room) and
    every factor drawn from it."""
    return f"{spec['seed']}:{sorted(spec['scene'].items())}"


@settings(max_examples=25, deadline=None)
@given(base=st.integers(0, 10_000),
       dists=st.lists(st.sampled_from(DISTANCES), min_size=1, max_size=5, unique=True))
def test_splits_never_share_seeds_messages_or_layouts(base, dists):
    dev, val = (clip_specs(_messages(s), dists, split_seed(s, base)) for s in SPLITS)
    assert not {s["seed"] for s in dev} & {s["seed"] for s in val}
    assert not {s["name"] for s in dev} & {s["name"] for s in val}
    assert not {m[2] for m in _messages("dev")} & {m[2] for m in _messages("validation")}
    assert not {_layout(s) for s in dev} & {_layout(s) for s in val}
    # a pure function: the same arguments draw the same clips
    assert clip_specs(_messages("dev"), dists, split_seed("dev", base)) == dev


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 2000), distractors=st.sampled_from([0, 2]))
def test_drawn_values_stay_in_their_ranges(seed, distractors):
    sc = draw_scene(seed, distractors)
    assert sc == draw_scene(seed, distractors)
    lo, hi = SPEED_SCALE_RANGE
    assert sc["speed_scale"] == 1.0 or lo <= sc["speed_scale"] <= hi
    assert isinstance(sc["retime"], bool)
    assert abs(sc["azimuth_deg"]) <= 40 and abs(sc["elevation_deg"]) <= 20
    assert abs(sc["roll_deg"]) <= 3 and 0 <= sc["rolling_shutter_s"] <= 0.033
    # every drawn value is one the simulator and the sender timing accept
    SimParams.from_options({k: v for k, v in sc.items()
                            if k != "background" and k not in TIMING_KEYS})
    SenderTiming(speed_scale=sc["speed_scale"], retime=sc["retime"], seed=seed)
    # the timing is a stream of its own: the other factors are what they were without it
    assert {k: sc[k] for k in TIMING_KEYS} == draw_timing(seed)


def test_timing_shares_are_the_declared_ones():
    draws = [draw_timing(s) for s in range(4000)]
    protocol = np.mean([d["speed_scale"] == 1.0 for d in draws])
    retimed = np.mean([d["retime"] for d in draws])
    assert abs(protocol - PROTOCOL_SPEED_SHARE) < 0.03
    assert abs(retimed - RETIME_SHARE) < 0.03
    scales = [d["speed_scale"] for d in draws if d["speed_scale"] != 1.0]
    assert min(scales) < 0.62 and max(scales) > 1.23  # the whole range is reached


def test_quick_dev_bench_holds_timed_and_protocol_clips():
    msgs = sorted(_messages("dev"), key=lambda m: len(m[1]))[:3]
    specs = clip_specs(msgs, (1.0, 3.0, 5.0), split_seed("dev"))
    timed = [s for s in specs if s["scene"]["speed_scale"] != 1.0 or s["scene"]["retime"]]
    assert len(specs) == 36 and 12 <= len(timed) <= 32
    assert any(s["scene"]["retime"] for s in specs)


def test_a_timed_clip_keeps_its_lvus_and_stretches_its_truth():
    """Only the timing changes: the expected LVUs are the message's, every shift lasts 1/F
    as long at F x the speed, and a re-timed one longer still (extra rest, servo lag)."""
    lvus = [3, 1, 2]

    def truth(scene: dict) -> tuple[list[dict], dict]:
        sc, rec = bench_scene(lvus, 3.0, "nominal", 0, 5, 30.0, MotionParams(), scene=scene)
        return sc.ground_truth().shifts, rec

    nominal, rec0 = truth({})
    slow, rec1 = truth({"speed_scale": 0.7})
    retimed, rec2 = truth({"speed_scale": 0.7, "retime": True})
    assert [s["lvu"] for s in nominal] == [s["lvu"] for s in slow] == \
        [s["lvu"] for s in retimed] == lvus
    for a, b in zip(nominal, slow, strict=True):
        assert abs((b["t_end"] - b["t_start"]) * 0.7 - (a["t_end"] - a["t_start"])) < 1e-6
    assert all(c["t_end"] - c["t_start"] > b["t_end"] - b["t_start"]
               for b, c in zip(slow, retimed, strict=True))
    assert rec0 == {"speed_scale": 1.0, "retime": False, "lag": 0.0, "cruise": 1.0,
                    "profile": None}
    assert rec1["lag"] == 0.0 and 0.1 <= rec2["lag"] <= 0.2 and rec2["profile"] is not None


def _clip(ok: bool, scale: float, retime: bool, wrong: int = 0, parsed: bool | None = None
          ) -> dict:
    return {"message_ok": ok, "parsed_ok": ok if parsed is None else parsed,
            "wrong_messages": ["x"] * wrong, "correct": 2 if ok else 1, "shifts": 2,
            "scene": {"arm": "ur", "azimuth_deg": 0.0, "elevation_deg": 0.0,
                      "background": "room", "people_behind": False, "people_in_front": False,
                      "robots": 0, "speed_scale": scale, "retime": retime}}


def test_timing_row_scores_the_timed_clips_apart():
    clips = [_clip(True, 1.0, False), _clip(False, 1.0, False, parsed=True),
             _clip(True, 0.7, False), _clip(True, 1.0, True), _clip(False, 1.2, True, wrong=1)]
    row = timing_row(clips)
    assert row["timed"] == {"clips": 3, "exact": 2, "exact_pct": 66.67, "parsed": 2,
                            "parsed_pct": 66.67, "wrong": 1}
    assert row["protocol"]["clips"] == 2 and row["protocol"]["parsed"] == 2
    assert row["timed_meets_target"] is False
    assert timing_row([_clip(True, 0.6, True)] * 3)["timed_meets_target"] is True
    assert timing_row([_clip(True, 1.0, False)])["timed_meets_target"] is False  # none timed


def test_by_factor_groups_speed_scale_and_retime():
    got = by_factor([_clip(True, 0.65, False), _clip(False, 0.9, True, wrong=1),
                     _clip(True, 1.0, False), _clip(True, 1.25, True)])
    assert set(got["speed_scale"]) == {"0.6-0.8", "0.8-1", "1", "1-1.25"}
    assert got["retime"]["yes"]["clips"] == 2 and got["retime"]["yes"]["messages_ok"] == 1
    assert got["retime"]["yes"]["wrong_messages"] == 1
