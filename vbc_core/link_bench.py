"""Link-layer measurements at the edge: the encoders' real timings, the model exchange over
many seeds, exchanges through the camera simulator both ways, and the frame's cost.

The protocol logic is ``vbc_core.link`` (pure); this module only wires it to plugins (the
modalities' encoders, simulators and decoders) and temporary video files.
"""

from __future__ import annotations

import functools
import math
import random
import statistics
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .grammar import Grammar, encode_session, lvus_of, parse_session
from .link import ChannelModel, LinkKey, ModelChannel, Timing, exchange, link_spec
from .link.frame import session_frame
from .lvu import LVUEvent
from .plugins import get_plugin_manager
from .sources import open_frames

#: Per-symbol error rates the benches measured (docs/link.md): MBC session 26, 54 of 3000
#: shifts wrong over the 260 clips (clean and two lanes); LBC, 99.92 % symbol accuracy.
MBC_SYMBOL_ERRORS = 0.018
LBC_SYMBOL_ERRORS = 0.0008

#: A session's duration (s) from its LVU symbols.
Duration = Callable[[Sequence[int]], float]


def encoder_duration(modality: str) -> Duration:
    """The modality encoder's session duration. Calibrated once as ``overhead + sum of
    per-symbol costs`` when that matches the encoder on a probe session (LBC); otherwise the
    encoder is asked every time (MBC: a symbol's cost depends on where the arcs before it
    ended)."""
    enc = get_plugin_manager().modality(modality).encoder
    if enc is None:
        raise ValueError(f"the {modality} modality has no encoder")

    @functools.lru_cache(maxsize=4096)  # a retransmission repeats its frame
    def timed(lvus: tuple[int, ...]) -> float:
        return float(enc(list(lvus)).duration)

    def real(lvus: Sequence[int]) -> float:
        return timed(tuple(lvus))

    one = real([1])
    cost = {k: real([1, k]) - one for k in range(1, 33)}
    overhead = one - cost[1]

    def fast(lvus: Sequence[int]) -> float:
        if any(k not in cost for k in lvus):
            return real(lvus)
        return overhead + sum(cost[k] for k in lvus)

    probe = [3, 1, 4, 1, 5, 9, 2, 6, 5, 3]
    return fast if math.isclose(fast(probe), real(probe), abs_tol=1e-6) else real


def default_timing(turnaround_s: float = 1.0) -> Timing:
    """The arm sends (MBC), the receiver answers on its LED (LBC), at default timings."""
    return Timing(encoder_duration("mbc"), encoder_duration("lbc"), turnaround_s)


def session_lvus(g: Grammar, texts: Sequence[str]) -> list[list[int]]:
    return [lvus_of(encode_session(g, parse_session(g, t))) for t in texts]


def run_model(g: Grammar, key: LinkKey, texts: Sequence[str], *, runs: int, seed: int,
              model: ChannelModel, max_attempts: int, timing: Timing, forge: float = 0.0,
              replay: float = 0.0, answers: ChannelModel | None = None) -> dict[str, Any]:
    """``runs`` seeded exchanges of ``texts`` (one session each, in order), summarised."""
    sessions = session_lvus(g, texts)
    tot = {"exchanges": runs, "messages": 0, "delivered": 0, "not_delivered": 0,
           "executed": 0, "executed_twice": 0, "out_of_order": 0, "accepted_wrong": 0,
           "delivered_not_executed": 0, "not_delivered_but_executed": 0,
           "forgeries": 0, "replays": 0, "attempts": 0}
    times, attempts = [], []
    for i in range(runs):
        rng = random.Random(seed * 1_000_003 + i)
        res = exchange(g, key, sessions, ModelChannel(model, rng, answers), timing, rng=rng,
                       max_attempts=max_attempts, forge=forge, replay=replay)
        j = res.to_json()
        times.append(res.time_s)
        executed = res.executed
        for name in ("messages", "delivered", "not_delivered", "attempts", "forgeries",
                     "replays", "accepted_wrong"):
            tot[name] += j[name]
        tot["executed"] += len(executed)
        tot["executed_twice"] += len(executed) - len(set(executed))
        tot["out_of_order"] += executed != sorted(executed)
        for row in res.sessions:
            attempts.append(row["attempts"])
            n = executed.count(row["index"])
            if row["delivered"] and n != 1:
                tot["delivered_not_executed"] += 1
            if not row["delivered"] and n:
                tot["not_delivered_but_executed"] += 1
    tot["time_s_mean"] = round(statistics.fmean(times), 2)
    tot["time_s_p95"] = round(sorted(times)[int(0.95 * (len(times) - 1))], 2)
    tot["attempts_per_message_mean"] = round(statistics.fmean(attempts), 3)
    back = answers or model
    tot["channel"] = {"session_loss": model.session_loss, "symbol_loss": model.symbol_loss,
                      "off_by_one": model.off_by_one, "answer_off_by_one": back.off_by_one}
    tot["max_attempts"] = max_attempts
    return tot


class VideoChannel:
    """Both directions through the camera simulator and the decoders: the sender's arm
    (MBC) rendered and read by the receiver's camera, the receiver's LED (LBC) by the
    sender's camera. ``session_loss`` still drops whole sessions (seeded): the simulator
    alone rarely loses one."""

    def __init__(self, folder: str | Path, *, rng: random.Random, session_loss: float = 0.0,
                 distance: float = 3.0, forward: str = "mbc", backward: str = "lbc"):
        self.folder = Path(folder)
        self.rng = rng
        self.session_loss = session_loss
        self.distance = distance
        self.modalities = (forward, backward)
        self.clips = 0

    def _show(self, modality: str, lvus: Sequence[int]) -> list[LVUEvent]:
        if self.rng.random() < self.session_loss:
            return []
        pm = get_plugin_manager()
        spec = pm.modality(modality)
        self.clips += 1
        out = self.folder / f"link_{self.clips:03d}_{modality}.mp4"
        meta = {"lvu": list(lvus), "modality": modality, "text": "link frame"}
        pm.simulator_for(modality).render(spec.encoder(list(lvus)), out, meta=meta,
                                          distance=self.distance,
                                          seed=self.rng.randrange(2 ** 31))
        events: list[LVUEvent] = []
        with open_frames(str(out), pm) as src:
            dec = spec.decoder(fps=src.fps, width=src.width, height=src.height)
            for index, t, frame in src:
                events.extend(dec.process(frame, t, index))
            events.extend(dec.finish())
        return events

    def forward(self, lvus: Sequence[int]) -> list[LVUEvent]:
        return self._show(self.modalities[0], lvus)

    def backward(self, lvus: Sequence[int]) -> list[LVUEvent]:
        return self._show(self.modalities[1], lvus)


def run_video(g: Grammar, key: LinkKey, texts: Sequence[str], *, seed: int,
              session_loss: float, max_attempts: int, timing: Timing,
              distance: float = 3.0, forge: float = 0.0, replay: float = 0.0
              ) -> dict[str, Any]:
    """One exchange of ``texts`` through :class:`VideoChannel` (the attacker's sessions, if
    any, are shown to the receiver as symbols, not rendered)."""
    rng = random.Random(seed)
    with tempfile.TemporaryDirectory(prefix="vbc-link-") as tmp:
        channel = VideoChannel(tmp, rng=rng, session_loss=session_loss, distance=distance)
        res = exchange(g, key, session_lvus(g, texts), channel, timing, rng=rng,
                       max_attempts=max_attempts, forge=forge, replay=replay)
    out = res.to_json()
    out["clips_rendered"] = channel.clips
    return out


def frame_costs(g: Grammar, texts: dict[str, str], seed: int = 0) -> dict[str, Any]:
    """Seconds each message's session takes without and with the link header, at the default
    motion and light timings (counter 1; the tag digits vary by key, so the mean over 64
    seeded keys is reported)."""
    spec = link_spec(g)
    rows = []
    durations = {m: encoder_duration(m) for m in ("mbc", "lbc")}
    rng = random.Random(seed)
    keys = [LinkKey(rng.randbytes(32), "cost") for _ in range(64)]
    for name, text in texts.items():
        lvus = session_lvus(g, [text])[0]
        row: dict[str, Any] = {"message": name, "symbols": len(lvus)}
        for m, dur in durations.items():
            plain = dur(lvus)
            framed = statistics.fmean(dur(session_frame(g, k, 1, lvus)) for k in keys)
            row[m] = {"plain_s": round(plain, 2), "authenticated_s": round(framed, 2),
                      "longer_pct": round(100 * (framed / plain - 1), 1)}
        rows.append(row)
    return {"digit_base": spec.digit_base, "tag_digits": spec.tag_digits,
            "counter_digits": spec.counter_digits,
            "forgery_per_attempt": f"2^-{math.log2(spec.digit_base) * spec.tag_digits:g}",
            "rows": rows}


def seconds_per_bit(modality: str, bases: Sequence[int] = range(2, 9), n: int = 10,
                    trials: int = 20) -> dict[str, float]:
    """Mean seconds per bit of uniform base-b digits (digit d sent as d + 1 LVU): ``trials``
    seeded strings of ``n`` random digits appended to a typical message (M04's symbols),
    timed by the real encoder (a symbol's cost depends on its neighbours: arcs alternate)."""
    dur = encoder_duration(modality)
    head = [3, 1, 1, 1, 1, 1, 2]
    plain = dur(head)
    rng = random.Random(0)
    out = {}
    for b in bases:
        extra = [dur(head + [rng.randrange(b) + 1 for _ in range(n)]) - plain
                 for _ in range(trials)]
        out[str(b)] = round(statistics.fmean(extra) / (n * math.log2(b)), 4)
    return out


#: The exchange bench's sessions: a typical message, the cheapest, a long one (bench names).
EXCHANGE_SET = ("M04", "M05", "M01")


def link_bench(g: Grammar, *, quick: bool = False, runs: int | None = None,
               video: int | None = None, seed: int = 0) -> dict[str, Any]:
    """The link layer's figures (docs/link.md): seconds per bit by digit base, each bench
    message's cost with the header, seeded model exchanges (honest channel, an attacker,
    counter widths), and exchanges through the camera simulator both ways."""
    import dataclasses

    from .bench_messages import DEFAULT_SET

    spec = link_spec(g)
    texts = dict(DEFAULT_SET) if g.name == "default" else {}
    if not texts:
        from .bench_messages import bench_messages

        texts = {name: text for name, text in bench_messages(g)}
    runs = runs or (200 if quick else 1000)
    video = video if video is not None else (1 if quick else 3)
    key = LinkKey(random.Random(seed).randbytes(32), "bench")
    timing = default_timing()
    names = [n for n in EXCHANGE_SET if n in texts] or list(texts)[:3]
    msgs = [texts[n] for n in names]
    model = ChannelModel(0.3, 0.0, MBC_SYMBOL_ERRORS)
    answers = ChannelModel(0.3, 0.0, LBC_SYMBOL_ERRORS)
    out: dict[str, Any] = {"seconds_per_bit": {m: seconds_per_bit(m) for m in ("mbc", "lbc")},
                           "costs": frame_costs(g, texts, seed)}
    common = {"runs": runs, "seed": seed, "max_attempts": 5, "timing": timing,
              "answers": answers}
    out["exchange"] = {"messages": names,
                       **run_model(g, key, msgs, model=model, **common)}
    out["exchange_attacked"] = {"messages": names, **run_model(
        g, key, msgs, model=model, forge=0.05, replay=0.05, **common)}
    widths = {}
    for d in (1, 2, 3):
        gd = dataclasses.replace(g, link=dataclasses.replace(spec, counter_digits=d))
        r = run_model(gd, key, msgs, model=model, **common)
        widths[str(d)] = {k: r[k] for k in ("delivered", "not_delivered", "executed_twice",
                                            "accepted_wrong", "time_s_mean")}
    out["counter_digits"] = widths
    rows = []
    for i in range(video):
        name = names[i % len(names)]
        r = run_video(g, key, [texts[name]], seed=seed + i, session_loss=0.3 if i else 0.0,
                      max_attempts=5, timing=timing)
        rows.append({"message": name, **{k: r[k] for k in ("delivered", "attempts", "time_s",
                                                            "executed", "accepted_wrong",
                                                            "clips_rendered")}})
    out["video"] = rows
    return out
