"""Message -> LVU symbols, driven by the same state machine the parser uses (``atn``)."""

from __future__ import annotations

from dataclasses import dataclass

from . import atn
from .message import Message
from .model import CHECK, EA, VA, VALUE, Grammar


class EncodeError(ValueError):
    """A message the grammar cannot express (wrong child, value out of range...)."""


@dataclass(frozen=True)
class EncodedSymbol:
    """One symbol of an encoded message: its group, what it stands for, and its LVU count."""

    group: str
    name: str
    lvu: int

    def to_json(self) -> dict:
        return {"group": self.group, "name": self.name, "lvu": self.lvu}


def encode_message(g: Grammar, msg: Message) -> list[EncodedSymbol]:
    """The LVU symbols of one message, check symbol included when the grammar declares one."""
    out: list[EncodedSymbol] = []
    st = atn.start()

    def feed(group: str, name: str, lvu: int | None) -> None:
        nonlocal st
        if lvu is None:
            exp = atn.expect(g, st)
            raise EncodeError(f"{msg.text()}: {name!r} is not a valid {group} here "
                              f"(expected {exp.describe()})")
        nxt = atn.step(g, st, lvu)
        if isinstance(nxt, atn.Reject):
            raise EncodeError(f"{msg.text()}: {name}: {nxt.reason}")
        st = nxt
        out.append(EncodedSymbol(group, name, lvu))

    def named(name: str) -> None:
        exp = atn.expect(g, st)
        lvu = exp.choice.by_name.get(name) if exp.choice is not None else None
        feed(exp.group, name, lvu)

    def value(block) -> None:
        named(block.value_type)
        if block.value is not None:
            try:
                lvus = atn.literal_lvus(g, block.value_type, block.value)
            except ValueError as exc:
                raise EncodeError(f"{msg.text()}: {exc}") from None
            for k in lvus:
                feed(VALUE, block.value_type, k)

    named(msg.category)
    if msg.atomic:
        named(msg.atomic)
    else:
        named(msg.action or "")
        if g.explicit:
            action = g.actions[msg.action or ""]
            feed(EA, str(len(msg.entities)), action.ea.by_name.get(str(len(msg.entities))))
            feed(VA, str(len(msg.aux)), action.va.by_name.get(str(len(msg.aux))))
        for e in msg.entities:
            named(e.entity)
            if e.value is not None:
                value(e.value)
        for a in msg.aux:
            value(a)
    if st.phase is atn.Phase.CHECK:
        assert g.integrity is not None
        feed(CHECK, "check", g.integrity.symbol(st.lvus))
    if not st.complete:
        exp = atn.expect(g, st)
        raise EncodeError(f"{msg.text()}: incomplete message, next would be {exp.describe()}")
    return out


def encode_session(g: Grammar, messages: list[Message]) -> list[EncodedSymbol]:
    """All symbols of a session (the ToggleCommunications signals are the modality's job)."""
    out: list[EncodedSymbol] = []
    for m in messages:
        out.extend(encode_message(g, m))
    return out


def lvus_of(symbols: list[EncodedSymbol]) -> list[int]:
    return [s.lvu for s in symbols]
