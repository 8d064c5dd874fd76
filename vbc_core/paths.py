"""Output paths that would overwrite an input are refused before anything is written.

``vbc decode v.mkv --annotate v.mkv`` once replaced the video being read by the overlay of
its first frames. Every command that writes files names its inputs and outputs here
(:data:`FILES`); :func:`check_outputs` runs before the command does. An output is refused if
it is, or resolves to (symbolic links, hard links, ``..``), an existing input -- including
the ground truth ``.json`` that ``vbc simulate`` writes beside its video and ``decode --plot``
reads -- or another output of the same command.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


class OutputPathError(ValueError):
    """An output path would overwrite an input (or another output)."""


def _sidecar(path: str) -> str:
    """The ground truth beside a simulated video (``vbc_sim``: ``<stem>.json``)."""
    return str(Path(path).with_suffix(".json"))


#: command -> (inputs, outputs); each a list of (option, argument name, with its sidecar).
FILES: dict[str, tuple[list[tuple[str, str, bool]], list[tuple[str, str, bool]]]] = {
    "grammar": ([("grammar file", "file", False)], [("--dot", "dot", False)]),
    "encode": ([("--grammar", "grammar", False)],
               [("--waypoints", "waypoints", False), ("--led-schedule", "led_schedule", False)]),
    "simulate": ([("--grammar", "grammar", False), ("--background", "background", False)],
                 [("--out", "out", True)]),
    "decode": ([("the video", "input", True), ("--config", "config", False),
                ("--grammar", "grammar", False)],
               [("--annotate", "annotate", False), ("--plot", "plot", False)]),
    "bench": ([("--grammar", "grammar", False)], [("--out", "out", False)]),
    "send": ([("--grammar", "grammar", False)],
             [("--log", "log", False), ("--out", "out", True)]),
    "demo": ([("--grammar", "grammar", False)], [("--out", "out", True)]),
    "tune": ([("--grammar", "grammar", False), ("--storage", "storage", False)],
             [("--out", "out", False), ("--plot", "plot", False)]),
}


def _file_of(target: str) -> str:
    """The file a frame-source target reads: ``file://P``, ``file:P``, ``replay://P?...``."""
    scheme, sep, rest = target.partition(":")
    if sep and scheme in ("file", "replay"):
        rest = rest.removeprefix("//")
        return rest.partition("?")[0] if scheme == "replay" else rest
    return target


#: The link layer's options, on every command that has them: the key is read, the state file
#: is read and rewritten (so it is an output: it must not be the video, the key, ...).
LINK_INPUTS = [("--key", "key", False)]
LINK_OUTPUTS = [("--link-state", "link_state", False)]


def _same(a: str, b: str) -> bool:
    """Whether paths ``a`` and ``b`` name one file (or would, once written)."""
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def _named(args: argparse.Namespace, spec: list[tuple[str, str, bool]]
           ) -> list[tuple[str, str]]:
    """(what, path) for each path argument given, with the sidecars it implies."""
    out = []
    for what, name, sidecar in spec:
        value = getattr(args, name, None)
        if isinstance(value, str) and value:
            value = _file_of(value) if name == "input" else value
            out.append((what, value))
            if sidecar and Path(value).suffix.lower() != ".json":
                out.append((f"{what}'s ground truth", _sidecar(value)))
    return out


def check_outputs(args: argparse.Namespace) -> None:
    """Raise :class:`OutputPathError` if an output of ``args.cmd`` would overwrite one of its
    existing inputs or another of its outputs."""
    inputs_spec, outputs_spec = FILES.get(getattr(args, "cmd", ""), ([], []))
    inputs = [(w, p) for w, p in _named(args, inputs_spec + LINK_INPUTS) if os.path.exists(p)]
    outputs = _named(args, outputs_spec + LINK_OUTPUTS)
    for i, (what, path) in enumerate(outputs):
        for in_what, in_path in inputs:
            if _same(path, in_path):
                raise OutputPathError(f"refusing to write {what} {path}: it is {in_what} "
                                      f"{in_path}, which would be destroyed")
        for other_what, other in outputs[:i]:
            if _same(path, other):
                raise OutputPathError(f"refusing to write {what} {path}: it is also "
                                      f"{other_what} {other}")
