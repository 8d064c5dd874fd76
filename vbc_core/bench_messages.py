"""The benchmark's message set: the paper's Table-1 protocol on the default grammar.

One message per action type of the grammar (with representative entity and value parameters)
plus the M13 session. For another grammar, one message per action type is generated from it.
"""

from __future__ import annotations

from .grammar import Grammar, encode_session, lvus_of, parse_session
from .grammar.message import EntityBlock, Message, ValueBlock

#: Table-1 style messages for the default grammar, one per action type, then M13.
DEFAULT_SET: list[tuple[str, str]] = [
    ("M01", "Movement -> TCPMovement -> Self -> Integer -> 20"),
    ("M02", "Movement -> TCPRotation -> Self -> IntegerVector -> [90,0,0]"),
    ("M03", "Movement -> Navigate -> Agent -> Register -> 2 -> Integer -> 50"),
    ("M04", "Manipulation -> Handling -> Tool -> Nearest"),
    ("M05", "Manipulation -> Activate -> HeldS"),
    ("M06", "Manipulation -> Pick -> Container -> IntegerD -> 4 -> Location -> Nearest"),
    ("M07", "Manipulation -> Place -> HeldR -> Location -> Register -> 1"),
    ("M08", "Manipulation -> Open -> Portal -> Nearest"),
    ("M09", "Manipulation -> Close -> Container -> IntegerD -> 2"),
    ("M10", 'Perception -> Analyze -> Location -> Nearest -> String -> "crack"'),
    ("M11", "Perception -> Track -> Agent -> Nearest -> IntegerD -> 10"),
    ("M12", "Execute -> SetRegister -> Tool -> Nearest -> Register -> 3"),
    ("M13", "Manipulation -> Handling -> Tool -> Nearest ; Movement -> TCPMovement -> Obstacle"
            " -> Nearest ; Manipulation -> Activate -> HeldS"),
]


def _simple_message(g: Grammar, action_name: str) -> Message:
    action = g.actions[action_name]
    ea = min(action.ea_counts)
    entities = []
    for _ in range(ea):
        ent = g.entities[next(iter(action.entities.by_name))]
        block = None
        if not ent.intrinsic:
            vt = g.value_types[next(iter(ent.values.by_name))]
            value = None if vt.intrinsic else (vt.codec.sample_values() or [None])[0]
            block = ValueBlock(vt.name, value)
        entities.append(EntityBlock(ent.name, block))
    aux = []
    va = min(action.va_counts) if g.explicit else 0
    for _ in range(va):
        vt = g.value_types[next(iter(action.aux.by_name))]
        aux.append(ValueBlock(vt.name, (vt.codec.sample_values() or [None])[0]))
    if not g.explicit:
        first = entities[0].entity if entities else "*"
        for slot in action.aux_by_entity.get(first, action.aux_by_entity.get("*", ())):
            vt = g.value_types[next(iter(slot.by_name))]
            aux.append(ValueBlock(vt.name, (vt.codec.sample_values() or [None])[0]))
    return Message(action.category, action=action_name, entities=tuple(entities), aux=tuple(aux))


def bench_messages(g: Grammar) -> list[tuple[str, list[int], str]]:
    """(name, LVU list, text) for every benchmark message of grammar ``g``."""
    out = []
    if g.name == "default":
        for name, text in DEFAULT_SET:
            msgs = parse_session(g, text)
            out.append((name, lvus_of(encode_session(g, msgs)), text))
        return out
    for i, action in enumerate(g.actions, 1):
        m = _simple_message(g, action)
        out.append((f"M{i:02d}", lvus_of(encode_session(g, [m])), m.text()))
    return out
