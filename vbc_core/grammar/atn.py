"""The ATN as a pure state machine: every transition of a message lives in this file.

``start()`` gives the state before a message; ``expect(g, st)`` says which group comes next and
which LVU counts are admissible; ``step(g, st, lvu)`` returns the next state or a
:class:`Reject`. States are immutable, so callers can keep several (the parser's correction
search does). The same machine drives encoding: the encoder turns each written token into the
LVU the machine admits for it (see :mod:`vbc_core.grammar.encoding`), so encoding and decoding
cannot disagree about structure.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import Enum
from typing import Any

from .codecs import Done, Invalid, Need
from .message import EntityBlock, Message, ValueBlock
from .model import (
    ACTION,
    ATOMIC,
    CATEGORY,
    CHECK,
    EA,
    ENTITY,
    VA,
    VALUE,
    VALUE_TYPE,
    Choice,
    Grammar,
)


class Phase(Enum):
    CATEGORY = "category"
    ATOMIC = "atomic"
    ACTION = "action"
    EA = "ea"
    VA = "va"
    ENTITY = "entity"
    ENTITY_VALUE_TYPE = "entity value type"
    ENTITY_VALUE = "entity value"
    AUX_VALUE_TYPE = "auxiliary value type"
    AUX_VALUE = "auxiliary value"
    CHECK = "check"
    COMPLETE = "complete"


@dataclass(frozen=True)
class State:
    phase: Phase = Phase.CATEGORY
    category: str | None = None
    atomic: str | None = None
    action: str | None = None
    ea: int | None = None
    va: int | None = None
    entities: tuple[EntityBlock, ...] = ()
    aux: tuple[ValueBlock, ...] = ()
    entity: str | None = None  # entity whose value block is being read
    value_type: str | None = None  # value type whose literal is being read
    literal: tuple[int, ...] = ()
    lvus: tuple[int, ...] = ()  # every LVU of the message so far (not the check)

    @property
    def complete(self) -> bool:
        return self.phase is Phase.COMPLETE

    @property
    def started(self) -> bool:
        return bool(self.lvus)

    def message(self) -> Message:
        if not self.complete:
            raise ValueError("message is not complete")
        return Message(self.category or "", self.atomic, self.action, self.entities, self.aux)


@dataclass(frozen=True)
class Expect:
    """What comes next: the syntactic group, the admissible siblings (name -> LVU) or range."""

    group: str
    choice: Choice | None = None
    low: int = 1
    high: int = 1
    what: str = ""

    def admits(self, lvu: int) -> bool:
        if self.choice is not None:
            return lvu in self.choice.by_lvu
        return self.low <= lvu <= self.high

    def describe(self) -> str:
        if self.choice is not None:
            return f"{self.group} ({self.choice.describe()})"
        detail = f": {self.what}" if self.what else ""
        return f"{self.group} {self.low}..{self.high} LVU{detail}"


@dataclass(frozen=True)
class Reject:
    reason: str
    expected: Expect


def start() -> State:
    return State()


def _aux_slot(g: Grammar, st: State) -> Choice:
    """Admissible value types of the next auxiliary slot."""
    action = g.actions[st.action or ""]
    if g.explicit:
        return action.aux
    first = st.entities[0].entity if st.entities else "*"
    slots = action.aux_by_entity.get(first, action.aux_by_entity.get("*", ()))
    return slots[len(st.aux)]


def _aux_count(g: Grammar, st: State) -> int:
    if g.explicit:
        return st.va or 0
    action = g.actions[st.action or ""]
    first = st.entities[0].entity if st.entities else "*"
    return len(action.aux_by_entity.get(first, action.aux_by_entity.get("*", ())))


def expect(g: Grammar, st: State) -> Expect:
    p = st.phase
    if p is Phase.CATEGORY:
        return Expect(CATEGORY, g.root)
    if p is Phase.ATOMIC:
        return Expect(ATOMIC, g.categories[st.category or ""].children)
    if p is Phase.ACTION:
        return Expect(ACTION, g.categories[st.category or ""].children)
    if p is Phase.EA:
        return Expect(EA, g.actions[st.action or ""].ea)
    if p is Phase.VA:
        return Expect(VA, g.actions[st.action or ""].va)
    if p is Phase.ENTITY:
        return Expect(ENTITY, g.actions[st.action or ""].entities)
    if p is Phase.ENTITY_VALUE_TYPE:
        return Expect(VALUE_TYPE, g.entities[st.entity or ""].values)
    if p is Phase.AUX_VALUE_TYPE:
        return Expect(VALUE_TYPE, _aux_slot(g, st))
    if p in (Phase.ENTITY_VALUE, Phase.AUX_VALUE):
        codec = g.value_types[st.value_type or ""].codec
        assert codec is not None
        need = codec.status(st.literal)
        if isinstance(need, Need):
            return Expect(VALUE, None, need.low, need.high, f"{st.value_type} {need.what}")
        return Expect(VALUE, None, 1, 1, "nothing (literal complete)")  # pragma: no cover
    if p is Phase.CHECK:
        assert g.integrity is not None
        return Expect(CHECK, None, 1, g.integrity.modulus, "the message's check symbol")
    return Expect("end of message", None, 0, 0)


def _after_entities(g: Grammar, st: State) -> State:
    if len(st.entities) < (st.ea or 0):
        return replace(st, phase=Phase.ENTITY, entity=None)
    return _after_aux(g, replace(st, entity=None))


def _after_aux(g: Grammar, st: State) -> State:
    if len(st.aux) < _aux_count(g, st):
        return replace(st, phase=Phase.AUX_VALUE_TYPE, value_type=None, literal=())
    return _end(g, replace(st, value_type=None, literal=()))


def _end(g: Grammar, st: State) -> State:
    return replace(st, phase=Phase.CHECK if g.integrity else Phase.COMPLETE)


def step(g: Grammar, st: State, lvu: int) -> State | Reject:
    """Feed one symbol of ``lvu`` LVU to the message in state ``st``."""
    exp = expect(g, st)
    if st.phase is Phase.COMPLETE:
        return Reject("the message is already complete", exp)
    if not isinstance(lvu, int) or lvu < 1 or not exp.admits(lvu):
        return Reject(f"{lvu} LVU is not a valid {exp.group} here", exp)
    p = st.phase
    lv = st.lvus + (lvu,)
    if p is Phase.CHECK:
        assert g.integrity is not None
        if lvu != g.integrity.symbol(st.lvus):
            return Reject(f"check symbol {lvu} LVU does not match the message "
                          f"(expected {g.integrity.symbol(st.lvus)})", exp)
        return replace(st, phase=Phase.COMPLETE)
    if p is Phase.CATEGORY:
        name = g.root.by_lvu[lvu]
        nxt = Phase.ATOMIC if g.categories[name].atomic else Phase.ACTION
        return replace(st, phase=nxt, category=name, lvus=lv)
    if p is Phase.ATOMIC:
        return _end(g, replace(st, atomic=exp.choice.by_lvu[lvu], lvus=lv))  # type: ignore[union-attr]
    if p is Phase.ACTION:
        name = exp.choice.by_lvu[lvu]  # type: ignore[union-attr]
        action = g.actions[name]
        st = replace(st, action=name, lvus=lv)
        if g.explicit:
            return replace(st, phase=Phase.EA)
        return _after_entities(g, replace(st, ea=action.ea_counts[0]))
    if p is Phase.EA:
        return replace(st, phase=Phase.VA, ea=int(exp.choice.by_lvu[lvu]), lvus=lv)  # type: ignore[union-attr]
    if p is Phase.VA:
        return _after_entities(g, replace(st, va=int(exp.choice.by_lvu[lvu]), lvus=lv))  # type: ignore[union-attr]
    if p is Phase.ENTITY:
        name = exp.choice.by_lvu[lvu]  # type: ignore[union-attr]
        st = replace(st, lvus=lv)
        if g.entities[name].intrinsic:
            return _after_entities(g, replace(st, entities=st.entities + (EntityBlock(name),)))
        return replace(st, phase=Phase.ENTITY_VALUE_TYPE, entity=name)
    if p in (Phase.ENTITY_VALUE_TYPE, Phase.AUX_VALUE_TYPE):
        name = exp.choice.by_lvu[lvu]  # type: ignore[union-attr]
        st = replace(st, lvus=lv)
        if g.value_types[name].intrinsic:
            return _close_value(g, st, ValueBlock(name))
        nxt = Phase.ENTITY_VALUE if p is Phase.ENTITY_VALUE_TYPE else Phase.AUX_VALUE
        return replace(st, phase=nxt, value_type=name, literal=())
    if p in (Phase.ENTITY_VALUE, Phase.AUX_VALUE):
        codec = g.value_types[st.value_type or ""].codec
        assert codec is not None
        literal = st.literal + (lvu,)
        status = codec.status(literal)
        st = replace(st, lvus=lv, literal=literal)
        if isinstance(status, Invalid):
            return Reject(f"{lvu} LVU makes an invalid {st.value_type}: {status.reason}", exp)
        if isinstance(status, Done):
            return _close_value(g, st, ValueBlock(st.value_type or "", status.value))
        return st
    return Reject(f"unexpected phase {p}", exp)  # pragma: no cover


def _close_value(g: Grammar, st: State, block: ValueBlock) -> State:
    if st.phase in (Phase.ENTITY_VALUE_TYPE, Phase.ENTITY_VALUE):
        st = replace(st, entities=st.entities + (EntityBlock(st.entity or "", block),),
                     value_type=None, literal=())
        return _after_entities(g, st)
    return _after_aux(g, replace(st, aux=st.aux + (block,)))


def run(g: Grammar, lvus: list[int]) -> tuple[State, int] | tuple[Reject, int]:
    """Step through ``lvus`` from a fresh state; returns the final state or the first rejection
    together with the number of symbols consumed."""
    st: State = start()
    for i, k in enumerate(lvus):
        nxt = step(g, st, k)
        if isinstance(nxt, Reject):
            return nxt, i
        st = nxt
        if st.complete:
            return st, i + 1
    return st, len(lvus)


def literal_lvus(g: Grammar, value_type: str, value: Any) -> list[int]:
    codec = g.value_types[value_type].codec
    if codec is None:
        raise ValueError(f"{value_type} is intrinsic and takes no value")
    return codec.encode(value)
