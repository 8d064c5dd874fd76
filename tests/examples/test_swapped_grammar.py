"""A grammar for another domain, written only as a data file, runs through every layer."""

from __future__ import annotations

import json
from pathlib import Path

from vbc_lbc.encoder import encode as led_encode
from vbc_lbc.plugin import make_decoder
from vbc_lbc.render import render_clip

from vbc_core.cli import main
from vbc_core.grammar import MessageDecoded, Parser, encode_session, lvus_of, parse_session
from vbc_core.grammar_files import load_grammar

UNDERWATER = Path(__file__).resolve().parents[2] / "examples" / "grammars" / "underwater.toml"
SESSION = ("Move -> Descend -> Self -> Depth -> 12 ; "
           "Inspect -> Mark -> Crack -> Nearest -> MarkerId -> 4")


def test_underwater_grammar_validates_and_encodes(capsys):
    assert main(["grammar", "validate", str(UNDERWATER)]) == 0
    assert main(["encode", SESSION, "--grammar", str(UNDERWATER), "--json"]) == 0
    out = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert out["sentences"] == ["Descend to 12 m", "Mark the nearest crack as marker 4"]
    assert main(["parse", ",".join(map(str, out["lvu"])), "--grammar", str(UNDERWATER)]) == 0


def test_a_simulated_session_decodes_under_the_swapped_grammar():
    """encode (underwater grammar) -> LED schedule -> simulated camera -> LBC decoder -> parser"""
    g = load_grammar(UNDERWATER)
    messages = parse_session(g, SESSION)
    lvus = lvus_of(encode_session(g, messages))
    decoder = make_decoder()
    parser = Parser(g, channel="lbc")
    decoded = []
    for index, t, frame in render_clip(led_encode(lvus), seed=3, noise=4.0):
        for ev in decoder.process(frame, t, index):
            decoded += [e for e in parser.feed(ev) if isinstance(e, MessageDecoded)]
    for ev in decoder.finish():
        decoded += [e for e in parser.feed(ev) if isinstance(e, MessageDecoded)]
    assert [d.message for d in decoded] == messages
