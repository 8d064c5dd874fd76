"""The message text notation: ``Manipulation -> Handling -> Tool -> Nearest ; Atomic -> Halt``.

Arrows are ``->`` or ``→``; literals are written inline (``20``, ``-7``, ``[90,0,0]``,
``"hello"``, ``true``); ``;`` separates the messages of one session. EA and VA are never
written: they are the number of entity and auxiliary blocks written.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from .message import EntityBlock, Message, ValueBlock
from .model import Grammar


class NotationError(ValueError):
    """Text that is not a valid message of the grammar; says where and what was expected."""


@dataclass(frozen=True)
class Token:
    kind: str  # "name" | "literal"
    value: Any
    text: str
    pos: int


_TOKEN = re.compile(
    r"""\s*(?:
        (?P<arrow>->|→)
      | (?P<semi>;)
      | (?P<string>"(?:[^"\\]|\\.)*")
      | (?P<list>\[[^\]]*\])
      | (?P<number>[-+]?[0-9]+)
      | (?P<name>[A-Za-z][A-Za-z0-9_]*)
    )""",
    re.VERBOSE,
)


#: A number written with more digits than this is out of every codec's range (the widest,
#: a 64-bit binary integer, has 20 digits); it is not converted (Python refuses over 4300).
MAX_DIGITS = 40


@dataclass(frozen=True)
class LongNumber:
    """A number literal of more than :data:`MAX_DIGITS` digits: out of range for any codec."""

    digits: int


def _cut(text: str) -> str:
    """A token as an error message shows it: at most 24 characters."""
    return text if len(text) <= 24 else text[:21] + "..."


def _literal(text: str, kind: str, pos: int) -> Any:
    if kind == "number":
        digits = len(text.lstrip("+-"))
        return LongNumber(digits) if digits > MAX_DIGITS else int(text)
    if len(text) > 4096:
        raise NotationError(f"literal at column {pos + 1} is too long ({len(text)} characters)")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise NotationError(f"bad literal {text[:20]!r} at column {pos + 1}: {exc.msg}") from None
    except (ValueError, RecursionError):  # json's own limits (digits, nesting)
        raise NotationError(f"bad literal {text[:20]!r} at column {pos + 1}") from None
    if kind == "list" and not all(isinstance(v, (int, bool, str)) for v in value):
        raise NotationError(f"bad list literal {text!r} at column {pos + 1}")
    return value


def tokenize(text: str) -> list[list[Token]]:
    """Split session text into messages, each a list of tokens (arrows checked and dropped)."""
    messages: list[list[Token]] = [[]]
    pos = 0
    expect_item = True
    stripped = text.strip()
    if not stripped:
        raise NotationError("empty message")
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise NotationError(f"cannot read {text[pos:].strip()[:20]!r} at column {pos + 1}")
        kind = m.lastgroup or ""
        start = m.start(kind)
        raw = m.group(kind)
        pos = m.end()
        if kind == "arrow":
            if expect_item:
                raise NotationError(f"'->' at column {start + 1} follows no symbol")
            expect_item = True
        elif kind == "semi":
            if expect_item or not messages[-1]:
                raise NotationError(f"';' at column {start + 1} ends an incomplete message")
            messages.append([])
            expect_item = True
        else:
            if not expect_item:
                raise NotationError(f"missing '->' before {_cut(raw)!r} at column {start + 1}")
            if kind == "name" and raw in ("true", "false"):
                messages[-1].append(Token("literal", raw == "true", raw, start))
            elif kind == "name":
                messages[-1].append(Token("name", raw, raw, start))
            else:
                messages[-1].append(Token("literal", _literal(raw, kind, start), raw, start))
            expect_item = False
    if expect_item:
        raise NotationError("the text ends with '->' or ';'")
    return messages


class _Reader:
    def __init__(self, g: Grammar, tokens: list[Token]):
        self.g = g
        self.tokens = tokens
        self.i = 0

    def peek(self) -> Token | None:
        return self.tokens[self.i] if self.i < len(self.tokens) else None

    def take_name(self, options: dict[str, int], group: str, context: str) -> str:
        tok = self.peek()
        listed = ", ".join(options) or "nothing"
        if tok is None:
            raise NotationError(f"{context}: missing {group} (one of: {listed})")
        if tok.kind != "name" or tok.value not in options:
            raise NotationError(f"{context}: {_cut(tok.text)!r} at column {tok.pos + 1} is not a "
                                f"{group} here (expected one of: {listed})")
        self.i += 1
        return tok.value

    def value_block(self, options: dict[str, int], context: str) -> ValueBlock:
        vt = self.take_name(options, "ValueType", context)
        vtype = self.g.value_types[vt]
        if vtype.intrinsic:
            return ValueBlock(vt)
        tok = self.peek()
        if tok is None or tok.kind != "literal":
            where = f"{_cut(tok.text)!r} at column {tok.pos + 1}" if tok else "the end"
            raise NotationError(f"{context}: {vt} needs a literal value, found {where}")
        self.i += 1
        assert vtype.codec is not None
        if isinstance(tok.value, LongNumber):
            raise NotationError(f"{context}: the {vt} value at column {tok.pos + 1} has "
                                f"{tok.value.digits} digits, out of range "
                                f"({vtype.codec.describe()})")
        try:
            value = vtype.codec.check_value(tok.value)
        except ValueError as exc:
            raise NotationError(f"{context}: {exc}") from None
        return ValueBlock(vt, value)


def parse_message_tokens(g: Grammar, tokens: list[Token]) -> Message:
    r = _Reader(g, tokens)
    ctx = "message"
    category = r.take_name(g.root.by_name, "CategoryType", ctx)
    cat = g.categories[category]
    if cat.atomic:
        msg = Message(category, atomic=r.take_name(cat.children.by_name, "AtomicNode", category))
    else:
        action_name = r.take_name(cat.children.by_name, "ActionType", category)
        action = g.actions[action_name]
        ctx = f"{category} -> {action_name}"
        entities: list[EntityBlock] = []
        max_e = max(action.ea_counts)
        while len(entities) < max_e:
            tok = r.peek()
            if tok is None or tok.kind != "name" or tok.value not in action.entities.by_name:
                break
            name = r.take_name(action.entities.by_name, "EntityType", ctx)
            ent = g.entities[name]
            block = None if ent.intrinsic else r.value_block(ent.values.by_name, f"{ctx} -> {name}")
            entities.append(EntityBlock(name, block))
        if len(entities) < min(action.ea_counts):
            r.take_name(action.entities.by_name, "EntityType", ctx)  # raises with the options
        if len(entities) not in action.ea_counts:
            tok = r.peek()
            found = f"{_cut(tok.text)!r}" if tok else "the end"
            raise NotationError(
                f"{ctx}: takes {' or '.join(map(str, action.ea_counts))} entity block(s) "
                f"({', '.join(action.entities.by_name)}), found {len(entities)} then {found}")
        aux: list[ValueBlock] = []
        if g.explicit:
            while r.peek() is not None and len(aux) < max(action.va_counts):
                aux.append(r.value_block(action.aux.by_name, f"{ctx} (auxiliary value)"))
            if len(aux) not in action.va_counts:
                raise NotationError(
                    f"{ctx}: takes {' or '.join(map(str, action.va_counts))} auxiliary value "
                    f"block(s) of {', '.join(action.aux.by_name) or 'no type'}, found {len(aux)}")
        else:
            first = entities[0].entity if entities else "*"
            slots = action.aux_by_entity.get(first, action.aux_by_entity.get("*", ()))
            for i, slot in enumerate(slots):
                aux.append(r.value_block(slot.by_name, f"{ctx} (auxiliary value {i + 1})"))
        msg = Message(category, action=action_name, entities=tuple(entities), aux=tuple(aux))
    extra = r.peek()
    if extra is not None:
        raise NotationError(f"{msg.text()}: the message is complete, but "
                            f"{_cut(extra.text)!r} follows at column {extra.pos + 1} "
                            "(use ';' between messages)")
    return msg


def parse_session(g: Grammar, text: str) -> list[Message]:
    """Parse session text (one or more ``;``-separated messages)."""
    return [parse_message_tokens(g, toks) for toks in tokenize(text)]


def parse_message(g: Grammar, text: str) -> Message:
    messages = parse_session(g, text)
    if len(messages) != 1:
        raise NotationError(f"expected one message, got {len(messages)}")
    return messages[0]
