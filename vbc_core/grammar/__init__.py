"""The language: ATN grammars, the LVU codec and the incremental parser. Pure "sans-I/O" code:
data in, events out; files, cameras and serial ports live at the edges (``vbc_core.grammar_files``,
the CLI, plugins)."""

from .atn import Expect, Phase, State
from .encoding import EncodedSymbol, EncodeError, encode_message, encode_session, lvus_of
from .loader import GrammarError, GrammarIssue, parse_grammar, parse_grammar_text
from .message import EntityBlock, Message, ValueBlock, session_text
from .model import Grammar
from .notation import NotationError, parse_message, parse_session
from .parser import (
    Correction,
    MessageDecoded,
    ParseError,
    ParseEvent,
    Parser,
    SessionEnded,
    SessionStarted,
    SymbolRead,
    parse_lvus,
)
from .sentence import render, render_session

__all__ = [
    "Correction", "EncodeError", "EncodedSymbol", "EntityBlock", "Expect", "Grammar",
    "GrammarError", "GrammarIssue", "Message", "MessageDecoded", "NotationError", "ParseError",
    "ParseEvent", "Parser", "Phase", "SessionEnded", "SessionStarted", "State", "SymbolRead",
    "ValueBlock", "encode_message", "encode_session", "lvus_of",
    "parse_grammar", "parse_grammar_text", "parse_lvus", "parse_message", "parse_session", "render",
    "render_session", "session_text",
]
