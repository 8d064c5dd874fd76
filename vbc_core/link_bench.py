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
from .interfaces import ModalitySpec
from .link import ChannelModel, LinkKey, ModelChannel, Timing, exchange, link_spec
from .link.frame import session_frame, split_frame
from .lvu import LVUEvent
from .plugins import PluginError, get_plugin_manager
from .sources import open_frames


def link_pair() -> tuple[ModalitySpec, ModalitySpec]:
    """(the way there, the way back): the default modality and the one it names as its
    ``answer_modality`` (the arm sends, the receiver answers on its LED)."""
    pm = get_plugin_manager()
    forward = pm.modality(None)
    if forward.answer_modality is None:
        raise PluginError(f"the {forward.name} modality names no answer_modality for the link")
    return forward, pm.modality(forward.answer_modality)


def symbol_errors(spec: ModalitySpec) -> float:
    """The modality's measured per-symbol error rate (``ModalitySpec.symbol_error_rate``)."""
    return float(spec.symbol_error_rate or 0.0)

#: A session's duration (s) from its LVU symbols.
Duration = Callable[[Sequence[int]], float]


def encoder_duration(modality: str) -> Duration:
    """The modality encoder's session duration. Calibrated once as ``overhead + sum of
    per-symbol costs`` when that matches the encoder on a probe session (the LED's); otherwise
    the encoder is asked every time (the arm's: a symbol's cost depends on where the arcs
    before it ended)."""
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
    """The link pair's timings (:func:`link_pair`: the arm sends, the receiver answers on its
    LED), at default encoder settings."""
    forward, backward = link_pair()
    return Timing(encoder_duration(forward.name), encoder_duration(backward.name), turnaround_s)


def parallel_pair() -> tuple[ModalitySpec, Any]:
    """The first modality that sends a second session in parallel whose main channel is the
    link pair's way there (an arm with its LED), and its ParallelSession."""
    forward, _ = link_pair()
    for spec in get_plugin_manager().modalities().values():
        ps = spec.parallel_session
        if ps is not None and ps.main_channel == forward.name:
            return spec, ps
    raise PluginError(f"no modality sends a second session beside {forward.name}'s")


def parallel_timing(g: Grammar, turnaround_s: float = 1.0) -> tuple[Any, Timing]:
    """(the ParallelSession, the Timing of a sender showing the link header there): an
    attempt lasts the parallel modality's whole session (message and header at once: its
    encoder's duration); answers as in :func:`default_timing`."""
    spec, ps = parallel_pair()
    enc = spec.encoder
    assert enc is not None
    link = link_spec(g)

    @functools.lru_cache(maxsize=4096)  # a retransmission repeats its frame
    def both(framed: tuple[int, ...]) -> float:
        header, message = split_frame(link, framed)
        return float(enc(message, **{ps.keyword: header}).duration)

    base = default_timing(turnaround_s)
    return ps, Timing(lambda framed: both(tuple(framed)), base.answer_s, turnaround_s)


def session_lvus(g: Grammar, texts: Sequence[str]) -> list[list[int]]:
    return [lvus_of(encode_session(g, parse_session(g, t))) for t in texts]


def run_model(g: Grammar, key: LinkKey, texts: Sequence[str], *, runs: int, seed: int,
              model: ChannelModel, max_attempts: int, timing: Timing, forge: float = 0.0,
              replay: float = 0.0, answers: ChannelModel | None = None,
              split: tuple[str, str] | None = None,
              parallel: ChannelModel | None = None) -> dict[str, Any]:
    """``runs`` seeded exchanges of ``texts`` (one session each, in order), summarised;
    ``split``/``parallel``: the header on a parallel channel with these faults (``exchange``)."""
    sessions = session_lvus(g, texts)
    tot = {"exchanges": runs, "messages": 0, "delivered": 0, "not_delivered": 0,
           "executed": 0, "executed_twice": 0, "out_of_order": 0, "accepted_wrong": 0,
           "delivered_not_executed": 0, "not_delivered_but_executed": 0,
           "forgeries": 0, "replays": 0, "attempts": 0}
    times, attempts = [], []
    for i in range(runs):
        rng = random.Random(seed * 1_000_003 + i)
        res = exchange(g, key, sessions, ModelChannel(model, rng, answers, parallel), timing,
                       rng=rng, max_attempts=max_attempts, forge=forge, replay=replay,
                       split=split)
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


def render_frame(modality: str, lvus: Sequence[int], out: str | Path, *,
                 distance: float = 3.0, seed: int = 0, **options: Any) -> Any:
    """Render what a camera at ``distance`` m sees of ``modality``'s actuator showing the
    link frame ``lvus`` (a session or an answer) to the video ``out``, with the modality's
    registered simulator (``options``: more of its keywords, e.g. a parallel session);
    returns its ground truth."""
    pm = get_plugin_manager()
    spec = pm.modality(modality)
    meta = {"lvu": list(lvus), "modality": modality, "text": "link frame"}
    return pm.simulator_for(modality).render(spec.encoder(list(lvus)), out, meta=meta,
                                             distance=distance, seed=seed, **options)


class VideoChannel:
    """Both directions through the camera simulator and the decoders: the sender's
    ``forward`` modality (default: :func:`link_pair`'s, the arm) rendered and read by the
    receiver's camera, the receiver's ``backward`` one (its LED) by the sender's camera.
    ``session_loss`` still drops whole sessions (seeded): the simulator alone rarely loses
    one."""

    def __init__(self, folder: str | Path, *, rng: random.Random, session_loss: float = 0.0,
                 distance: float = 3.0, forward: str | None = None,
                 backward: str | None = None):
        self.folder = Path(folder)
        self.rng = rng
        self.session_loss = session_loss
        self.distance = distance
        if forward is None or backward is None:
            pair = link_pair()
            forward, backward = forward or pair[0].name, backward or pair[1].name
        self.modalities = (forward, backward)
        self.clips = 0

    def _show(self, modality: str, lvus: Sequence[int],
              parallel: tuple[str, Sequence[int]] | None = None) -> list[LVUEvent]:
        """``modality`` showing ``lvus`` (and, with ``parallel`` = (keyword, LVUs), its
        second session at the same time), rendered, then decoded by its decoder."""
        if self.rng.random() < self.session_loss:
            return []
        pm = get_plugin_manager()
        spec = pm.modality(modality)
        self.clips += 1
        out = self.folder / f"link_{self.clips:03d}_{modality}.mp4"
        extra = {parallel[0]: list(parallel[1])} if parallel else {}
        render_frame(modality, lvus, out, distance=self.distance,
                     seed=self.rng.randrange(2 ** 31), **extra)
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

    def forward_split(self, message: Sequence[int], header: Sequence[int],
                      channels: tuple[str, str]) -> list[LVUEvent]:
        """The parallel sender (:func:`parallel_pair`: the arm with its LED) showing
        the message and the header at once, in one clip, read by its decoder (whose events
        already name their channels)."""
        spec, ps = parallel_pair()
        return self._show(spec.name, message, (ps.keyword, header))


def run_video(g: Grammar, key: LinkKey, texts: Sequence[str], *, seed: int,
              session_loss: float, max_attempts: int, timing: Timing,
              distance: float = 3.0, forge: float = 0.0, replay: float = 0.0,
              split: tuple[str, str] | None = None) -> dict[str, Any]:
    """One exchange of ``texts`` through :class:`VideoChannel` (the attacker's sessions, if
    any, are shown to the receiver as symbols, not rendered); ``split``: the header on the
    parallel sender's second channel (``exchange``)."""
    rng = random.Random(seed)
    with tempfile.TemporaryDirectory(prefix="vbc-link-") as tmp:
        channel = VideoChannel(tmp, rng=rng, session_loss=session_loss, distance=distance)
        res = exchange(g, key, session_lvus(g, texts), channel, timing, rng=rng,
                       max_attempts=max_attempts, forge=forge, replay=replay, split=split)
    out = res.to_json()
    out["clips_rendered"] = channel.clips
    return out


def frame_costs(g: Grammar, texts: dict[str, str], seed: int = 0,
                keys: int = 64) -> dict[str, Any]:
    """Seconds each message's session takes without and with the link header, at the default
    motion and light timings, and with the header on the parallel channel of a sender that
    has one (``parallel``, against its own session without a header). Counter 1;
    the tag varies by key, so the mean over ``keys`` seeded keys is reported."""
    link_spec(g)  # a grammar without [link]: its one-line error first
    rows = []
    durations = {m.name: encoder_duration(m.name) for m in link_pair()}
    try:
        both, ps = parallel_pair()
        parallel: Duration | None = parallel_timing(g)[1].send_s
        both_plain = encoder_duration(both.name)
    except PluginError:
        parallel = None
    rng = random.Random(seed)
    pair_keys = [LinkKey(rng.randbytes(32), "cost") for _ in range(keys)]
    for name, text in texts.items():
        lvus = session_lvus(g, [text])[0]
        row: dict[str, Any] = {"message": name, "symbols": len(lvus)}
        frames = [session_frame(g, k, 1, lvus) for k in pair_keys]
        for m, dur in durations.items():
            plain = dur(lvus)
            framed = statistics.fmean(dur(f) for f in frames)
            row[m] = {"plain_s": round(plain, 2), "authenticated_s": round(framed, 2),
                      "longer_pct": round(100 * (framed / plain - 1), 1)}
        if parallel is not None:
            # the plain session of that sender: the message on both (its own default)
            plain = both_plain(lvus)
            framed = statistics.fmean(parallel(f) for f in frames)
            row["parallel"] = {"modality": both.name, "header_on": ps.channel,
                               "plain_s": round(plain, 2), "authenticated_s": round(framed, 2),
                               "longer_pct": round(100 * (framed / plain - 1), 1)}
        rows.append(row)
    return {**link_terms(g), "rows": rows}


def link_terms(g: Grammar, max_failures: int = 8, lockout_s: float = 60.0) -> dict[str, Any]:
    """The frame's security terms: what a forger gets per attempt and per day."""
    spec = link_spec(g)
    # lockouts of lockout_s, 2x, 4x, ...: how many fit in a day, max_failures guesses each
    t, n = 0.0, 0
    while t < 86400:
        t += lockout_s * 2 ** n
        n += 1
    guesses = max_failures * n
    return {"tag_bits": spec.tag_bits, "tag_symbols": spec.tag_symbols,
            "counter_digits": spec.counter_digits, "digit_base": spec.digit_base,
            "header_symbols": spec.header_len,
            "forgery_per_attempt": f"2^-{spec.tag_bits}",
            "forgery_per_attempt_p": 2.0 ** -spec.tag_bits,
            "lockout": {"after_failures": max_failures, "first_s": lockout_s,
                        "doubling": True, "guesses_first_day": guesses,
                        "forgery_first_day_p": min(1.0, guesses * 2.0 ** -spec.tag_bits)}}


def symbol_costs(modality: str, kmax: int = 32, n: int = 10) -> dict[int, float]:
    """Seconds one symbol of ``k`` LVU adds to a session, timed by the real encoder: ``n``
    of them appended to a typical message (M04's symbols), the difference over ``n``."""
    dur = encoder_duration(modality)
    plain = dur(_HEAD)
    return {k: (dur(_HEAD + [k] * n) - plain) / n for k in range(1, kmax + 1)}


def capacity_s_per_bit(costs: dict[int, float]) -> float:
    """The least mean seconds per bit of any uniquely decodable code over symbols of these
    costs (Shannon's noiseless channel with unequal letter costs: ``1 / C``, ``C`` the root
    of ``sum_k 2^(-C t_k) = 1``). No way of sending a uniformly random tag in these symbols
    does better on average."""
    lo, hi = 1e-3, 100.0
    for _ in range(200):
        c = (lo + hi) / 2
        if sum(2.0 ** (-c * t) for t in costs.values()) > 1.0:
            lo = c
        else:
            hi = c
    return 1.0 / lo


_HEAD = [3, 1, 1, 1, 1, 1, 2]  # M04's symbols: what the tag is appended to


def seconds_per_bit(modality: str, bases: Sequence[int] = range(2, 9), n: int = 10,
                    trials: int = 20, bits: int = 20) -> dict[str, Any]:
    """Mean seconds per bit of each way of sending a tag, timed by the real encoder
    (``trials`` seeded tags appended to M04's symbols; a symbol's cost depends on its
    neighbours: arcs alternate): ``digits`` -- ``n`` uniform base-b digits (digit d as
    d + 1 LVU); ``lightest`` -- a ``bits``-bit value in the lightest code of each length;
    ``bound`` -- the capacity bound of these symbols (:func:`capacity_s_per_bit`)."""
    from .link.code import LightestCode

    dur = encoder_duration(modality)
    plain = dur(_HEAD)
    rng = random.Random(0)
    digits = {}
    for b in bases:
        extra = [dur(_HEAD + [rng.randrange(b) + 1 for _ in range(n)]) - plain
                 for _ in range(trials)]
        digits[str(b)] = round(statistics.fmean(extra) / (n * math.log2(b)), 4)
    lightest = {}
    for symbols in range(bits // 3 + 1, bits // 2 + 3):
        code = LightestCode(bits, symbols)
        extra = [dur(_HEAD + code.encode(rng.randrange(code.size))) - plain
                 for _ in range(trials)]
        lightest[str(symbols)] = round(statistics.fmean(extra) / bits, 4)
    costs = symbol_costs(modality)
    return {"digits": digits, f"lightest_{bits}_bits": lightest,
            "symbol_s": {str(k): round(v, 4) for k, v in costs.items() if k <= 8},
            "bound": round(capacity_s_per_bit(costs), 4)}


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
    forward, backward = link_pair()
    model = ChannelModel(0.3, 0.0, symbol_errors(forward))
    answers = ChannelModel(0.3, 0.0, symbol_errors(backward))
    out: dict[str, Any] = {"seconds_per_bit": {m.name: seconds_per_bit(m.name)
                                               for m in (forward, backward)},
                           "costs": frame_costs(g, texts, seed)}
    common = {"runs": runs, "seed": seed, "max_attempts": 5, "timing": timing,
              "answers": answers}
    out["exchange"] = {"messages": names,
                       **run_model(g, key, msgs, model=model, **common)}
    out["exchange_attacked"] = {"messages": names, **run_model(
        g, key, msgs, model=model, forge=0.05, replay=0.05, **common)}
    try:  # the header on the parallel sender's LED, its faults the LED's
        spec_p, ps = parallel_pair()
        pm = get_plugin_manager()
        parallel = ChannelModel(0.3, 0.0, symbol_errors(pm.modality(ps.modality)))
        split = (ps.main_channel, ps.channel)
        common_p = {**common, "timing": parallel_timing(g)[1]}
        out["exchange_parallel"] = {"messages": names, "modality": spec_p.name, **run_model(
            g, key, msgs, model=model, split=split, parallel=parallel, **common_p)}
        out["exchange_parallel_attacked"] = {"messages": names, **run_model(
            g, key, msgs, model=model, split=split, parallel=parallel, forge=0.05,
            replay=0.05, **common_p)}
    except PluginError:
        split = None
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
        if split:
            r = run_video(g, key, [texts[name]], seed=seed + i, session_loss=0.3 if i else 0.0,
                          max_attempts=5, timing=common_p["timing"], split=split)
            rows.append({"message": name, "parallel": True,
                         **{k: r[k] for k in ("delivered", "attempts", "time_s", "executed",
                                              "accepted_wrong", "clips_rendered")}})
    out["video"] = rows
    return out
