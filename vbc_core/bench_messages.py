"""The benchmark's message sets: the paper's Table-1 protocol on the default grammar, per split.

Two splits, disjoint in messages and (through :func:`split_seed`) in the seeds that lay out
every simulated scene (window position, background, passers-by):

* ``dev`` — the set every decoder parameter has been chosen on (by hand, and by ``vbc tune``):
  one message per action type (with representative entity and value parameters) plus the
  M13 session, the benchmark's figures since session 1.
* ``validation`` — other messages of the same shape (another entity or value per action type,
  another three-message session), never used to choose a parameter: ``vbc tune`` refuses it.

For another grammar, one message per action type is generated from it (dev: its first entity
and value choice; validation: its last, where that gives another message).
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

#: The validation split's messages: each action type with other entities and values than in
#: :data:`DEFAULT_SET`, lengths alike (7-23 symbols), and another three-message session.
VALIDATION_SET: list[tuple[str, str]] = [
    ("V01", "Movement -> TCPMovement -> Self -> Integer -> 35"),
    ("V02", "Movement -> TCPRotation -> Self -> IntegerVector -> [0,45,0]"),
    ("V03", "Movement -> Navigate -> Location -> Register -> 4 -> Integer -> 120"),
    ("V04", "Manipulation -> Handling -> Container -> Register -> 2"),
    ("V05", "Manipulation -> Activate -> Gripper -> Nearest"),
    ("V06", "Manipulation -> Pick -> Tool -> IntegerD -> 3 -> Location -> Register -> 5"),
    ("V07", "Manipulation -> Place -> HeldR -> Location -> Nearest"),
    ("V08", "Manipulation -> Open -> Container -> Register -> 1"),
    ("V09", "Manipulation -> Close -> Portal -> IntegerD -> 6"),
    ("V10", 'Perception -> Analyze -> Obstacle -> Nearest -> String -> "leak"'),
    ("V11", "Perception -> Track -> Sender -> IntegerD -> 7"),
    ("V12", "Execute -> SetRegister -> Location -> Nearest -> Register -> 6"),
    ("V13", "Movement -> Navigate -> Location -> Nearest -> Integer -> 30 ; Manipulation -> "
            "Activate -> HeldS ; Atomic -> Yes"),
]

#: The benchmark splits; ``dev`` is the default everywhere.
SPLITS = ("dev", "validation")
#: Scene seeds of the validation split start here (a benchmark's dev seeds stay below it).
VALIDATION_SEED_BASE = 1_000_000


class SplitError(ValueError):
    """An unknown split, or a grammar with no validation message disjoint from dev."""


def split_seed(split: str, seed: int = 0) -> int:
    """The base seed of ``split``'s scenes for a benchmark whose dev base is ``seed``."""
    check_split(split)
    return seed + (VALIDATION_SEED_BASE if split == "validation" else 0)


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise SplitError(f"unknown split {split!r} (known: {', '.join(SPLITS)})")
    return split


def _simple_message(g: Grammar, action_name: str, pick: int = 0) -> Message:
    """A short message of ``action_name``: its ``pick``-th entity and value (0: first, -1: last)."""
    action = g.actions[action_name]
    ea = min(action.ea_counts)
    entities = []
    for _ in range(ea):
        ent = g.entities[list(action.entities.by_name)[pick]]
        block = None
        if not ent.intrinsic:
            vt = g.value_types[list(ent.values.by_name)[pick]]
            value = None if vt.intrinsic else (vt.codec.sample_values() or [None])[pick]
            block = ValueBlock(vt.name, value)
        entities.append(EntityBlock(ent.name, block))
    aux = []
    va = min(action.va_counts) if g.explicit else 0
    for _ in range(va):
        vt = g.value_types[next(iter(action.aux.by_name))]
        aux.append(ValueBlock(vt.name, (vt.codec.sample_values() or [None])[pick]))
    if not g.explicit:
        first = entities[0].entity if entities else "*"
        for slot in action.aux_by_entity.get(first, action.aux_by_entity.get("*", ())):
            vt = g.value_types[next(iter(slot.by_name))]
            aux.append(ValueBlock(vt.name, (vt.codec.sample_values() or [None])[pick]))
    return Message(action.category, action=action_name, entities=tuple(entities), aux=tuple(aux))


def bench_messages(g: Grammar, split: str = "dev") -> list[tuple[str, list[int], str]]:
    """(name, LVU list, text) for every benchmark message of grammar ``g`` in ``split``."""
    check_split(split)
    out = []
    if g.name == "default":
        for name, text in (DEFAULT_SET if split == "dev" else VALIDATION_SET):
            msgs = parse_session(g, text)
            out.append((name, lvus_of(encode_session(g, msgs)), text))
        return out
    for i, action in enumerate(g.actions, 1):
        m = _simple_message(g, action)
        if split == "validation":
            v = _simple_message(g, action, pick=-1)
            if v == m:  # one choice only: this action type has no validation message
                continue
            m, name = v, f"V{i:02d}"
        else:
            name = f"M{i:02d}"
        out.append((name, lvus_of(encode_session(g, [m])), m.text()))
    if not out:
        raise SplitError(f"grammar {g.name} has no {split} message disjoint from dev")
    return out
