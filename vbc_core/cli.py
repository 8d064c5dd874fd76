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
import sys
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
from .lvu import Gap, SignalLost, Symbol, Toggle
from .params import ParamError
from .paths import OutputPathError, check_outputs
from .plugins import PluginError, get_plugin_manager
from .report import EventWriter, FramesLost
from .sources import open_frames
from .tune import DEFAULT_PENALTY

log = logging.getLogger("vbc")

EXIT_USAGE = 2
EXIT_FAILED = 1
#: No sender was seen: the video or camera showed no session at all.
EXIT_NO_SENDER = 3
EXIT_INTERRUPTED = 130
#: The most worker processes ``vbc bench --jobs`` starts (each holds a clip's frames).
MAX_JOBS = 64
#: ``vbc exchange``: the most seeded runs, attempts per session, and seconds of turnaround
#: (each run is simulated in full; bounds keep a typo from running for hours).
MAX_RUNS = 100_000
MAX_ATTEMPTS = 100
MAX_TURNAROUND = 600.0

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


def _load_config(path: str | None, defaults: dict[str, Any]) -> dict[str, Any]:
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
                       f"{type(section).__name__}")
    if defaults:
        unknown = sorted(set(section) - set(defaults))
        if unknown:
            raise CLIError(f"config {path}: unknown decoder parameter(s) {', '.join(unknown)} "
                           f"(known: {', '.join(sorted(defaults))})")
    return dict(section)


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
    if args.waypoints or args.led_schedule or args.modality:
        modality = args.modality or ("lbc" if args.led_schedule else "mbc")
        spec = get_plugin_manager().modality(modality)
        if spec.encoder is None:
            raise CLIError(f"the {modality} modality has no encoder")
        encoded = spec.encoder(lvus)
        target = args.waypoints or args.led_schedule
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
    for key in ("modalities", "actuators", "simulators", "frame_sources", "grammars",
                "tunables"):
        print(f"{key.replace('_', ' ')}:")
        for name, text in report[key].items():
            print(f"  {name:<10} {text}")
    if report["failures"]:
        print("failed to load:")
        for f in report["failures"]:
            print(f"  {f['name']} ({f['stage']}): {f['error']}")
    return 0


def _simulate(g: Grammar, text: str, out: str, modality: str, options: dict[str, Any],
              lbc_text: str | None = None,
              frame: Callable[[list[int]], list[int]] | None = None,
              progress: bool = False) -> Any:
    """``frame``: turns the session's symbols into what is sent (the link header first);
    ``progress``: a bar while the simulator renders, if it takes ``progress``."""
    pm = get_plugin_manager()
    messages, lvus = _session(g, text)
    if frame is not None:
        lvus = frame(lvus)
    if lbc_text:  # hybrid with two independent sessions: another one on the LED
        lbc_messages, lbc_lvus = _session(g, lbc_text)
        options = {**options, "lbc_lvus": lbc_lvus}
    spec = pm.modality(modality)
    if spec.encoder is None:
        raise CLIError(f"the {modality} modality has no encoder")
    encoded = spec.encoder(lvus)
    sim = pm.simulator_for(modality)
    meta = {"text": session_text(messages), "lvu": lvus, "grammar": g.name,
            "modality": modality, "sentences": [render(g, m) for m in messages]}
    if lbc_text:
        meta["lbc_text"] = session_text(lbc_messages)
        meta["lbc_lvu"] = options["lbc_lvus"]
    if progress and _accepts(sim.render, "progress", named=True):
        options = {**options, "progress": True}
    return sim.render(encoded, out, meta=meta, **options)


def _sim_options(args: argparse.Namespace) -> dict[str, Any]:
    opts = {"distance": args.distance, "lighting": args.lighting, "fps": args.fps,
            "background": args.background, "distractors": args.distractors, "seed": args.seed}
    return {k: v for k, v in opts.items() if v is not None}


def cmd_simulate(args: argparse.Namespace) -> int:
    g = _grammar(args)
    if args.lbc_message and args.modality != "hybrid":
        raise CLIError("--lbc-message needs --modality hybrid", EXIT_USAGE)
    if args.key and args.lbc_message:
        raise CLIError("--key authenticates one session: not with --lbc-message", EXIT_USAGE)
    frame = None
    if args.key:
        def frame(lvus: list[int]) -> list[int]:
            framed = _link_frame(args, g, lvus)
            assert framed is not None
            return framed[0]
    truth = _simulate(g, args.message, args.out, args.modality, _sim_options(args),
                      lbc_text=args.lbc_message, frame=frame, progress=not args.no_progress)
    summary = truth.to_json() if hasattr(truth, "to_json") else {}
    if isinstance(summary, str):
        summary = json.loads(summary)
    frames = summary.get("frame_count", getattr(truth, "frame_count", "?"))
    truth_file = str(Path(args.out).with_suffix(".json"))
    if args.json:
        print(json.dumps({"video": args.out, "ground_truth": truth_file, "frames": frames,
                          **{k: summary[k] for k in ("fps", "distance", "lighting", "seed",
                                                     "width", "height", "lvus", "codec")
                             if k in summary},
                          "text": (summary.get("meta") or {}).get("text")}))
        return 0
    print(f"wrote {args.out} ({frames} frames) and its ground truth {truth_file}")
    return 0


def decode_stream(g: Grammar, modality: str, source_url: str | int, *, config: dict[str, Any],
                  writer: Any, annotate: str | None = None,
                  progress: bool = True, stats: dict[str, Any] | None = None,
                  keep_events: bool = True,
                  make_parser: Callable[[str], Any] | None = None) -> tuple[list[Any], Any]:
    """Run a modality's decoder over a frame source and the parser over its events.

    ``make_parser(channel)`` replaces the grammar parser with anything that has its
    ``feed``/``close`` (a link receiver: ``--key``).

    Returns (parse events, decoder); ``keep_events=False`` returns no events (a live stream
    decoded for days must not keep them all: ``writer``, anything with ``write(event)``,
    has them as they come). ``stats`` (if given) gets ``frames`` (read), ``frames_lost``,
    and how many ``sessions``, ``messages`` and ``errors`` were emitted. Frames the source
    skipped (its index jumps: damage in a file) are reported as a
    :class:`~vbc_core.report.FramesLost` event when read, and given to every parser as a
    :class:`~vbc_core.lvu.Gap` in frame order (a session open across them cannot be trusted
    after them); decoding goes on after them. On every exit path -- the end of the stream, a
    source or decoder error, Ctrl-C -- the decoder is finished and every open
    session closed and written *before* the error is raised, so nothing decoded is lost.
    """
    pm = get_plugin_manager()
    spec = pm.modality(modality)
    if spec.decoder is None:
        raise CLIError(f"the {modality} modality has no decoder")
    parsers: dict[str, Parser] = {}  # one per channel: hybrid decoders speak on two

    def parser_for(channel: str) -> Parser:
        if channel not in parsers:
            parsers[channel] = (make_parser(channel) if make_parser is not None
                                else Parser(g, channel=channel))
        return parsers[channel]

    events: list[Any] = []
    observe = pm.has_observers()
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
            if observe:
                _observe(pm, ev, modality)

    # Holes in the stream (frames the source skipped), given to each channel's parser in
    # frame order: a decoder may report a session or a symbol frames after reading it, so a
    # hole goes in before the first event that ends after it began, not when it was read.
    holes: list[Gap] = []
    holes_given: dict[str, int] = {}

    def give_holes(channel: str, until: int | None) -> None:
        p = parser_for(channel)
        i = holes_given.get(channel, 0)
        while i < len(holes) and (until is None or holes[i].frame_start <= until):
            emit(p.feed(dataclasses.replace(holes[i], channel=p.channel)))
            i += 1
        holes_given[channel] = i

    def feed(lvu_events: Iterable[Any]) -> None:
        for lvu_event in lvu_events:
            if isinstance(lvu_event, (Toggle, SignalLost)) and lvu_event.frame is None:
                # end-of-stream events: where the stream ended
                lvu_event = dataclasses.replace(lvu_event, frame=last_frame)
            channel = lvu_event.channel or modality
            give_holes(channel, lvu_event.frame_end if isinstance(lvu_event, (Symbol, Gap))
                       else lvu_event.frame)
            emit(parser_for(channel).feed(lvu_event))

    failure: BaseException | None = None
    last_t, last_frame = 0.0, None
    annotator = None
    with open_frames(source_url, pm) as src:
        decoder = spec.decoder(fps=src.fps, width=src.width, height=src.height, **config)
        bar = _progress(src.frame_count, progress)
        try:
            for index, t, frame in src:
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
                        annotator = _video_writer(annotate, src.fps, (src.width, src.height))
                    annotator.write(decoder.annotate(frame) if hasattr(decoder, "annotate")
                                    else frame)
                bar.update(1)
        except BrokenPipeError:  # the reader of stdout went away: nothing more can be said
            raise
        except BaseException as exc:  # noqa: BLE001 - Ctrl-C too: flushed below, then raised
            failure = exc
        finally:
            bar.close()
            if annotator is not None:
                annotator.close()
        try:
            feed(decoder.finish())
        except Exception as exc:  # the decoder's flush failed: still close the sessions
            log.warning("the %s decoder could not finish: %s", modality, _one_line(exc))
            failure = failure or exc
    for channel, p in list(parsers.items()):
        give_holes(channel, None)
        emit(p.close(last_t, last_frame))
    if failure is not None:
        where = f"decoded up to frame {last_frame}"
        if isinstance(failure, KeyboardInterrupt):
            raise CLIError(f"interrupted ({where})", EXIT_INTERRUPTED) from None
        if not isinstance(failure, Exception):  # SystemExit and the like: closed, go on
            raise failure
        if isinstance(getattr(failure, "err", None), str):  # cv2.error: say on what
            where = f"{src.width}x{src.height} frames; {where}"
        raise CLIError(f"{_one_line(failure)} ({where})") from None
    return events, decoder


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


def _video_writer(path: str, fps: float, size: tuple[int, int]) -> Any:
    from vbc_video.writer import VideoWriter  # the built-in video writer (OpenCV)

    return VideoWriter(path, fps, size)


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
    config = _load_config(args.config, spec.decoder_defaults)
    if args.camera is not None and args.input:
        raise CLIError(f"give a video file or --camera N, not both (got {args.input} and "
                       f"--camera {args.camera})", EXIT_USAGE)
    _check_config(args.config, spec.decoder, config)
    if args.camera is not None:
        if args.camera < 0:
            raise CLIError(f"--camera takes a device number >= 0, got {args.camera}",
                           EXIT_USAGE)
        source: str | int = f"camera:{args.camera}"
    elif args.input:
        source = args.input
    else:
        raise CLIError("give a video file or --camera N", EXIT_USAGE)
    writer = EventWriter(sys.stdout, as_json=args.json, verbose=args.verbose)
    make_parser = None
    receivers: list[Any] = []
    if args.key:
        def make_parser(channel: str) -> Any:
            receivers.append(_link_receiver(args, g, channel=channel))
            return receivers[-1]
    stats: dict[str, Any] = {}
    try:
        _, decoder = decode_stream(g, args.modality, source, config=config, writer=writer,
                                   annotate=args.annotate, progress=not args.no_progress,
                                   stats=stats, keep_events=False, make_parser=make_parser)
    finally:
        for r in receivers:  # what was verified stays recorded, even if the source failed
            _link_save_receiver(args, r)
    if args.plot:
        from .plotting import plot_trace

        trace = decoder.trace() if hasattr(decoder, "trace") else []
        if isinstance(source, str):
            trace = _with_truth(trace, Path(source).with_suffix(".json"))
        plot_trace(trace, args.plot, title=f"{args.modality}: {Path(str(source)).name}")
        print(f"wrote {args.plot}", file=sys.stderr)
    if not stats["sessions"]:
        print(f"vbc: no sender seen: no session opened in {stats['frames']} frame(s) of "
              f"{source}", file=sys.stderr)
        return EXIT_NO_SENDER
    return EXIT_FAILED if stats["errors"] else 0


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
    spec = get_plugin_manager().modality(args.modality)
    if spec.bench is None:
        raise CLIError(f"the {args.modality} modality has no benchmark")
    if not 1 <= args.jobs <= MAX_JOBS:
        raise CLIError(f"--jobs must be 1..{MAX_JOBS}, got {args.jobs}", EXIT_USAGE)
    # Only passed when asked for and accepted: a third-party benchmark need not know it.
    extra: dict[str, Any] = (
        {"jobs": args.jobs} if args.jobs > 1 and _accepts(spec.bench, "jobs") else {})
    if args.jobs > 1 and not extra:
        log.warning("the %s benchmark has no --jobs: it runs serially", args.modality)
    if args.config:
        # Named, not swallowed by **options: a benchmark that ignored it would report the
        # defaults under the config's name.
        if not _accepts(spec.bench, "config", named=True):
            raise CLIError(f"the {args.modality} benchmark takes no --config", EXIT_USAGE)
        extra["config"] = _load_config(args.config, spec.decoder_defaults)
    if _accepts(spec.bench, "split", named=True):  # named: **options would ignore it
        extra["split"] = args.split
    elif args.split != "dev":
        raise CLIError(f"the {args.modality} benchmark has no {args.split} split", EXIT_USAGE)
    result = spec.bench(quick=args.quick, out=args.out, grammar=g,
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
            if value and not isinstance(value[0], (dict, list)):
                lines.append(f"{indent}{key}: {', '.join(map(str, value))}")
            else:
                lines.append(f"{indent}{key}: {len(value)} rows (see --json / --out)")
        else:
            if isinstance(value, float):
                value = f"{value:.4g}"
            lines.append(f"{indent}{key}: {value}")
    return "\n".join(line for line in lines if line)


def cmd_tune(args: argparse.Namespace) -> int:
    """Search a modality's declared parameters on the dev split (``vbc_core.tune``)."""
    from . import tune

    tune.check_split(args.split)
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
            modality = get_plugin_manager().modality(rep.get("modality", args.modality))
            Path(args.out).write_text(tune.best_toml(study, modality.decoder_defaults),
                                      encoding="utf-8")
            print(f"wrote {args.out}", file=sys.stderr)
        print(json.dumps(rep) if args.json else tune.format_report(rep))
        return 0
    if args.trials < 1 or not 1 <= args.jobs <= MAX_JOBS:
        raise CLIError(f"--trials must be >= 1 and --jobs 1..{MAX_JOBS}", EXIT_USAGE)
    pm = get_plugin_manager()
    modality = pm.modality(args.modality)
    spec = pm.tunable(args.modality)
    defaults = tune.defaults_in_space(spec, modality.decoder_defaults)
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
    if spec.prepare is not None:
        spec.prepare(split=job.split, clips=job.clips, grammar=_grammar(args),
                     cache=job.cache, jobs=args.jobs)
    study = tune.run(job, jobs=args.jobs, spec=spec, progress=not args.no_progress)
    rep = tune.report(study)
    if args.out:
        Path(args.out).write_text(tune.best_toml(study, modality.decoder_defaults),
                                  encoding="utf-8")
    if args.json:
        print(json.dumps(rep))
    else:
        print(tune.format_report(rep))
        if args.out:
            print(f"best configuration: {args.out} (vbc decode/bench --config {args.out})")
    return 0


def cmd_send(args: argparse.Namespace) -> int:
    g = _grammar(args)
    pm = get_plugin_manager()
    messages, lvus = _session(g, args.message)
    link = _link_frame(args, g, lvus)
    if link is not None:
        lvus = link[0]
    actuator_spec = pm.actuator(args.actuator)
    options = {k: v for k, v in vars(args).items()
               if k in ("port", "host", "window_pose", "dry_run", "log", "out", "baudrate")
               and v is not None}
    actuator = actuator_spec.factory(**options)
    spec = pm.modality(actuator_spec.modality)
    encoded = spec.encoder(lvus) if spec.encoder else lvus
    auth = f", authenticated as counter {link[1]['counter']}" if link is not None else ""
    print(f"sending: {session_text(messages)} ({len(lvus)} symbols{auth}) via {args.actuator}",
          file=sys.stderr)
    result = actuator.send(encoded, meta={"text": session_text(messages), "lvu": lvus})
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
        from vbc_video.writer import DEFAULT_SUFFIX  # readable up to a cut (writer.py)

        out = args.out or os.path.join(tmp, f"m13_3m{DEFAULT_SUFFIX}")
        _simulate(g, M13, out, "mbc", {"distance": args.distance, "seed": args.seed})
        print(f"simulated : {out} at {args.distance:g} m (C270-like camera, 640x480, 30 FPS)")
        writer = EventWriter(sys.stdout, as_json=False) if args.verbose else None
        events, decoder = decode_stream(g, "mbc", out, config={}, writer=writer,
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


# -- link layer: keys, authenticated sessions, exchanges (docs/link.md) -----------------------
def _link_args(sp: argparse.ArgumentParser, sender: bool = False) -> None:
    sp.add_argument("--key", metavar="KEYFILE",
                    help="authenticate sessions with this pair's key (vbc keygen)")
    sp.add_argument("--link-state", metavar="FILE",
                    help="counters kept across runs (written atomically)")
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
            + [EncodedSymbol("LinkTag", "tag digit", k)
               for k in framed[spec.counter_digits:spec.header_len]])


def _link_receiver(args: argparse.Namespace, g: Grammar, channel: str = "") -> Any:
    key = _link_key(args)
    if key is None:
        return None
    from .link import LinkReceiver
    from .link_files import LinkState

    return LinkReceiver(g, key, LinkState(args.link_state).receiver(key.sender),
                        channel=channel)


def _link_save_receiver(args: argparse.Namespace, receiver: Any) -> None:
    from .link_files import LinkState

    if args.link_state:
        state = LinkState(args.link_state)
        state.set_receiver(_link_key(args).sender, receiver.state)
        state.save()


def _link_save(args: argparse.Namespace, events: list[Any]) -> None:
    from .link import StateChanged
    from .link_files import LinkState

    changes = [e for e in events if isinstance(e, StateChanged)]
    if args.link_state and changes:
        state = LinkState(args.link_state)
        for e in changes:
            state.set_receiver(e.sender, e.state)
        state.save()


def _link_report(events: list[Any]) -> dict[str, Any]:
    from .link import Accepted, Answer

    acc = [e.counter for e in events if isinstance(e, Accepted)]
    answers = [{"kind": e.kind, "counter": e.counter, "lvu": list(e.lvus)}
               for e in events if isinstance(e, Answer)]
    return {"authenticated": acc[0] if acc else None, "answers": answers}


def cmd_keygen(args: argparse.Namespace) -> int:
    from .link_files import keygen

    key = keygen(args.keyfile, args.sender, force=args.force)
    print(f"wrote {args.keyfile} (mode 0600) for sender {key.sender!r}: give the same file "
          "to the receiver", file=sys.stderr)
    return 0


def cmd_exchange(args: argparse.Namespace) -> int:
    import random

    from .link import ChannelModel, LinkKey
    from .link_bench import default_timing, run_model, run_video

    g = _grammar(args)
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
    if args.video:
        if args.runs > 1:
            raise CLIError("--video runs one exchange (several: vbc bench --link)", EXIT_USAGE)
        result = run_video(g, key, args.messages, seed=args.seed, session_loss=args.loss,
                           max_attempts=args.max_attempts, timing=timing,
                           distance=args.distance, forge=args.forge, replay=args.replay)
    else:
        model = ChannelModel(args.loss, args.symbol_loss, args.off_by_one)
        answers = ChannelModel(args.loss, args.symbol_loss, args.answer_off_by_one)
        if args.runs == 1:
            from .link import ModelChannel, exchange
            from .link_bench import session_lvus

            rng = random.Random(args.seed)
            result = exchange(g, key, session_lvus(g, args.messages),
                              ModelChannel(model, rng, answers),
                              timing, rng=rng, max_attempts=args.max_attempts,
                              forge=args.forge, replay=args.replay).to_json()
        else:
            result = run_model(g, key, args.messages, runs=args.runs, seed=args.seed,
                               model=model, max_attempts=args.max_attempts, timing=timing,
                               forge=args.forge, replay=args.replay, answers=answers)
    if args.json:
        print(json.dumps(result))
    else:
        print(_bench_summary(result))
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
    from .link_bench import LBC_SYMBOL_ERRORS, MBC_SYMBOL_ERRORS

    sp.add_argument("--loss", type=_finite, default=0.3, metavar="P",
                    help="probability a whole session (either way) is missed")
    sp.add_argument("--symbol-loss", type=_finite, default=0.0, metavar="P",
                    help="per symbol: missed without a trace")
    sp.add_argument("--off-by-one", type=_finite, default=MBC_SYMBOL_ERRORS, metavar="P",
                    help="per sent symbol: read one LVU off (default: the MBC bench's 54 of "
                         "3000 shifts wrong)")
    sp.add_argument("--answer-off-by-one", type=_finite, default=LBC_SYMBOL_ERRORS, metavar="P",
                    help="per answer symbol (the LED): default the LBC bench's 0.08 %%")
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


def build_parser() -> argparse.ArgumentParser:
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
    sp.add_argument("--modality", help="also encode for this modality (mbc, lbc, ...)")
    sp.add_argument("--waypoints", metavar="OUT.csv", help="MBC: write the TCP path (t,x,y)")
    sp.add_argument("--led-schedule", metavar="OUT.csv", help="LBC: write the LED schedule (t,on)")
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
    sp.add_argument("--out", required=True, metavar="VIDEO")
    sp.add_argument("--modality", default="mbc")
    grammar_opt(sp)
    sp.add_argument("--distance", type=_finite,
                    help="metres, 0.5..10 (default 3; decoding is benchmarked at 1..5)")
    sp.add_argument("--lighting", choices=["nominal", "dim"])
    sp.add_argument("--fps", type=_finite, help="frames per second, 1..240 (default 30)")
    sp.add_argument("--background", metavar="FILE|texture")
    sp.add_argument("--distractors", type=int, help="people walking by, 0..50 (default 0)")
    sp.add_argument("--seed", type=int, help="0..2^32-1 (default 0)")
    sp.add_argument("--lbc-message", metavar="MESSAGE",
                    help="hybrid: send this other session on the LED (default: the same one)")
    sp.add_argument("--json", action="store_true", help="a JSON summary of what was written")
    sp.add_argument("--no-progress", action="store_true")
    _link_args(sp, sender=True)
    sp.set_defaults(func=cmd_simulate)

    sp = sub.add_parser("decode", help="decode messages from a video file or a camera")
    sp.add_argument("input", nargs="?", metavar="VIDEO")
    sp.add_argument("--camera", type=int, metavar="N")
    sp.add_argument("--modality", default="mbc")
    grammar_opt(sp)
    sp.add_argument("--config", metavar="FILE.toml",
                    help="decoder parameters, each checked against its documented range "
                    "(docs/decoder.md, docs/protocol-lbc.md, docs/hybrid.md)")
    sp.add_argument("--json", action="store_true", help="JSON lines, one event per line")
    sp.add_argument("--verbose", action="store_true", help="also print every symbol")
    sp.add_argument("--annotate", metavar="OUT.mkv", help="write an annotated video")
    sp.add_argument("--plot", metavar="OUT.png", help="plot measured vs expected per shift")
    sp.add_argument("--no-progress", action="store_true")
    _link_args(sp)
    sp.set_defaults(func=cmd_decode)

    sp = sub.add_parser("bench", help="accuracy and speed benchmark on simulated data")
    sp.add_argument("--modality", default="mbc")
    grammar_opt(sp)
    sp.add_argument("--quick", action="store_true")
    sp.add_argument("--split", choices=SPLITS, default="dev",
                    help="dev (parameters are chosen on it) or validation (never used to "
                    "choose them): disjoint messages and scenes")
    sp.add_argument("--config", metavar="FILE.toml",
                    help="decoder parameters (e.g. vbc tune --out); mbc")
    sp.add_argument("--out", metavar="RESULT.json")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--jobs", type=int, default=1, metavar="N",
                    help="clips rendered and decoded at once, 1..64 (worker processes; mbc, "
                    "hybrid)")
    sp.add_argument("--soak", type=float, metavar="MINUTES",
                    help="instead: decode a simulated session replayed live, looping, for "
                    "MINUTES; reports sessions found and memory (RSS) at start and end")
    sp.add_argument("--no-progress", action="store_true")
    sp.add_argument("--link", action="store_true",
                    help="the link layer instead: costs, 1000 seeded exchanges, video exchanges")
    sp.set_defaults(func=cmd_bench)

    sp = sub.add_parser("tune", help="search a modality's decoder parameters on the dev split "
                        "(Optuna; pip install 'vbc[tune]')")
    sp.add_argument("--modality", default="mbc")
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
    sp.set_defaults(func=cmd_send)

    sp = sub.add_parser("keygen", help="make a key file (0600) for one sender-receiver pair")
    sp.add_argument("keyfile", metavar="KEYFILE")
    sp.add_argument("--sender", default="sender", help="the sender's id (default: sender)")
    sp.add_argument("--force", action="store_true", help="replace an existing file")
    sp.set_defaults(func=cmd_keygen)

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


def _quiet_native_logs(level: int) -> None:
    """Keep stderr to vbc's own lines: OpenCV's and FFmpeg's loggers (a damaged frame logs
    "header damaged" per frame) are silenced unless ``--log-level DEBUG``. Set before OpenCV
    is loaded (plugins load it on first use); an OPENCV_* variable the user set is kept."""
    if level > logging.DEBUG:
        os.environ.setdefault("OPENCV_LOG_LEVEL", "OFF")
        os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # AV_LOG_QUIET


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    level = getattr(logging, str(args.log_level).upper(), logging.WARNING)
    logging.basicConfig(level=level, format="vbc: %(levelname)s: %(name)s: %(message)s")
    _quiet_native_logs(level)
    warnings.showwarning = _log_warning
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
    except KeyboardInterrupt:
        print("vbc: interrupted", file=sys.stderr)
        return 130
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
