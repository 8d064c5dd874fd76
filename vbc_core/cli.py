"""The ``vbc`` command line. Every failure is one line on stderr and a non-zero exit.

The CLI is an edge: it opens files, cameras and ports, asks the plugin manager for the
modality / simulator / actuator named on the command line, and drives the pure grammar engine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import re
import signal
import sys
import threading
import tomllib
import warnings
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .bench_messages import SPLITS, bench_messages
from .grammar import (
    EncodeError,
    Grammar,
    GrammarError,
    MessageDecoded,
    NotationError,
    ParseError,
    Parser,
    SessionEnded,
    SessionStarted,
    encode_session,
    lvus_of,
    parse_lvus,
    parse_session,
    render,
    session_text,
)
from .grammar_files import load_grammar, resolve_grammar
from .interfaces import CliOption, Decoder, ModalitySpec
from .lvu import Gap, SignalLost, Symbol, Toggle
from .params import ParamError
from .paths import OutputPathError, check_outputs
from .plugins import PluginError, PluginManager, get_plugin_manager
from .report import SENDER_EVENTS, EventWriter, FramesLost
from .sources import open_event_sink, open_frame_sink, open_frames
from .tune import DEFAULT_PENALTY

log = logging.getLogger("vbc")

EXIT_USAGE = 2
EXIT_FAILED = 1
#: No sender was seen: the video or camera showed no session at all.
EXIT_NO_SENDER = 3
EXIT_INTERRUPTED = 130
#: SIGTERM (a service manager or ``kill`` stopping vbc): 128 + 15, as shells report it.
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is, so that it stops exactly as Ctrl-C stops it: the
    open sessions are closed and written, the outputs flushed, then the exit (143)."""


def _raise_terminated(_signum: int, _frame: Any) -> None:
    raise Terminated


def _stopped(exc: KeyboardInterrupt) -> tuple[str, int]:
    """The one word and the exit code for a stop by signal."""
    if isinstance(exc, Terminated):
        return "terminated", EXIT_TERMINATED
    return "interrupted", EXIT_INTERRUPTED
#: The most worker processes ``vbc bench --jobs`` starts (each holds a clip's frames).
MAX_JOBS = 64
#: ``vbc exchange``: the most seeded runs, attempts per session, and seconds of turnaround
#: (each run is simulated in full; bounds keep a typo from running for hours).
MAX_RUNS = 100_000
MAX_ATTEMPTS = 100
MAX_TURNAROUND = 600.0
#: ``vbc send --await-answer``: the longest wait per attempt (s); an answer takes tens of s.
MAX_ANSWER_WAIT = 3600.0

DEFAULT_MODALITY_HELP = "the modality (default: the installed default one, see vbc plugins)"

#: The README's main job: the paper's M13 session.
M13 = ("Manipulation -> Handling -> Tool -> Nearest ; Movement -> TCPMovement -> Obstacle -> "
       "Nearest ; Manipulation -> Activate -> HeldS")


class CLIError(Exception):
    """A user-facing failure: printed as one line, exit code attached."""

    def __init__(self, message: str, code: int = EXIT_FAILED):
        super().__init__(message)
        self.code = code


# -- helpers ---------------------------------------------------------------------------------
def _grammar(args: argparse.Namespace) -> Grammar:
    return resolve_grammar(getattr(args, "grammar", None))


def _session(g: Grammar, text: str) -> tuple[list, list[int]]:
    messages = parse_session(g, text)
    symbols = encode_session(g, messages)
    return messages, lvus_of(symbols)


#: An LVU count as ``vbc parse`` reads it: ASCII digits only (``int()`` would also take
#: ``1_0``, ``+3`` and other scripts' digits), at most 9 of them.
_LVU_COUNT = re.compile(r"[0-9]{1,9}")


def _parse_lvu_list(text: str) -> list[int]:
    items = [t for t in re.split(r"[, ]+", text) if t]
    if not items:
        raise CLIError("no LVU counts given (write them like 2,1,3)", EXIT_USAGE)
    out = []
    for t in items:
        if not _LVU_COUNT.fullmatch(t) or int(t) < 1:
            shown = t if len(t) <= 12 else t[:9] + "..."
            raise CLIError(f"{shown!r} is not an LVU count (a whole number >= 1 in the digits "
                           "0-9; counts are separated by commas or spaces)", EXIT_USAGE)
        out.append(int(t))
    return out


def _finite(text: str) -> float:
    """argparse type of a number flag: a finite float (the command checks its range)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text[:20]!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text[:20]!r} is not a finite number")
    return value


def _load_config(path: str | None, defaults: dict[str, Any], hint: str = ""
                 ) -> dict[str, Any]:
    """The ``[decoder]`` table (or the whole file) of the TOML file ``path``; with
    ``defaults``, its keys must be theirs (``hint``: said after the known keys)."""
    if not path:
        return {}
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise CLIError(f"cannot read config {path}: {exc.strerror or exc}") from None
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise CLIError(f"config {path} is not valid TOML: nested too deeply") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, ValueError) as exc:
        raise CLIError(f"config {path} is not valid TOML: {exc}") from None
    section = data.get("decoder", data)
    if not isinstance(section, dict):
        raise CLIError(f"config {path}: decoder must be a table of decoder parameters, got "
                       f"{type(section).__name__}", EXIT_USAGE)
    if defaults:
        unknown = sorted(set(section) - set(defaults))
        if unknown:
            raise CLIError(f"config {path}: unknown decoder parameter(s) {', '.join(unknown)} "
                           f"(known: {', '.join(sorted(defaults))}){hint}", EXIT_USAGE)
    return dict(section)


def _decoder_choice_hint(spec: ModalitySpec, command: str) -> str:
    """What a ``--config`` of another of the modality's decoders needs (the option that picks
    it), for the unknown-keys error of a config read against the default decoder's: only a
    decoder option with more than one choice picks another decoder (none: no hint)."""
    for opt in spec.cli_options:
        if opt.kind == "decoder" and command in opt.commands and len(opt.choices) > 1:
            return f"; another decoder's parameters need {opt.flag} ({', '.join(opt.choices)})"
    return ""


def _check_config(path: str | None, factory: Any, config: dict[str, Any]) -> None:
    """Build the decoder once from ``config`` so that a bad value is reported, naming the key
    and the file, before any video is opened (every decoder checks its own parameters)."""
    if not path or factory is None:
        return
    try:
        factory(**config)
    except ParamError as exc:
        raise CLIError(f"config {path}: {exc}", EXIT_USAGE) from None


def _progress(total: int | None, enabled: bool, desc: str = "decode", unit: str = "frame"):
    """A progress bar on stderr (tqdm; only on a terminal, see ``vbc_core.progress``)."""
    from .progress import bar

    return bar(total, enabled, desc=desc, unit=unit)


# -- commands --------------------------------------------------------------------------------
def cmd_grammar(args: argparse.Namespace) -> int:
    if args.grammar_cmd == "validate":
        bad = 0
        for f in args.files:
            try:
                g = load_grammar(f)
            except GrammarError as exc:
                bad += 1
                for issue in exc.issues:
                    print(str(issue), file=sys.stderr)
                continue
            print(f"{f}: ok ({g.name} {g.version}: {len(g.categories)} categories, "
                  f"{len(g.actions)} action types, {len(g.entities)} entity types, "
                  f"{len(g.value_types)} value types)")
        return EXIT_FAILED if bad else 0
    from .grammar_view import grammar_to_dot, grammar_to_json, grammar_to_text

    g = resolve_grammar(args.file)
    if args.json:
        print(json.dumps(grammar_to_json(g)))
    elif args.dot:
        Path(args.dot).write_text(grammar_to_dot(g), encoding="utf-8")
        print(f"wrote {args.dot}", file=sys.stderr)
    else:
        print(grammar_to_text(g))
    return 0


def cmd_encode(args: argparse.Namespace) -> int:
    g = _grammar(args)
    messages, lvus = _session(g, args.message)
    symbols = encode_session(g, messages)
    link = _link_frame(args, g, lvus)
    if link is not None:
        lvus, info = link
        symbols = _link_header_symbols(g, lvus) + symbols
    out: dict[str, Any] = {"lvu": lvus, "symbols": [s.to_json() for s in symbols],
                           "text": session_text(messages),
                           "sentences": [render(g, m) for m in messages]}
    if link is not None:
        out["link"] = info
    written = None
    pm = get_plugin_manager()
    if args.modality or args.out or _any_modality_option(pm, args, "encode"):
        spec, outputs = _modality_and_options(pm, args, "encode", args.modality, "output")
        modality = spec.name
        if spec.encoder is None:
            raise CLIError(f"the {modality} modality has no encoder")
        encoded = spec.encoder(lvus)
        target = args.out or next((value for _, value in outputs), None)
        if target:
            encoded.write_csv(target)
            written = target
        if hasattr(encoded, "summary"):
            out["modality"] = {"name": modality, **encoded.summary()}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"session: {out['text']}")
        for s in out["sentences"]:
            print(f"  means: {s}")
        print(f"LVU ({len(lvus)} symbols, {sum(lvus)} LVU): {','.join(map(str, lvus))}")
        if "link" in out:
            print(f"link: sender {out['link']['sender']}, counter {out['link']['counter']}, "
                  f"{out['link']['header_symbols']} header symbols first")
        if "modality" in out:
            summary = out["modality"]
            dur = summary.get("duration_s", summary.get("duration"))
            if dur is not None:
                print(f"{summary['name']}: {dur:.2f} s")
        if written:
            print(f"wrote {written}")
    return 0


def cmd_parse(args: argparse.Namespace) -> int:
    g = _grammar(args)
    lvus = _parse_lvu_list(args.lvus)
    receiver = _link_receiver(args, g)
    if receiver is None:
        events = parse_lvus(g, lvus)
    else:
        from .lvu import session

        events = receiver.feed_all(session(lvus)) + receiver.close()
        _link_save(args, events)
    messages = [e for e in events if isinstance(e, MessageDecoded)]
    errors = [e for e in events if isinstance(e, ParseError)]
    if args.json:
        from .report import event_to_json

        report: dict[str, Any] = {
            "messages": [{"text": m.text, "sentence": m.sentence, "lvu": list(m.lvus),
                          "position": m.position} for m in messages],
            "errors": [event_to_json(e) for e in errors],
        }
        if receiver is not None:
            report.update(_link_report(events))
        print(json.dumps(report))
    else:
        for m in messages:
            print(f"{m.text}\n    {m.sentence}")
        for e in errors:
            where = f" at symbol {e.position}" if e.position is not None else ""
            expected = f"; expected {e.expected}" if e.expected else ""
            print(f"error{where} ({e.kind}): {e.reason}{expected}", file=sys.stderr)
    return EXIT_FAILED if errors else 0


def cmd_plugins(args: argparse.Namespace) -> int:
    pm = get_plugin_manager()
    report = {
        "plugins": [{"name": i.name, "origin": i.origin, "hooks": i.hooks} for i in pm.infos],
        "modalities": {k: v.description for k, v in pm.modalities().items()},
        "actuators": {k: v.description for k, v in pm.actuators().items()},
        "simulators": {k: v.description for k, v in pm.simulators().items()},
        "frame_sources": {k: v.description for k, v in pm.frame_sources().items()},
        "frame_sinks": {k: v.description for k, v in pm.frame_sinks().items()},
        "event_sinks": {k: v.description for k, v in pm.event_sinks().items()},
        "benchmarks": {k: v.description for k, v in pm.benchmarks().items()},
        "grammars": {k: v.path for k, v in pm.grammars().items()},
        "tunables": {k: ", ".join(p.name for p in v.parameters)
                     for k, v in pm.tunables().items()},
        "failures": [{"name": f.name, "stage": f.stage, "error": f.error} for f in pm.failures],
    }
    if args.json:
        print(json.dumps(report))
        return 0
    print("plugins:")
    for p in report["plugins"]:
        print(f"  {p['name']:<22} {p['origin']:<14} {', '.join(p['hooks'])}")
    for key in ("modalities", "actuators", "simulators", "frame_sources", "frame_sinks",
                "event_sinks", "benchmarks", "grammars", "tunables"):
        print(f"{key.replace('_', ' ')}:")
        for name, text in report[key].items():
            print(f"  {name:<10} {text}")
    if report["failures"]:
        print("failed to load:")
        for f in report["failures"]:
            print(f"  {f['name']} ({f['stage']}): {f['error']}")
    return 0


def _simulate(g: Grammar, text: str, out: str | None, modality: str | None,
              options: dict[str, Any], extra: Sequence[tuple[CliOption, str]] = (),
              frame: Callable[[list[int]], list[int]] | None = None,
              progress: bool = False) -> Any:
    """Encode ``text`` for ``modality`` (None: the default) and render it to ``out``.

    ``extra``: the modality's own options given on the command line (``CliOption``, value);
    ``frame``: turns the session's symbols into what is sent (the link header first);
    ``progress``: a bar while the simulator renders, if it takes ``progress``.
    """
    pm = get_plugin_manager()
    messages, lvus = _session(g, text)
    if frame is not None:
        lvus = frame(lvus)
    spec = pm.modality(modality)
    if spec.encoder is None:
        raise CLIError(f"the {spec.name} modality has no encoder")
    encoded = spec.encoder(lvus)
    sim = pm.simulator_for(spec.name)
    meta: dict[str, Any] = {"text": session_text(messages), "lvu": lvus, "grammar": g.name,
                            "modality": spec.name,
                            "sentences": [render(g, m) for m in messages]}
    options = dict(options)
    for opt, value in extra:
        if opt.kind == "session":  # another session (or several), in message notation
            sessions = [_session(g, v) for v in (value if isinstance(value, list) else [value])]
            found = [{"text": session_text(more), "lvu": more_lvus}
                     for more, more_lvus in sessions]
            options[opt.dest] = ([lv for _, lv in sessions] if isinstance(value, list)
                                 else sessions[0][1])
            meta[opt.dest] = found if isinstance(value, list) else found[0]
        else:
            options[opt.dest] = value
    if progress and _accepts(sim.render, "progress", named=True):
        options["progress"] = True
    return sim.render(encoded, out, meta=meta, **options)


def _sim_options(args: argparse.Namespace) -> dict[str, Any]:
    opts = {"distance": args.distance, "lighting": args.lighting, "fps": args.fps,
            "background": args.background, "distractors": args.distractors, "seed": args.seed,
            # a modality's own simulator options (its CliOptions), when it declares them
            "speed_scale": getattr(args, "speed_scale", None),
            "retime_seed": getattr(args, "retime_seed", None),
            "retime": (getattr(args, "retime", None)
                       or getattr(args, "retime_seed", None) is not None or None)}
    return {k: v for k, v in opts.items() if v is not None}


def cmd_simulate(args: argparse.Namespace) -> int:
    g = _grammar(args)
    pm = get_plugin_manager()
    if not args.out and not args.out_bag:
        raise CLIError("give --out VIDEO and/or --out-bag BAG", EXIT_USAGE)
    spec, extra = _modality_and_options(pm, args, "simulate", args.modality)
    for opt, _ in extra:
        if args.key and opt.kind == "session":
            raise CLIError(f"--key authenticates one session: not with {opt.flag}", EXIT_USAGE)
    frame = None
    parallel = _link_parallel(args, spec)
    options = _sim_options(args)
    if args.key:
        def frame(lvus: list[int]) -> list[int]:
            framed = _link_frame(args, g, lvus)
            assert framed is not None
            if parallel is None:
                return framed[0]
            from .link.frame import split_frame

            # the header as the second session, shown at the same time as the message
            header, message = split_frame(g.link, framed[0])
            options[parallel.keyword] = header
            return message
    # the ground truth goes next to the video, else next to the bag (whose sink options,
    # if any, ride after a "?")
    bag_path = str(args.out_bag or "").partition("?")[0]
    truth_path = Path(args.out or bag_path).with_suffix(".json")
    sink = None
    if args.out_bag:
        # stamped as recorded now (the sink's clock starts when it opens)
        sink = open_frame_sink(args.out_bag, pm, default_scheme="bag",
                               fps=float(args.fps or 30.0))
        options.update(sink=sink, truth_path=str(truth_path))
    try:
        truth = _simulate(g, args.message, args.out, spec.name, options, extra, frame=frame,
                          progress=not args.no_progress)
    finally:
        if sink is not None:
            sink.close()
    summary = truth.to_json() if hasattr(truth, "to_json") else {}
    if isinstance(summary, str):
        summary = json.loads(summary)
    frames = summary.get("frame_count", getattr(truth, "frame_count", "?"))
    written = " and ".join(w for w in (args.out, bag_path) if w)
    if args.json:
        print(json.dumps({"video": args.out, "bag": bag_path or None,
                          "ground_truth": str(truth_path), "frames": frames,
                          **{k: summary[k] for k in ("fps", "distance", "lighting", "seed",
                                                     "width", "height", "lvus", "codec")
                             if k in summary},
                          "text": (summary.get("meta") or {}).get("text")}))
        return 0
    print(f"wrote {written} ({frames} frames) and its ground truth {truth_path}")
    return 0


def _make_decoder(spec: ModalitySpec, **options: Any) -> Decoder:
    """The modality's decoder, refused when it lacks a method of the ``Decoder`` protocol."""
    if spec.decoder is None:
        raise CLIError(f"the {spec.name} modality has no decoder")
    decoder = spec.decoder(**options)
    missing = [name for name in ("process", "finish", "annotate", "trace")
               if not callable(getattr(decoder, name, None))]
    if missing or not isinstance(decoder, Decoder):
        raise CLIError(f"the {spec.name} modality's decoder does not implement "
                       f"vbc_core.interfaces.Decoder (missing: {', '.join(missing) or 'channel'})")
    return decoder


def decode_stream(g: Grammar, modality: str | None, source_url: str | int, *,
                  config: dict[str, Any], writer: Any,
                  annotate: str | None = None, progress: bool = True,
                  source_options: dict[str, Any] | None = None,
                  out_bag: str | None = None,
                  stats: dict[str, Any] | None = None, keep_events: bool = True,
                  make_parser: Callable[[str], Any] | None = None) -> tuple[list[Any], Any]:
    """Run a modality's decoder (None: the default one) over a frame source and the parser
    over its events.

    ``source_options`` go to the frame source (``topic=`` of a bag); ``out_bag`` also writes
    every parse event to that bag (the ``bag`` event sink). ``make_parser(channel)`` replaces
    the grammar parser with anything that has its ``feed``/``close`` (a link receiver:
    ``--key``).

    Returns (parse events, decoder); ``keep_events=False`` returns no events (a live stream
    decoded for days must not keep them all: ``writer``, anything with ``write(event)``,
    has them as they come). ``stats`` (if given) gets ``frames`` (read), ``frames_lost``,
    and how many ``sessions``, ``messages`` and ``errors`` were emitted. Frames the source
    skipped (its index jumps: damage in a file) are reported as a
    :class:`~vbc_core.report.FramesLost` event when read, and given to every parser as a
    :class:`~vbc_core.lvu.Gap` in frame order (a session open across them cannot be trusted
    after them); decoding goes on after them. On every exit path -- the end of the stream, a
    source or decoder error, Ctrl-C -- the decoder is finished, every open session closed and
    written and the event sink closed *before* the error is raised, so nothing decoded is lost.
    """
    pm = get_plugin_manager()
    spec = pm.modality(modality)
    modality = spec.name
    if spec.decoder is None:
        raise CLIError(f"the {modality} modality has no decoder")
    # One parser per channel and sender: a decoder may speak on several channels, and read
    # several senders at once (each event's ``sender``), whose sessions must not mix.
    parsers: dict[tuple[str, str], Parser] = {}

    def parser_for(channel: str, sender: str = "") -> Parser:
        if (channel, sender) not in parsers:
            parsers[channel, sender] = (make_parser(channel) if make_parser is not None
                                        else Parser(g, channel=channel))
        return parsers[channel, sender]

    def tagged(evs: Iterable[Any], sender: str) -> Iterable[Any]:
        """Parse events naming the sender they came from."""
        if not sender:
            return evs
        return [dataclasses.replace(e, sender=sender) if isinstance(e, SENDER_EVENTS) else e
                for e in evs]

    events: list[Any] = []
    observe = pm.has_observers()
    event_sink: Any = None
    stats = stats if stats is not None else {}
    stats.update(frames=0, frames_lost=0, sessions=0, messages=0, errors=0)
    counted = {SessionStarted: "sessions", MessageDecoded: "messages", ParseError: "errors"}

    def emit(evs: Iterable[Any]) -> None:
        for ev in evs:
            if type(ev) in counted:
                stats[counted[type(ev)]] += 1
            if keep_events:
                events.append(ev)
            if writer is not None:
                writer.write(ev)
            if event_sink is not None:
                event_sink.write(ev)
            if observe:
                _observe(pm, ev, modality)

    # Holes in the stream (frames the source skipped), given to each channel's parser in
    # frame order: a decoder may report a session or a symbol frames after reading it, so a
    # hole goes in before the first event that ends after it began, not when it was read.
    holes: list[Gap] = []
    holes_given: dict[tuple[str, str], int] = {}

    def give_holes(channel: str, sender: str, until: int | None) -> None:
        p = parser_for(channel, sender)
        i = holes_given.get((channel, sender), 0)
        while i < len(holes) and (until is None or holes[i].frame_start <= until):
            emit(tagged(p.feed(dataclasses.replace(holes[i], channel=p.channel,
                                                   sender=sender)), sender))
            i += 1
        holes_given[channel, sender] = i

    def feed(lvu_events: Iterable[Any]) -> None:
        for lvu_event in lvu_events:
            if isinstance(lvu_event, (Toggle, SignalLost)) and lvu_event.frame is None:
                # end-of-stream events: where the stream ended
                lvu_event = dataclasses.replace(lvu_event, frame=last_frame)
            channel, sender = lvu_event.channel or modality, lvu_event.sender
            give_holes(channel, sender, lvu_event.frame_end
                       if isinstance(lvu_event, (Symbol, Gap)) else lvu_event.frame)
            emit(tagged(parser_for(channel, sender).feed(lvu_event), sender))

    failure: BaseException | None = None
    last_t, last_frame = 0.0, None
    annotator = None
    src_cm = _open_source(source_url, pm, source_options or {})
    with src_cm as src:
        decoder = _make_decoder(spec, fps=src.fps, width=src.width, height=src.height,
                                **config)
        if (not annotate and getattr(decoder, "takes_grey", False)
                and callable(getattr(src, "prefer_grey", None))):
            src.prefer_grey()  # a grey reader: the source may skip its colour conversion

        def open_events() -> Any:
            # At the first frame: a live source knows its clock (time_origin) only then.
            return open_event_sink(out_bag, pm, default_scheme="bag",
                                   time_origin=_time_origin(src))

        try:  # the event sink is closed (its bag finished) whatever happens below
            bar = _progress(src.frame_count, progress)
            try:
                for index, t, frame in src:
                    if out_bag and event_sink is None:
                        try:
                            event_sink = open_events()
                        except (OSError, RuntimeError, ValueError) as exc:
                            raise CLIError(str(exc)) from None  # not the source: nothing lost
                    if last_frame is not None and index > last_frame + 1:
                        lost = _frames_lost(last_frame, last_t, index, t)
                        stats["frames_lost"] += lost.count
                        emit([lost])
                        holes.append(Gap(f"{lost.count} unreadable frame(s) skipped",
                                         lost.t_start, lost.t_end, lost.frame_start,
                                         lost.frame_end))
                        bar.update(lost.count)
                    last_t, last_frame = t, index
                    stats["frames"] += 1
                    feed(decoder.process(frame, t, index))
                    if annotate:
                        if annotator is None:
                            annotator = open_frame_sink(annotate, pm, fps=src.fps,
                                                        size=(src.width, src.height),
                                                        time_origin=_time_origin(src))
                        annotator.write(decoder.annotate(frame), t)
                    bar.update(1)
            except BrokenPipeError:  # the reader of stdout went away: nothing more can be said
                raise
            except BaseException as exc:  # noqa: BLE001 - Ctrl-C too: flushed below, then raised
                failure = exc
            finally:
                bar.close()
                if annotator is not None:
                    annotator.close()
            if out_bag and event_sink is None and failure is None:
                event_sink = open_events()  # a source without frames: an empty bag
            try:
                feed(decoder.finish())
            except Exception as exc:  # the decoder's flush failed: still close the sessions
                log.warning("the %s decoder could not finish: %s", modality, _one_line(exc))
                failure = failure or exc
            for (channel, sender), p in list(parsers.items()):
                give_holes(channel, sender, None)
                emit(tagged(p.close(last_t, last_frame), sender))
        finally:
            if event_sink is not None:
                event_sink.close()
    if failure is not None:
        if isinstance(failure, CLIError):  # already one line (an event sink that failed)
            raise failure
        where = f"decoded up to frame {last_frame}"
        if isinstance(failure, KeyboardInterrupt):
            word, code = _stopped(failure)
            raise CLIError(f"{word} ({where})", code) from None
        if not isinstance(failure, Exception):  # SystemExit and the like: closed, go on
            raise failure
        if isinstance(getattr(failure, "err", None), str):  # cv2.error: say on what
            where = f"{src.width}x{src.height} frames; {where}"
        raise CLIError(f"{_one_line(failure)} ({where})") from None
    return events, decoder


def _time_origin(src: Any) -> float:
    """``FrameSource.time_origin``; 0.0 for a source written before it was in the protocol."""
    return float(getattr(src, "time_origin", 0.0) or 0.0)


def _frames_lost(last_frame: int, last_t: float, index: int, t: float) -> FramesLost:
    """The frames between ``last_frame`` (at ``last_t``) and ``index`` (at ``t``), with the
    time span they covered (evenly spaced between the two frames read)."""
    count = index - last_frame - 1
    step = (t - last_t) / (count + 1)
    return FramesLost(count, last_frame + 1, index - 1, last_t + step, t - step)


def _one_line(exc: BaseException) -> str:
    """An exception as one line: OpenCV's errors span several (file, line, function)."""
    err = getattr(exc, "err", None)  # cv2.error: the message itself, without the location
    text = f"OpenCV: {err}" if isinstance(err, str) and err else str(exc)
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return " ".join(lines) or type(exc).__name__


def _open_source(source_url: str | int, pm: PluginManager, options: dict[str, Any]) -> Any:
    """The frame source, with a clear error when it takes none of the options given."""
    try:
        return open_frames(source_url, pm, **options)
    except TypeError as exc:
        if options and "argument" in str(exc):
            flags = ", ".join("--" + k.replace("_", "-") for k in options)
            raise CLIError(f"{source_url}: this frame source takes no {flags}",
                           EXIT_USAGE) from None
        raise


def _observe(pm: Any, ev: Any, channel: str) -> None:
    from .grammar import SymbolRead

    if isinstance(ev, SymbolRead):
        pm.notify("vbc_on_symbol", symbol=ev, channel=channel)
    elif isinstance(ev, MessageDecoded):
        pm.notify("vbc_on_message", message=ev, channel=channel)
    elif isinstance(ev, ParseError):
        pm.notify("vbc_on_error", error=ev, channel=channel)


def _with_truth(trace: list[dict[str, Any]], truth_file: Path) -> list[dict[str, Any]]:
    """``trace`` with each row's true LVU (``expected``) where a ground truth lies next
    to the video (``vbc simulate`` writes one): the true shift its frames overlap most."""
    try:
        shifts = json.loads(truth_file.read_text()).get("shifts") or []
    except (OSError, ValueError, AttributeError):
        return trace
    out = []
    for row in trace:
        f0, f1 = row.get("frame_start"), row.get("frame_end")
        if f0 is None or f1 is None or row.get("expected") is not None:
            out.append(row)
            continue
        best, overlap = None, 0
        for sh in shifts:
            ov = min(f1, sh.get("frame_end", -1)) - max(f0, sh.get("frame_start", 0))
            if ov > overlap:
                best, overlap = sh.get("lvu"), ov
        out.append({**row, "expected": best} if best is not None else row)
    return out


def cmd_decode(args: argparse.Namespace) -> int:
    g = _grammar(args)
    pm = get_plugin_manager()
    spec = pm.modality(args.modality)
    _, chosen = _modality_and_options(pm, args, "decode", spec.name, "decoder")
    # A decoder chosen by a modality option (``--decoder``) has parameters of its own (the
    # modality's defaults list its default decoder's): it checks its keys itself, below.
    config = _load_config(args.config, {} if chosen else spec.decoder_defaults,
                          _decoder_choice_hint(spec, "decode"))
    if args.camera is not None and args.input:
        raise CLIError(f"give a video file or --camera N, not both (got {args.input} and "
                       f"--camera {args.camera})", EXIT_USAGE)
    config = {**config, **{opt.dest: value for opt, value in chosen}}
    _check_config(args.config, spec.decoder, config)
    # the modality's own decode options (``--max-senders``) go to its decoder
    _, given = _modality_and_options(pm, args, "decode", spec.name)
    config.update({opt.dest: value for opt, value in given if opt.kind == "value"})
    if given:  # a bad value of one of them is a usage error, said before any video opens
        try:
            spec.decoder(**config)
        except ParamError as exc:
            raise CLIError(str(exc), EXIT_USAGE) from None
    if args.key and "max_senders" in spec.decoder_defaults:
        # a link receiver keeps one sender's counters: one sender is read
        config["max_senders"] = 1
    if args.camera is not None:
        if args.camera < 0:
            raise CLIError(f"--camera takes a device number >= 0, got {args.camera}",
                           EXIT_USAGE)
        source: str | int = f"camera:{args.camera}"
    elif args.input:
        source = args.input
    else:
        raise CLIError("give a video file, a bag or --camera N", EXIT_USAGE)
    source_options = {"topic": args.topic} if args.topic else {}
    writer = EventWriter(sys.stdout, as_json=args.json, verbose=args.verbose)
    make_parser = None
    receivers: list[Any] = []
    pump = _answer_pump(args, writer, live=args.camera is not None)
    if pump is not None:
        from .link_loop import AnswerAfterWrite

        writer = AnswerAfterWrite(writer, pump)  # type: ignore[assignment]
    parallel = _link_parallel(args, spec)
    split = None
    if parallel is not None:
        from .link import SplitReceiver
        from .link_files import LinkState

        key = _link_key(args)
        split = SplitReceiver(g, key, LinkState(args.link_state).receiver(key.sender),
                              message_channel=parallel.main_channel,
                              header_channel=parallel.channel)
    if args.key:
        def make_parser(channel: str) -> Any:
            receivers.append(_answering_receiver(args, g, channel, pump, spec.name, split))
            return receivers[-1]
    stats: dict[str, Any] = {}
    try:
        _, decoder = decode_stream(g, spec.name, source, config=config, writer=writer,
                                   annotate=args.annotate, progress=not args.no_progress,
                                   source_options=source_options, out_bag=args.out_bag,
                                   stats=stats, keep_events=False, make_parser=make_parser)
    except BaseException as exc:  # answers already decided are still shown, unless Ctrl-C
        if pump is not None:
            pump.close(wait=not isinstance(exc, KeyboardInterrupt))
        raise
    finally:
        for r in receivers[:1] if split is not None else receivers:
            _link_save_receiver(args, r)  # what was verified stays, even if the source failed
    if pump is not None:
        pump.close()
    if args.out_bag:
        print(f"wrote {args.out_bag}", file=sys.stderr)
    if args.plot:
        from .plotting import plot_trace

        trace = decoder.trace()
        if isinstance(source, str):
            trace = _with_truth(trace, Path(source).with_suffix(".json"))
        plot_trace(trace, args.plot, title=f"{spec.name}: {Path(str(source)).name}")
        print(f"wrote {args.plot}", file=sys.stderr)
    if not stats["sessions"]:
        print(f"vbc: no sender seen: no session opened in {stats['frames']} frame(s) of "
              f"{source}", file=sys.stderr)
        return EXIT_NO_SENDER
    return EXIT_FAILED if stats["errors"] or (pump is not None and pump.failure) else 0


def _accepts(func: Any, name: str, named: bool = False) -> bool:
    """Whether ``func`` takes a keyword argument ``name`` (or, unless ``named``, any keyword)."""
    import inspect

    try:
        params = inspect.signature(func).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name or (p.kind is p.VAR_KEYWORD and not named) for p in params)


def cmd_bench(args: argparse.Namespace) -> int:
    g = _grammar(args)
    if args.soak is not None:
        return _soak(g, args)
    if args.link:
        return _bench_link(args, g)
    pm = get_plugin_manager()
    spec = pm.modality(args.modality)
    name = spec.name
    benchmarks = pm.benchmarks()
    if name not in benchmarks:
        raise CLIError(f"the {name} modality has no benchmark")
    run = benchmarks[name].run
    if not 1 <= args.jobs <= MAX_JOBS:
        raise CLIError(f"--jobs must be 1..{MAX_JOBS}, got {args.jobs}", EXIT_USAGE)
    # Only passed when asked for and accepted: a third-party benchmark need not know it.
    extra: dict[str, Any] = (
        {"jobs": args.jobs} if args.jobs > 1 and _accepts(run, "jobs") else {})
    if args.jobs > 1 and not extra:
        log.warning("the %s benchmark has no --jobs: it runs serially", name)
    chosen = _modality_and_options(pm, args, "bench", name, "decoder")[1]
    if args.config:
        # Named, not swallowed by **options: a benchmark that ignored it would report the
        # defaults under the config's name. A decoder chosen by --decoder checks its own
        # keys (as in vbc decode); else the modality's default decoder's.
        if not _accepts(run, "config", named=True):
            raise CLIError(f"the {name} benchmark takes no --config", EXIT_USAGE)
        extra["config"] = _load_config(args.config, {} if chosen else spec.decoder_defaults,
                                       _decoder_choice_hint(spec, "bench"))
        # a bad value is one line naming the file and the key, as in vbc decode (with the
        # options of chosen that vbc decode also hands to the decoder factory)
        _check_config(args.config, spec.decoder,
                      {**extra["config"], **{opt.dest: value for opt, value in chosen
                                             if "decode" in opt.commands}})
    for opt, value in chosen:
        if not _accepts(run, opt.dest, named=True):
            raise CLIError(f"the {name} benchmark takes no {opt.flag}", EXIT_USAGE)
        extra[opt.dest] = value
    if _accepts(run, "split", named=True):  # named: **options would ignore it
        extra["split"] = args.split
    elif args.split != "dev":
        raise CLIError(f"the {name} benchmark has no {args.split} split", EXIT_USAGE)
    if getattr(args, "no_sender", None) is not None:
        if not _accepts(run, "no_sender_minutes", named=True):
            raise CLIError(f"the {name} benchmark has no --no-sender run", EXIT_USAGE)
        if not 0 < args.no_sender <= SOAK_MAX_MINUTES:
            raise CLIError(f"--no-sender takes minutes > 0 and <= {SOAK_MAX_MINUTES}, got "
                           f"{args.no_sender}", EXIT_USAGE)
        extra["no_sender_minutes"] = args.no_sender
    result = run(quick=args.quick, out=args.out, grammar=g,
                 messages=bench_messages(g, args.split), progress=not args.no_progress,
                 **extra)
    result.setdefault("split", args.split)
    if args.json:
        print(json.dumps(result))
    else:
        print(_bench_summary(result))
        if args.out:
            print(f"full results: {args.out}")
    return 0


#: The longest soak ``vbc bench --soak`` runs (minutes).
SOAK_MAX_MINUTES = 24 * 60


def _soak(g: Grammar, args: argparse.Namespace) -> int:
    """``vbc bench --soak MINUTES``: live decoding of a looping simulated stream (soak.py)."""
    from .soak import run_soak

    if not 0 < args.soak <= SOAK_MAX_MINUTES:
        raise CLIError(f"--soak takes minutes > 0 and <= {SOAK_MAX_MINUTES} (a day), got "
                       f"{args.soak}", EXIT_USAGE)
    result = run_soak(g, args.soak, modality=args.modality)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(result) if args.json else _bench_summary(result))
    ok = (result["sessions_found"] == result["sessions_clean"] == result["sessions_sent"]
          and result["messages_decoded"] == result["messages_sent"]
          and not result["messages_wrong"])
    return 0 if ok else EXIT_FAILED


def _bench_summary(result: dict[str, Any], indent: str = "") -> str:
    """The benchmark's figures as aligned ``name: value`` lines (nested tables indented)."""
    lines = []
    for key, value in result.items():
        if isinstance(value, dict):
            lines.append(f"{indent}{key}:")
            lines.append(_bench_summary(value, indent + "  "))
        elif isinstance(value, list):
            if key == "table" and value and all(isinstance(r, dict) for r in value):
                lines.append(f"{indent}{key}:")
                lines.append(_table(value, indent + "  "))
            elif value and not isinstance(value[0], (dict, list)):
                lines.append(f"{indent}{key}: {', '.join(map(str, value))}")
            else:
                lines.append(f"{indent}{key}: {len(value)} rows (see --json / --out)")
        else:
            if isinstance(value, float):
                value = f"{value:.4g}"
            lines.append(f"{indent}{key}: {value}")
    return "\n".join(line for line in lines if line)


def _table(rows: list[dict[str, Any]], indent: str = "") -> str:
    """Rows of flat values as an aligned text table, the first row's keys as its header."""
    keys = list(rows[0])

    def cell(v: Any) -> str:
        return "-" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)

    cells = [keys] + [[cell(r.get(k)) for k in keys] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(keys))]
    return "\n".join(indent + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True))
                     .rstrip() for row in cells)


def _tuned_decoder(pm: Any, modality: str) -> tuple[dict[str, Any], str]:
    """The parameters (with defaults) of the decoder ``vbc tune`` tunes for ``modality``,
    and the options that run it (empty: the modality's default decoder)."""
    try:
        spec = pm.tunable(modality)
    except PluginError:  # a study of a modality no longer tunable: its default decoder
        return pm.modality(modality).decoder_defaults, ""
    if spec.decoder_defaults is None:
        return pm.modality(modality).decoder_defaults, spec.decoder
    return dict(spec.decoder_defaults), spec.decoder


def _check_study_space(study: Any, names: Any, what: str) -> None:
    """Refuse (one line, exit 2) a study whose trials have parameters not in ``names``."""
    from . import tune

    outside = tune.parameters_outside(study, names)
    if outside:
        raise CLIError(f"study {study.study_name} has trials of parameter(s) "
                       f"{', '.join(outside[:4])}{', ...' if len(outside) > 4 else ''} not "
                       f"{what}: another decoder's study, its scores would not compare "
                       "(use another --study)", EXIT_USAGE)


def cmd_tune(args: argparse.Namespace) -> int:
    """Search a modality's declared parameters on the dev split (``vbc_core.tune``)."""
    from . import tune

    tune.check_split(args.split)
    if args.modality is None:  # the default modality (ModalitySpec.default)
        args.modality = get_plugin_manager().modality(None).name
    study_name = args.study or f"vbc-{args.modality}-{args.split}"
    if args.report:
        optuna = tune.import_optuna()
        try:
            study = optuna.load_study(study_name=study_name,
                                      storage=tune.open_storage(args.storage))
        except KeyError:
            raise CLIError(f"no study {study_name!r} in {args.storage or tune.DEFAULT_STORAGE}"
                           ) from None
        rep = tune.report(study)
        if args.plot:
            tune.plot_report(rep, args.plot)
            print(f"wrote {args.plot}", file=sys.stderr)
        if args.out:
            if not rep["best"]:
                raise CLIError(f"study {study_name} has no completed trial yet")
            defaults, use = _tuned_decoder(get_plugin_manager(),
                                           rep.get("modality", args.modality))
            _check_study_space(study, defaults, "decoder parameters of its modality")
            Path(args.out).write_text(tune.best_toml(study, defaults, use), encoding="utf-8")
            print(f"wrote {args.out}", file=sys.stderr)
        print(json.dumps(rep) if args.json else tune.format_report(rep))
        return 0
    if args.trials < 1 or not 1 <= args.jobs <= MAX_JOBS:
        raise CLIError(f"--trials must be >= 1 and --jobs 1..{MAX_JOBS}", EXIT_USAGE)
    pm = get_plugin_manager()
    spec = pm.tunable(args.modality)
    decoder_defaults, use = _tuned_decoder(pm, args.modality)
    defaults = tune.defaults_in_space(spec, decoder_defaults)
    job = tune.Job(modality=args.modality, storage=args.storage, study=study_name,
                   trials=args.trials, split=args.split, clips=args.clips,
                   grammar=args.grammar, cache=args.cache, penalty=args.penalty, seed=args.seed)
    study, _new = tune.create_study(job, defaults)
    for key, want in (("modality", job.modality), ("split", job.split), ("clips", job.clips),
                      ("penalty", job.penalty)):
        if key in study.user_attrs and study.user_attrs[key] != want:
            raise CLIError(f"study {study_name} was made with {key} = "
                           f"{study.user_attrs[key]!r}, not {want!r}: its scores would not "
                           "compare (use the same, or another --study)", EXIT_USAGE)
    # before any trial: a study of another space (the removed legacy decoder's, under the
    # same default name) would rank its scores with these and end in a config none takes
    _check_study_space(study, [p.name for p in spec.parameters],
                       f"in the {args.modality} tuning space")
    if spec.prepare is not None:
        spec.prepare(split=job.split, clips=job.clips, grammar=_grammar(args),
                     cache=job.cache, jobs=args.jobs)
    study = tune.run(job, jobs=args.jobs, spec=spec, progress=not args.no_progress)
    rep = tune.report(study)
    if args.out:
        Path(args.out).write_text(tune.best_toml(study, decoder_defaults, use),
                                  encoding="utf-8")
    if args.json:
        print(json.dumps(rep))
    else:
        print(tune.format_report(rep))
        if args.out:
            print(f"best configuration: {args.out} (vbc decode/bench {use + ' ' if use else ''}"
                  f"--config {args.out})")
    return 0


def cmd_send(args: argparse.Namespace) -> int:
    g = _grammar(args)
    pm = get_plugin_manager()
    messages, lvus = _session(g, args.message)
    if getattr(args, "await_answer", None):
        _check_await_args(args)
    link = _link_frame(args, g, lvus)
    if link is not None:
        lvus = link[0]
    from .link_loop import Actuation

    if getattr(args, "await_answer", None):
        return _send_awaiting(args, g, messages, link)
    actuation = Actuation(pm, args.actuator, _actuator_options(args))
    auth = f", authenticated as counter {link[1]['counter']}" if link is not None else ""
    print(f"sending: {session_text(messages)} ({len(lvus)} symbols{auth}) via {args.actuator}",
          file=sys.stderr)
    result = actuation.send(lvus, meta={"text": session_text(messages), "lvu": lvus})
    if result is not None and hasattr(result, "to_json"):
        data = result.to_json()
        print(data if isinstance(data, str) else json.dumps(data))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """Simulate the M13 session at 3 m and decode it (the README's main job)."""
    import tempfile

    g = _grammar(args)
    messages, lvus = _session(g, M13)
    print(f"sending   : {session_text(messages)}")
    print(f"LVU       : {','.join(map(str, lvus))}")
    with tempfile.TemporaryDirectory(prefix="vbc-demo-") as tmp:
        # the default modality (the README's main job is the motion one); .mkv stays
        # readable up to a cut (docs/video-io.md)
        out = args.out or os.path.join(tmp, "m13_3m.mkv")
        _simulate(g, M13, out, None, {"distance": args.distance, "seed": args.seed})
        print(f"simulated : {out} at {args.distance:g} m (C270-like camera, 640x480, 30 FPS)")
        writer = EventWriter(sys.stdout, as_json=False) if args.verbose else None
        events, decoder = decode_stream(g, None, out, config={}, writer=writer,
                                        progress=True)
    decoded = [e for e in events if isinstance(e, MessageDecoded)]
    for m in decoded:
        print(f"decoded   : {m.text}\n            {m.sentence}")
    errors = [e for e in events if isinstance(e, ParseError)]
    for e in errors:
        print(f"error     : {e.reason}")
    ok = [m.message for m in decoded] == messages and not errors
    ended = any(isinstance(e, SessionEnded) and e.clean for e in events)
    print("result    : " + ("all messages decoded correctly" if ok and ended
                            else "decoding did not reproduce the session"))
    return 0 if ok else EXIT_FAILED


# -- modality-declared options -----------------------------------------------------------------
def _option_dest(opt: CliOption) -> str:
    return opt.flag.lstrip("-").replace("-", "_")


def _declared_options(pm: PluginManager, command: str
                      ) -> dict[str, list[tuple[str, CliOption]]]:
    """Flag -> [(modality, option)] of every modality option of ``command``."""
    out: dict[str, list[tuple[str, CliOption]]] = {}
    for name, spec in pm.modalities().items():
        for opt in spec.cli_options:
            if command in opt.commands:
                out.setdefault(opt.flag, []).append((name, opt))
    # a simulator's own options belong to every modality it renders
    for sim in pm.simulators().values():
        for opt in getattr(sim, "cli_options", ()):
            if command in opt.commands:
                for name in sim.modalities:
                    if name in pm.modalities():
                        out.setdefault(opt.flag, []).append((name, opt))
    return out


def _any_modality_option(pm: PluginManager, args: argparse.Namespace, command: str) -> bool:
    return any(getattr(args, _option_dest(owners[0][1]), None) is not None
               for owners in _declared_options(pm, command).values())


def _modality_and_options(pm: PluginManager, args: argparse.Namespace, command: str,
                          modality: str | None, kind: str | None = None
                          ) -> tuple[ModalitySpec, list[tuple[CliOption, str]]]:
    """The modality ``command`` runs and its own options given on the command line, as
    (that modality's option, value) pairs (``kind``: only options of that kind).

    The modality is ``modality``, else the one every option given belongs to when they are
    all outputs (``--waypoints`` says what is encoded), else the default. An option of
    another modality is refused.
    """
    declared = _declared_options(pm, command)
    given = {flag: value for flag, owners in declared.items()
             if (value := getattr(args, _option_dest(owners[0][1]), None)) is not None
             and (kind is None or owners[0][1].kind == kind)}
    owners_of = {flag: {name: opt for name, opt in declared[flag]} for flag in given}
    outputs_only = all(declared[flag][0][1].kind == "output" for flag in given)
    if modality is None and given and outputs_only:
        common = set.intersection(*(set(owners) for owners in owners_of.values()))
        if len(common) != 1:
            raise CLIError(f"{', '.join(given)}: give --modality (these options belong to "
                           f"{', '.join(sorted(common)) or 'different modalities'})",
                           EXIT_USAGE)
        modality = common.pop()
    spec = pm.modality(modality)
    out = []
    for flag, value in given.items():
        if spec.name not in owners_of[flag]:
            need = " or ".join(f"--modality {m}" for m in sorted(owners_of[flag]))
            raise CLIError(f"{flag} needs {need}", EXIT_USAGE)
        out.append((owners_of[flag][spec.name], value))
    return spec, out


def _add_modality_options(sp: argparse.ArgumentParser, pm: PluginManager | None,
                          command: str) -> None:
    """Add the options modalities declare for ``command`` (one flag once, whoever declares
    it; a flag clashing with a built-in one is skipped with a warning)."""
    if pm is None:
        return
    for flag, owners in _declared_options(pm, command).items():
        opt = owners[0][1]
        names = ", ".join(name for name, _ in owners)
        kwargs: dict[str, Any] = (
            {"action": opt.action, "default": None} if opt.action == "store_true"
            else {"metavar": opt.metavar, "type": opt.type,
                  **({"action": opt.action} if opt.action else {})})
        if opt.choices:
            kwargs["choices"] = opt.choices
        try:
            sp.add_argument(flag, dest=_option_dest(opt), help=f"{opt.help} ({names})",
                            **kwargs)
        except argparse.ArgumentError as exc:
            log.warning("modality option %s of %s not added: %s", flag, names, exc)


# -- link layer: keys, authenticated sessions, exchanges (docs/link.md) -----------------------
def _link_args(sp: argparse.ArgumentParser, sender: bool = False,
               parallel: bool = False) -> None:
    sp.add_argument("--key", metavar="KEYFILE",
                    help="authenticate sessions with this pair's key (vbc keygen)")
    sp.add_argument("--link-state", metavar="FILE",
                    help="counters kept across runs (written atomically)")
    if parallel:
        sp.add_argument("--link-parallel", action="store_true",
                        help="with --key and a modality that sends two sessions at once "
                             "(an arm with an LED on it): the link header on the second "
                             "(the LED), in parallel with the message (docs/link.md)")
    if sender:
        sp.add_argument("--counter", type=int, metavar="N",
                        help="the session's counter (default: the next one in --link-state, "
                             "else 1)")


def _link_key(args: argparse.Namespace) -> Any:
    from .link_files import read_key

    return read_key(args.key) if getattr(args, "key", None) else None


def _link_frame(args: argparse.Namespace, g: Grammar,
                lvus: list[int]) -> tuple[list[int], dict[str, Any]] | None:
    """With ``--key``: the session's symbols behind the link header, under the next counter
    (taken from ``--link-state`` and advanced there before anything is sent)."""
    key = _link_key(args)
    if key is None:
        return None
    from .link import session_frame
    from .link_files import LinkState

    state = LinkState(args.link_state)
    counter = args.counter if args.counter is not None else state.next_counter(key.sender)
    if counter < 1:
        raise CLIError(f"--counter must be >= 1, got {counter}", EXIT_USAGE)
    framed = session_frame(g, key, counter, lvus)
    if args.counter is None and args.link_state is None:
        log.warning("no --link-state: counter 1, which a receiver accepts only once")
    state.set_next_counter(key.sender, max(counter + 1, state.next_counter(key.sender)))
    state.save()
    header = len(framed) - len(lvus)
    return framed, {"sender": key.sender, "counter": counter, "header_symbols": header}


def _link_header_symbols(g: Grammar, framed: list[int]) -> list[Any]:
    from .grammar import EncodedSymbol

    spec = g.link
    assert spec is not None
    return ([EncodedSymbol("LinkCounter", "counter digit", k)
             for k in framed[:spec.counter_digits]]
            + [EncodedSymbol("LinkTag", "tag symbol", k)
               for k in framed[spec.counter_digits:spec.header_len]])


def _link_parallel(args: argparse.Namespace, spec: ModalitySpec) -> Any:
    """``--link-parallel``: the modality's :class:`ParallelSession`, refused where it has none."""
    if not getattr(args, "link_parallel", False):
        return None
    if not getattr(args, "key", None):
        raise CLIError("--link-parallel sends the link header: give --key too", EXIT_USAGE)
    if spec.parallel_session is None:
        raise CLIError(f"the {spec.name} modality sends one session at a time: "
                       "--link-parallel needs one that sends two (see vbc plugins)", EXIT_USAGE)
    return spec.parallel_session


def _link_slot(sender: str, channel: str, modality: str) -> str:
    """Where a receiver's state is kept in the link-state file: the sender id for the
    modality's own channel (as always), ``sender@channel`` for each other channel of a
    decoder that speaks on several (an arm and its LED), so they do not overwrite each other."""
    return sender if channel in ("", modality) else f"{sender}@{channel}"


def _link_receiver(args: argparse.Namespace, g: Grammar, channel: str = "",
                   modality: str = "") -> Any:
    key = _link_key(args)
    if key is None:
        return None
    from .link import LinkReceiver
    from .link_files import LinkState

    slot = _link_slot(key.sender, channel, modality)
    return LinkReceiver(g, key, LinkState(args.link_state).receiver(slot, key.sender),
                        channel=channel, slot=slot)


def _link_save_receiver(args: argparse.Namespace, receiver: Any) -> None:
    from .link_files import LinkState

    if args.link_state:
        state = LinkState(args.link_state)
        state.set_receiver(receiver.slot, receiver.state)
        state.save()


def _link_save(args: argparse.Namespace, events: list[Any]) -> None:
    from .link import StateChanged
    from .link_files import LinkState

    changes = [e for e in events if isinstance(e, StateChanged)]
    if args.link_state and changes:
        state = LinkState(args.link_state)
        for e in changes:
            state.set_receiver(e.slot, e.state)
        state.save()


def _link_report(events: list[Any]) -> dict[str, Any]:
    from .link import Accepted, Answer

    acc = [e.counter for e in events if isinstance(e, Accepted)]
    answers = [{"kind": e.kind, "counter": e.counter, "lvu": list(e.lvus)}
               for e in events if isinstance(e, Answer)]
    return {"authenticated": acc[0] if acc else None, "answers": answers}


# -- link layer on real actuators: the receiver's answers, the sender's wait ----------------


def _actuator_options(args: argparse.Namespace, log_dest: str = "log",
                      out_dest: str | None = "out") -> dict[str, Any]:
    """The actuator factory's options from the command line (those given)."""
    names = {"port": "port", "host": "host", "window_pose": "window_pose",
             "dry_run": "dry_run", "baudrate": "baudrate", "log": log_dest}
    if out_dest:
        names["out"] = out_dest
    opts = {k: getattr(args, dest, None) for k, dest in names.items()}
    return {k: v for k, v in opts.items() if v is not None}


def _answer_actuator_args(sp: argparse.ArgumentParser) -> None:
    g = sp.add_argument_group("answering on an actuator (with --key; docs/link.md)")
    g.add_argument("--answer-actuator", metavar="NAME",
                   help="show each ACK/NACK on this actuator (led, ur5e, sim) as soon as "
                        "the receiver decides; decoding goes on")
    g.add_argument("--port", help="LED: serial port or URL")
    g.add_argument("--baudrate", type=int)
    g.add_argument("--host", help="UR5e: controller address")
    g.add_argument("--window-pose", metavar="x,y,z,rx,ry,rz")
    g.add_argument("--dry-run", action="store_true", default=None,
                   help="UR5e: pre-flight each answer, move nothing")
    g.add_argument("--answer-log", metavar="OUT.csv", help="the actuator's log of each answer")
    g.add_argument("--answer-out", metavar="VIDEO",
                   help="sim: each answer's video ({n}, {counter}, {kind} are filled in)")
    g.add_argument("--answer-timing", action="append", default=[], metavar="KEY=VALUE",
                   help="an encoder parameter of the answer's modality, e.g. pulse=0.05 for "
                        "the LED (repeatable; the sender decodes with the same ones)")


def _key_values(items: Sequence[str], flag: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        name, eq, text = item.partition("=")
        if not eq or not name:
            raise CLIError(f"{flag} wants KEY=VALUE, got {item!r}", EXIT_USAGE)
        value: Any = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                continue
        out[name.strip().replace("-", "_")] = value
    return out


def _answer_pump(args: argparse.Namespace, writer: EventWriter, live: bool) -> Any:
    """``--answer-actuator``: the actuator opened before decoding starts (a missing port is
    one line before anything is read), answers threaded for a live camera."""
    if not args.answer_actuator:
        given = [f for f in ("port", "host", "answer_out", "answer_log")
                 if getattr(args, f, None)] + (["answer_timing"] if args.answer_timing else [])
        if given:
            raise CLIError(f"--{given[0].replace('_', '-')} needs --answer-actuator",
                           EXIT_USAGE)
        return None
    if not args.key:
        raise CLIError("--answer-actuator needs --key (answers are authenticated)", EXIT_USAGE)
    from .link_loop import Actuation, AnswerPump

    options = _actuator_options(args, log_dest="answer_log", out_dest=None)
    timing = _key_values(args.answer_timing, "--answer-timing")
    try:
        actuation = Actuation(get_plugin_manager(), args.answer_actuator, options, timing)
    except PluginError:
        raise
    except Exception as exc:  # a port that is not there, a robot that does not answer
        raise CLIError(f"cannot open the answer actuator {args.answer_actuator}: {exc}"
                       ) from None

    def report(row: dict[str, Any]) -> None:
        if writer.as_json:
            writer.stream.write(json.dumps(row) + "\n")
        elif row["event"] == "answer_sent":
            writer.stream.write(f"answer {row['kind'].upper()} for counter {row['counter']} "
                                f"shown on {row['actuator']}\n")
        writer.stream.flush()

    def failed(line: str) -> None:
        print(f"vbc: error: {line}", file=sys.stderr, flush=True)

    return AnswerPump(actuation, threaded=live, report=report, on_failure=failed,
                      out_pattern=args.answer_out)


def _answering_receiver(args: argparse.Namespace, g: Grammar, channel: str, pump: Any,
                        modality: str = "", split: Any = None) -> Any:
    """The receiver of one channel with its edge duties; ``split`` (a SplitReceiver): that
    channel's view of it (the header and the messages on two channels)."""
    from .link_loop import AnsweringReceiver

    def persist(change: Any) -> None:
        _link_save(args, [change])

    inner = (split.view(channel) if split is not None
             else _link_receiver(args, g, channel=channel, modality=modality))
    return AnsweringReceiver(inner, persist, pump)


def _await_answer_args(sp: argparse.ArgumentParser) -> None:
    g = sp.add_argument_group("waiting for the receiver's answer (with --key; docs/link.md)")
    g.add_argument("--await-answer", metavar="SOURCE",
                   help="after sending, watch SOURCE (camera:N, a video file or URL) for the "
                        "ACK/NACK; retransmit on NACK or timeout; exit 0 only when delivered")
    g.add_argument("--answer-modality",
                   help="how the receiver answers (default: the sending modality's "
                        "answer_modality, the LED)")
    g.add_argument("--answer-config", metavar="FILE.toml",
                   help="decoder parameters for the answers")
    g.add_argument("--timeout", type=_finite, metavar="SEC",
                   help="wait per attempt (default: the longest answer at the answer "
                        "modality's default timing, plus 4 s)")
    g.add_argument("--attempts", type=int, default=5, metavar="N",
                   help="attempts before the session is reported not delivered")
    g.add_argument("--json", action="store_true", help="JSON lines, one event each")


def _answer_timeout(g: Grammar, modality: str) -> float:
    """The default wait: the longest answer frame's duration at the modality's default
    timing, plus 2 s either side (the receiver's decision after our closing TC, loading
    its actuator; the tail of the answer)."""
    from .link import link_spec
    from .link.frame import longest_answer
    from .link_bench import encoder_duration

    return encoder_duration(modality)(longest_answer(link_spec(g))) + 4.0


def _check_await_args(args: argparse.Namespace) -> None:
    """Refused before a counter is spent."""
    if not args.key:
        raise CLIError("--await-answer needs --key (an answer is authenticated)", EXIT_USAGE)
    if not 1 <= args.attempts <= MAX_ATTEMPTS:
        raise CLIError(f"--attempts must be 1..{MAX_ATTEMPTS}, got {args.attempts}", EXIT_USAGE)
    if args.timeout is not None and not 0 < args.timeout <= MAX_ANSWER_WAIT:
        raise CLIError(f"--timeout must be above 0 and at most {MAX_ANSWER_WAIT:g} s, got "
                       f"{args.timeout}", EXIT_USAGE)


def _send_awaiting(args: argparse.Namespace, g: Grammar, messages: list,
                   link: tuple[list[int], dict[str, Any]] | None) -> int:
    """``vbc send --await-answer SOURCE``: the sender's stop-and-wait on real I/O."""
    from .link import Delivered, LinkSender
    from .link_files import LinkState
    from .link_loop import Actuation, AnswerWatch, send_until_answered

    assert link is not None  # _check_await_args
    pm = get_plugin_manager()
    if args.answer_modality is None:  # ModalitySpec.answer_modality of the sender's
        args.answer_modality = pm.modality(None).answer_modality
    spec = pm.modality(args.answer_modality)
    config = _load_config(args.answer_config, spec.decoder_defaults)
    timeout = args.timeout if args.timeout is not None else _answer_timeout(
        g, args.answer_modality)
    _, info = link
    _, plain = _session(g, args.message)
    key = _link_key(args)
    state = LinkState(args.link_state)
    sender = LinkSender(g, key, next_counter=info["counter"], max_attempts=args.attempts,
                        acked=min(state.acked(key.sender), info["counter"] - 1))
    if sender.ahead > sender.spec.window // 2:
        log.warning("counter %d runs %d sessions ahead of the last acknowledged one (%d): a "
                    "receiver that missed them all places at most %d ahead (docs/link.md)",
                    info["counter"], sender.ahead, sender.acked, sender.spec.window // 2)
    # The answers' camera first: a source that cannot be opened moves nothing.
    try:
        watch = AnswerWatch(pm, args.await_answer, args.answer_modality, config)
    except PluginError:
        raise
    except Exception as exc:
        raise CLIError(f"cannot watch {args.await_answer} for the answer: {exc}") from None
    try:
        actuation = Actuation(pm, args.actuator, _actuator_options(args))
    except BaseException:
        watch.close()
        raise
    text = session_text(messages)

    def report(row: dict[str, Any]) -> None:
        if args.json:
            print(json.dumps(row), flush=True)
        elif row["event"] == "transmit":
            print(f"sending: {text} ({row['symbols']} symbols, authenticated as counter "
                  f"{row['counter']}, attempt {row['attempt']}) via {args.actuator}",
                  file=sys.stderr)
        elif row["event"] in ("answer", "timeout", "ignored"):
            what = (f"{row['kind'].upper()} read" if row["event"] == "answer"
                    else f"no answer within {timeout:g} s" if row["event"] == "timeout"
                    else f"ignored an answer: {row['reason']}")
            print(f"  counter {row['counter']}: {what}", file=sys.stderr)

    def send(tx: Any) -> Any:
        return actuation.send(tx.lvus, meta={"text": text, "lvu": list(tx.lvus)})

    try:
        verdict = send_until_answered(sender, plain, send, watch, timeout, report)
    except (OSError, RuntimeError, ValueError) as exc:
        raise CLIError(f"{exc} (while sending counter {info['counter']}; "
                       "not delivered)") from None
    finally:
        watch.close()
        actuation.close()
    ok = isinstance(verdict, Delivered)
    if ok and args.link_state:
        state = LinkState(args.link_state)
        state.set_acked(key.sender, max(verdict.counter, state.acked(key.sender)))
        state.save()
    row = {"event": "delivered" if ok else "not_delivered", "counter": verdict.counter,
           "attempts": verdict.attempts}
    if not ok:
        row["reason"] = verdict.reason
    if args.json:
        print(json.dumps(row))
    else:
        print(f"{'delivered' if ok else 'not delivered'}: counter {verdict.counter} after "
              f"{verdict.attempts} attempt(s)" + ("" if ok else f" ({verdict.reason})"))
    return 0 if ok else EXIT_FAILED


def cmd_keygen(args: argparse.Namespace) -> int:
    from .link_files import keygen

    key = keygen(args.keyfile, args.sender, force=args.force)
    print(f"wrote {args.keyfile} (mode 0600) for sender {key.sender!r}: give the same file "
          "to the receiver", file=sys.stderr)
    return 0


def cmd_exchange(args: argparse.Namespace) -> int:
    import random

    from .link import ChannelModel, LinkKey
    from .link_bench import default_timing, link_pair, run_model, run_video, symbol_errors

    g = _grammar(args)
    forward, backward = link_pair()  # measured error rates where none is given
    if args.off_by_one is None:
        args.off_by_one = symbol_errors(forward)
    if args.answer_off_by_one is None:
        args.answer_off_by_one = symbol_errors(backward)
    # Without --key a key drawn from the seed: the same command gives the same figures.
    key = _link_key(args) or LinkKey(random.Random(args.seed).randbytes(32), "sim")
    for name in ("loss", "symbol_loss", "off_by_one", "answer_off_by_one", "forge", "replay"):
        value = getattr(args, name)
        if not 0.0 <= value <= 1.0:
            raise CLIError(f"--{name.replace('_', '-')} must be in [0, 1], got {value}",
                           EXIT_USAGE)
    if not (1 <= args.runs <= MAX_RUNS and 1 <= args.max_attempts <= MAX_ATTEMPTS):
        raise CLIError(f"--runs must be 1..{MAX_RUNS} and --max-attempts 1..{MAX_ATTEMPTS}",
                       EXIT_USAGE)
    if not 0.0 <= args.turnaround <= MAX_TURNAROUND:
        raise CLIError(f"--turnaround must be 0..{MAX_TURNAROUND:g} s, got {args.turnaround}",
                       EXIT_USAGE)
    for text in args.messages:
        _session(g, text)  # every message must be valid before anything runs
    timing = default_timing(args.turnaround)
    split = None
    parallel_model = None
    if args.link_parallel:
        from .link_bench import parallel_timing

        parallel, timing = parallel_timing(g, args.turnaround)
        split = (parallel.main_channel, parallel.channel)
        pm = get_plugin_manager()
        parallel_model = ChannelModel(args.loss, args.symbol_loss,
                                      symbol_errors(pm.modality(parallel.modality)))
    if args.video:
        if args.runs > 1:
            raise CLIError("--video runs one exchange (several: vbc bench --link)", EXIT_USAGE)
        result = run_video(g, key, args.messages, seed=args.seed, session_loss=args.loss,
                           max_attempts=args.max_attempts, timing=timing,
                           distance=args.distance, forge=args.forge, replay=args.replay,
                           split=split)
    else:
        model = ChannelModel(args.loss, args.symbol_loss, args.off_by_one)
        answers = ChannelModel(args.loss, args.symbol_loss, args.answer_off_by_one)
        if args.runs == 1:
            from .link import ModelChannel, exchange
            from .link_bench import session_lvus

            rng = random.Random(args.seed)
            result = exchange(g, key, session_lvus(g, args.messages),
                              ModelChannel(model, rng, answers, parallel_model),
                              timing, rng=rng, max_attempts=args.max_attempts,
                              forge=args.forge, replay=args.replay, split=split).to_json()
        else:
            result = run_model(g, key, args.messages, runs=args.runs, seed=args.seed,
                               model=model, max_attempts=args.max_attempts, timing=timing,
                               forge=args.forge, replay=args.replay, answers=answers,
                               split=split, parallel=parallel_model)
    if split:
        result["link_parallel"] = {"messages_on": split[0], "header_on": split[1]}
    if args.json:
        print(json.dumps(result))
    else:
        print(_bench_summary(result))
    return 0


def cmd_link_info(args: argparse.Namespace) -> int:
    """``vbc link-info``: the grammar's link frame -- forgery chance, lockout, and the seconds
    it adds to each bench message at the default timings (docs/link.md)."""
    from .bench_messages import DEFAULT_SET, bench_messages
    from .link import LinkError, link_spec
    from .link_bench import frame_costs

    g = _grammar(args)
    try:
        link_spec(g)
    except LinkError as exc:
        raise CLIError(str(exc)) from None
    texts = (dict(DEFAULT_SET) if g.name == "default"
             else {name: text for name, text in bench_messages(g)})
    result = frame_costs(g, texts, keys=args.keys)
    if args.json:
        print(json.dumps(result))
        return 0
    lk = result["lockout"]
    print(f"tag {result['tag_bits']} bits in {result['tag_symbols']} symbols, counter "
          f"{result['counter_digits']} base-{result['digit_base']} digits: forgery "
          f"{result['forgery_per_attempt']} per attempt; lockout after {lk['after_failures']} "
          f"failed tags, {lk['first_s']:g} s doubling: {lk['guesses_first_day']} guesses in the "
          f"first day (p < {lk['forgery_first_day_p']:.2g})")
    for row in result["rows"]:
        cells = [f"{m} {c['plain_s']} -> {c['authenticated_s']} s ({c['longer_pct']:+} %)"
                 for m, c in row.items() if isinstance(c, dict)]
        print(f"  {row['message']:<4} " + "; ".join(cells))
    return 0


def _bench_link(args: argparse.Namespace, g: Grammar) -> int:
    """``vbc bench --link``: the link layer's figures (docs/link.md)."""
    from .link_bench import link_bench

    result = link_bench(g, quick=args.quick)
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=1), encoding="utf-8")
    print(json.dumps(result) if args.json else _bench_summary(result))
    return 0


def _exchange_args(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--loss", type=_finite, default=0.3, metavar="P",
                    help="probability a whole session (either way) is missed")
    sp.add_argument("--symbol-loss", type=_finite, default=0.0, metavar="P",
                    help="per symbol: missed without a trace")
    sp.add_argument("--off-by-one", type=_finite, metavar="P",
                    help="per sent symbol: read one LVU off (default: the sending modality's "
                         "measured rate, e.g. the motion bench's 54 of 3000 shifts wrong)")
    sp.add_argument("--answer-off-by-one", type=_finite, metavar="P",
                    help="per answer symbol (the LED): default its modality's measured rate "
                         "(the light bench's 0.08 %%)")
    sp.add_argument("--max-attempts", type=int, default=5, metavar="N",
                    help="attempts per session before it is reported not delivered (1..100)")
    sp.add_argument("--turnaround", type=_finite, default=1.0, metavar="S",
                    help="seconds from a session's end to the answer's start (0..600)")


# -- argument parsing ------------------------------------------------------------------------
class _ArgumentParser(argparse.ArgumentParser):
    """A bad flag is one line on stderr, like every other error (argparse adds the usage)."""

    def error(self, message: str) -> Any:  # argparse's hook; it must not return
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _log_warning(message: Any, category: type[Warning], filename: str, lineno: int,
                 file: Any = None, line: str | None = None) -> None:
    """``warnings.showwarning`` for the command: one log line (shown at DEBUG), not the
    source-line dump a numpy RuntimeWarning would otherwise print on stderr."""
    log.debug("%s: %s (%s:%s)", category.__name__, message, filename, lineno)


def build_parser(pm: PluginManager | None = None) -> argparse.ArgumentParser:
    """The argument parser; ``pm``'s modalities add their own options (``CliOption``)."""
    p = _ArgumentParser(prog="vbc", description="Vision-based, network-free robot "
                                "communication: encode, simulate, decode, send.")
    p.add_argument("--version", action="version", version=f"vbc {__version__}")
    p.add_argument("--log-level", default=os.environ.get("VBC_LOG_LEVEL", "WARNING"))
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")

    def grammar_opt(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("--grammar", metavar="FILE|NAME",
                        help="grammar file or installed grammar name (default: default)")

    sp = sub.add_parser("grammar", help="validate or show grammar files")
    gsub = sp.add_subparsers(dest="grammar_cmd", required=True, metavar="ACTION")
    v = gsub.add_parser("validate", help="check grammar files and report every problem")
    v.add_argument("files", nargs="+", metavar="FILE")
    s = gsub.add_parser("show", help="print a grammar's ATN readably (or as Graphviz DOT)")
    s.add_argument("file", metavar="FILE|NAME")
    s.add_argument("--dot", metavar="OUT.dot", help="write a Graphviz DOT drawing instead")
    s.add_argument("--json", action="store_true", help="the grammar's symbols as JSON")
    sp.set_defaults(func=cmd_grammar)

    sp = sub.add_parser("encode", help="message text -> LVU list (and a modality's output)")
    sp.add_argument("message")
    grammar_opt(sp)
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--modality", help="also encode for this modality (see vbc plugins)")
    sp.add_argument("--out", metavar="OUT.csv", help="write the modality's output (its CSV)")
    _add_modality_options(sp, pm, "encode")
    _link_args(sp, sender=True)
    sp.set_defaults(func=cmd_encode)

    sp = sub.add_parser("parse", help="LVU list -> messages")
    sp.add_argument("lvus", metavar="2,1,3,...")
    grammar_opt(sp)
    sp.add_argument("--json", action="store_true")
    _link_args(sp)
    sp.set_defaults(func=cmd_parse)

    sp = sub.add_parser("plugins", help="list installed plugins and what they provide")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_plugins)

    sp = sub.add_parser("simulate", help="render what a webcam sees of a sender")
    sp.add_argument("message")
    sp.add_argument("--out", metavar="VIDEO")
    sp.add_argument("--out-bag", metavar="BAG",
                    help="also (or instead) write the frames to a ROS 2 bag (see docs/ros.md)")
    sp.add_argument("--modality", help=DEFAULT_MODALITY_HELP)
    grammar_opt(sp)
    sp.add_argument("--distance", type=_finite,
                    help="metres, 0.5..10 (default 3; decoding is benchmarked at 1..5)")
    sp.add_argument("--lighting", choices=["nominal", "dim"])
    sp.add_argument("--fps", type=_finite, help="frames per second, 1..240 (default 30)")
    sp.add_argument("--background", metavar="FILE|texture|room|plain")
    sp.add_argument("--distractors", type=int, help="people walking by, 0..50 (default 0)")
    sp.add_argument("--seed", type=int, help="0..2^32-1 (default 0)")
    _add_modality_options(sp, pm, "simulate")
    sp.add_argument("--json", action="store_true", help="a JSON summary of what was written")
    sp.add_argument("--no-progress", action="store_true")
    _link_args(sp, sender=True, parallel=True)
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("decode", help="decode messages from a video file, a bag or a camera")
    sp.add_argument("input", nargs="?", metavar="VIDEO|BAG")
    sp.add_argument("--camera", type=int, metavar="N")
    sp.add_argument("--topic", help="the image topic of a bag (default: its only image topic)")
    sp.add_argument("--out-bag", metavar="BAG",
                    help="also write the decoded events to a ROS 2 bag (see docs/ros.md)")
    sp.add_argument("--modality", help=DEFAULT_MODALITY_HELP)
    grammar_opt(sp)
    sp.add_argument("--config", metavar="FILE.toml",
                    help="decoder parameters, each checked against its documented range "
                    "(docs/config-ranges.md, and each modality's docs)")
    sp.add_argument("--json", action="store_true", help="JSON lines, one event per line")
    sp.add_argument("--verbose", action="store_true", help="also print every symbol")
    sp.add_argument("--annotate", metavar="OUT.mkv", help="write an annotated video")
    sp.add_argument("--plot", metavar="OUT.png", help="plot measured vs expected per shift")
    sp.add_argument("--no-progress", action="store_true")
    _add_modality_options(sp, pm, "decode")
    _link_args(sp, parallel=True)
    _answer_actuator_args(sp)
    sp.set_defaults(func=cmd_decode)

    sp = sub.add_parser("bench", help="accuracy and speed benchmark on simulated data")
    sp.add_argument("--modality", help=DEFAULT_MODALITY_HELP)
    grammar_opt(sp)
    sp.add_argument("--quick", action="store_true")
    sp.add_argument("--split", choices=SPLITS, default="dev",
                    help="dev (parameters are chosen on it) or validation (never used to "
                    "choose them): disjoint messages and scenes")
    sp.add_argument("--config", metavar="FILE.toml",
                    help="decoder parameters (e.g. vbc tune --out), for a benchmark that "
                    "takes them")
    sp.add_argument("--out", metavar="RESULT.json")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--jobs", type=int, default=1, metavar="N",
                    help="clips rendered and decoded at once, 1..64 (worker processes, where "
                    "the benchmark supports it)")
    sp.add_argument("--soak", type=float, metavar="MINUTES",
                    help="instead: decode a simulated session replayed live, looping, for "
                    "MINUTES; reports sessions found and memory (RSS) at start and end")
    sp.add_argument("--no-sender", type=float, metavar="MINUTES", dest="no_sender",
                    help="instead: MINUTES of scenes with no sender in view (other lights, "
                    "distractors) for a benchmark that has them; reports sessions opened "
                    "(should be 0) and the decoder's frame rate")
    sp.add_argument("--no-progress", action="store_true")
    sp.add_argument("--link", action="store_true",
                    help="the link layer instead: costs, 1000 seeded exchanges, video exchanges")
    _add_modality_options(sp, pm, "bench")
    sp.set_defaults(func=cmd_bench)

    sp = sub.add_parser("tune", help="search a modality's decoder parameters on the dev split "
                        "(Optuna; pip install 'vbc[tune]')")
    sp.add_argument("--modality", help=DEFAULT_MODALITY_HELP)
    grammar_opt(sp)
    sp.add_argument("--split", default="dev", help="dev (the only split tuning may use)")
    sp.add_argument("--trials", type=int, default=20, metavar="N",
                    help="trials this command adds to the study (default 20)")
    sp.add_argument("--storage", metavar="URL|FILE",
                    help="journal file (default vbc-tune.journal), *.db (SQLite) or an RDB URL "
                    "(postgresql://...): processes sharing it share the study")
    sp.add_argument("--study", metavar="NAME", help="study name (default vbc-MODALITY-SPLIT)")
    sp.add_argument("--jobs", type=int, default=1, metavar="K",
                    help="worker processes on this machine, each running trials")
    sp.add_argument("--clips", type=int, metavar="N",
                    help="dev clips per trial, drawn deterministically (default: the "
                    "modality's; 0: all)")
    sp.add_argument("--penalty", type=float, default=DEFAULT_PENALTY,
                    help="score cost of one wrong message, in clips (default 5)")
    sp.add_argument("--seed", type=int, help="sampler seed (worker i uses seed + i)")
    sp.add_argument("--cache", metavar="DIR", help="rendered clips (default ~/.cache/vbc/clips)")
    sp.add_argument("--out", metavar="BEST.toml", help="write the best configuration (--config)")
    sp.add_argument("--report", action="store_true", help="print the study instead of tuning")
    sp.add_argument("--plot", metavar="OUT.png", help="with --report: plot history, importances")
    sp.add_argument("--json", action="store_true", help="the report as one JSON object")
    sp.add_argument("--no-progress", action="store_true")
    sp.set_defaults(func=cmd_tune)

    sp = sub.add_parser("send", help="send a session through an actuator")
    sp.add_argument("message")
    sp.add_argument("--actuator", required=True)
    grammar_opt(sp)
    sp.add_argument("--port", help="serial port or URL (LED)")
    sp.add_argument("--baudrate", type=int)
    sp.add_argument("--host", help="robot controller address (UR5e)")
    sp.add_argument("--window-pose", metavar="x,y,z,rx,ry,rz")
    sp.add_argument("--dry-run", action="store_true", default=None)
    sp.add_argument("--log", metavar="OUT.csv")
    sp.add_argument("--out", metavar="VIDEO", help="sim actuator: the rendered video")
    _link_args(sp, sender=True)
    _await_answer_args(sp)
    sp.set_defaults(func=cmd_send)

    sp = sub.add_parser("keygen", help="make a key file (0600) for one sender-receiver pair")
    sp.add_argument("keyfile", metavar="KEYFILE")
    sp.add_argument("--sender", default="sender", help="the sender's id (default: sender)")
    sp.add_argument("--force", action="store_true", help="replace an existing file")
    sp.set_defaults(func=cmd_keygen)

    sp = sub.add_parser("link-info", help="the link frame's forgery chance, lockout and "
                        "seconds per session (docs/link.md)")
    grammar_opt(sp)
    sp.add_argument("--keys", type=int, default=16, choices=range(1, 257), metavar="N",
                    help="seeded keys the mean cost is taken over (1..256, default 16)")
    sp.add_argument("--json", action="store_true")
    sp.set_defaults(func=cmd_link_info)

    sp = sub.add_parser("exchange", help="simulate sender and receiver: authenticated "
                        "sessions, ACK/NACK, retransmission")
    sp.add_argument("messages", nargs="+", metavar="MSG", help="one session each, in order")
    grammar_opt(sp)
    sp.add_argument("--key", metavar="KEYFILE",
                    help="the pair's key (default: one drawn from --seed)")
    sp.add_argument("--seed", type=int, default=0)
    sp.add_argument("--runs", type=int, default=1, metavar="N",
                    help="N seeded exchanges, summarised (1..100000)")
    sp.add_argument("--forge", type=_finite, default=0.0, metavar="P",
                    help="per attempt: an attacker shows a session with a guessed tag")
    sp.add_argument("--replay", type=_finite, default=0.0, metavar="P",
                    help="per attempt: an attacker replays a recorded session")
    sp.add_argument("--video", action="store_true",
                    help="through the camera simulator both ways (arm -> camera, LED -> camera)")
    sp.add_argument("--distance", type=_finite, default=3.0, help="--video: metres, 0.5..10")
    sp.add_argument("--link-parallel", action="store_true",
                    help="a sender of two sessions at once: the link header on its LED beside the "
                         "message on its arm (docs/link.md)")
    sp.add_argument("--json", action="store_true")
    _exchange_args(sp)
    sp.set_defaults(func=cmd_exchange)

    sp = sub.add_parser("demo", help="simulate the M13 session at 3 m and decode it")
    grammar_opt(sp)
    sp.add_argument("--distance", type=_finite, default=3.0, help="metres, 0.5..10")
    sp.add_argument("--seed", type=int, default=0, help="0..2^32-1")
    sp.add_argument("--out", metavar="VIDEO", help="keep the simulated video here")
    sp.add_argument("--verbose", action="store_true")
    sp.set_defaults(func=cmd_demo)
    return p


#: OPENCV_* variables the user set before vbc started (kept as they are).
_USER_ENV = frozenset(k for k in os.environ if k.startswith("OPENCV_"))


def _quiet_native_logs(level: int) -> None:
    """Keep stderr to vbc's own lines: OpenCV's and FFmpeg's loggers (a damaged frame logs
    "header damaged" per frame) are silenced unless ``--log-level DEBUG``. Set before OpenCV
    is loaded (plugins load it on first use); an OPENCV_* variable the user set is kept."""
    if level > logging.DEBUG:
        os.environ.setdefault("OPENCV_LOG_LEVEL", "OFF")
        os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET
        cv2 = sys.modules.get("cv2")  # a plugin may have loaded it already
        if cv2 is not None and "OPENCV_LOG_LEVEL" not in _USER_ENV:
            cv_logging = getattr(getattr(cv2, "utils", None), "logging", None)
            if cv_logging is not None:
                cv_logging.setLogLevel(cv_logging.LOG_LEVEL_SILENT)


def main(argv: Sequence[str] | None = None) -> int:
    words = list(sys.argv[1:] if argv is None else argv)
    debug = any(w.upper() in ("DEBUG", "--LOG-LEVEL=DEBUG") for w in words) \
        or os.environ.get("VBC_LOG_LEVEL", "").upper() == "DEBUG"
    _quiet_native_logs(logging.DEBUG if debug else logging.WARNING)  # before plugins load cv2
    parser = build_parser(get_plugin_manager())
    args = parser.parse_args(argv)
    level = getattr(logging, str(args.log_level).upper(), logging.WARNING)
    logging.basicConfig(level=level, format="vbc: %(levelname)s: %(name)s: %(message)s")
    _quiet_native_logs(level)
    warnings.showwarning = _log_warning
    on_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if on_main else None
    try:
        return _run(args)
    finally:
        # in-process callers (tests, embedding) get their own handler back
        if on_main and previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    """The command, with every failure turned into one line and an exit code."""
    try:
        check_outputs(args)
        return int(args.func(args) or 0)
    except CLIError as exc:
        print(f"vbc: error: {exc}", file=sys.stderr)
        return exc.code
    except OutputPathError as exc:
        print(f"vbc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (GrammarError, NotationError, EncodeError, PluginError) as exc:
        print(f"vbc: error: {exc}", file=sys.stderr)
        if isinstance(exc, GrammarError) and len(exc.issues) > 1:
            for issue in exc.issues[1:]:
                print(f"vbc:        {issue}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt as exc:
        word, code = _stopped(exc)
        print(f"vbc: {word}", file=sys.stderr)
        return code
    except BrokenPipeError:
        return 0
    except (OSError, RuntimeError, ValueError) as exc:  # bad files, ports, configs
        if os.environ.get("VBC_DEBUG"):
            raise
        print(f"vbc: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:  # never a traceback for the user; VBC_DEBUG=1 shows it
        if os.environ.get("VBC_DEBUG"):
            raise
        print(f"vbc: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
