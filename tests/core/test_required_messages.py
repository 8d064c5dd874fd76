"""The messages the language must carry, with their meanings, in both shipped grammars."""

from __future__ import annotations

import pytest

from vbc_core.grammar import (
    MessageDecoded,
    NotationError,
    encode_session,
    lvus_of,
    parse_lvus,
    parse_session,
    render,
)

REQUIRED = [
    ("Atomic -> Halt", "Stop all movement and actions and cancel all previous commands"),
    ("Manipulation -> Handling -> Tool -> Nearest", "Pick up the nearest Tool"),
    ("Movement -> TCPMovement -> Self -> Integer -> 20", "Move the TCP forward 20 cm"),
    ("Movement -> TCPRotation -> Self -> IntegerVector -> [90,0,0]",
     "Rotate the TCP by [90, 0, 0] degrees about the x, y and z axes"),
    ("Movement -> TCPMovement -> Obstacle -> Nearest", "Move the TCP to the nearest Obstacle"),
    ("Manipulation -> Activate -> HeldS", "Activate the tool the sender holds"),
    ("Movement -> Navigate -> Agent -> Register -> 2 -> Integer -> 50",
     "Follow the Agent in register 2 at 50 cm"),
    ("Execute -> SetRegister -> Tool -> Nearest -> Register -> 3",
     "Remember the nearest Tool as register 3"),
    ("Atomic -> Yes", "Yes"),
    ("Atomic -> No", "No"),
    ("Atomic -> Help", "I need help"),
]

M13 = ("Manipulation -> Handling -> Tool -> Nearest ; Movement -> TCPMovement -> Obstacle -> "
       "Nearest ; Manipulation -> Activate -> HeldS")

PAPER = [
    ("M05", "Manipulation -> Handling -> Tool -> None -> None", "Pick up the nearest Tool"),
    ("M08", "Movement -> TCPMovement -> None -> Integer -> 20", "Move the TCP forward 20 cm"),
    ("M09", "Movement -> TCPRotation -> None -> IntegerVector -> [90,0,0]",
     "Rotate the TCP by [90, 0, 0] degrees about the x, y and z axes"),
    ("M12", "Atomic -> Halt", "Stop all movement and actions and cancel all previous commands"),
    ("M13", "Manipulation -> Handling -> Tool -> None -> None ; Movement -> TCPMovement -> "
            "Obstacle -> None ; Manipulation -> Activate -> Self", None),
]


def _round_trip(g, text):
    messages = parse_session(g, text)
    lvus = lvus_of(encode_session(g, messages))
    decoded = [e for e in parse_lvus(g, lvus) if isinstance(e, MessageDecoded)]
    return messages, lvus, decoded


@pytest.mark.parametrize("text,meaning", REQUIRED)
def test_required_message(default_grammar, text, meaning):
    messages, lvus, decoded = _round_trip(default_grammar, text)
    assert [d.text for d in decoded] == [text]
    assert render(default_grammar, messages[0]) == meaning
    assert decoded[0].sentence == meaning
    assert all(k >= 1 for k in lvus)


def test_m13_session(default_grammar):
    messages, lvus, decoded = _round_trip(default_grammar, M13)
    assert len(messages) == 3
    assert [d.text for d in decoded] == [m.text() for m in messages]
    assert [d.sentence for d in decoded] == [
        "Pick up the nearest Tool", "Move the TCP to the nearest Obstacle",
        "Activate the tool the sender holds"]


def test_unicode_arrow_is_accepted(default_grammar):
    a = parse_session(default_grammar, "Manipulation → Handling → Tool → Nearest")
    b = parse_session(default_grammar, "Manipulation -> Handling -> Tool -> Nearest")
    assert a == b


def test_literals_inline(default_grammar):
    g = default_grammar
    for text in ['Perception -> Analyze -> Location -> Nearest -> String -> "hello"',
                 "Movement -> TCPMovement -> Self -> Integer -> -7",
                 "Manipulation -> Activate -> HeldS -> Boolean -> true",
                 "Movement -> TCPMovement -> Self -> IntegerVectorD -> [1,2,3]"]:
        _, _, decoded = _round_trip(g, text)
        assert [d.text for d in decoded] == [text]


def test_halt_costs_least(default_grammar):
    g = default_grammar
    halt = sum(_round_trip(g, "Atomic -> Halt")[1])
    for text, _ in REQUIRED[1:]:
        assert sum(_round_trip(g, text)[1]) > halt


@pytest.mark.parametrize("name,text,meaning", PAPER, ids=[p[0] for p in PAPER])
def test_paper_messages_in_phase1(phase1_grammar, name, text, meaning):
    messages, lvus, decoded = _round_trip(phase1_grammar, text)
    assert [d.text for d in decoded] == [m.text() for m in messages]
    if meaning:
        assert decoded[0].sentence == meaning


@pytest.mark.parametrize("text,needle", [
    ("Movement -> Fly", "is not a ActionType here"),
    ("Atomic -> Halt -> Tool", "the message is complete"),
    ("Movement -> TCPMovement -> Self -> Integer", "needs a literal value"),
    ("Movement -> TCPMovement -> Self -> Integer -> 99999999", "at most 16 bits"),
    ("Movement -> TCPMovement -> Self -> Integer -> 5 ;", "ends with"),
    ("Manipulation -> Handling -> Tool -> Nearest -> Tool -> Nearest -> Tool -> Nearest",
     "the message is complete"),
    ('Perception -> Analyze -> Location -> Nearest -> String -> "Ω"', "not in the alphabet"),
    ("", "empty"),
])
def test_bad_text_is_explained(default_grammar, text, needle):
    with pytest.raises(NotationError, match=needle):
        parse_session(default_grammar, text)
