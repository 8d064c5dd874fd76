"""The ATN as data: syntactic groups, symbols, their children and augmentations.

A :class:`Grammar` is built (and validated) by :mod:`vbc_core.grammar.loader`; once built it is
immutable and everything the encoder and parser need is precomputed here: for every parent the
LVU of each admissible child (siblings differ), and the reverse map LVU -> child.

Groups, in the seeds' vocabulary: CategoryType, AtomicNode, ActionType, EntityType, ValueType
and literal Value. EA (entity-argument count) and VA (auxiliary-value count) follow every action
type when the grammar's structure is ``explicit`` (phase 2); ``implicit`` grammars (phase 1)
derive the structure from the symbols themselves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .codecs import Codec

CATEGORY = "CategoryType"
ATOMIC = "AtomicNode"
ACTION = "ActionType"
EA = "EA"
VA = "VA"
ENTITY = "EntityType"
VALUE_TYPE = "ValueType"
VALUE = "Value"
CHECK = "Check"


@dataclass(frozen=True)
class Choice:
    """An admissible set of siblings: name <-> LVU, both ways."""

    by_name: dict[str, int]
    by_lvu: dict[int, str]

    @classmethod
    def of(cls, by_name: dict[str, int]) -> Choice:
        return cls(dict(by_name), {v: k for k, v in by_name.items()})

    def describe(self) -> str:
        return ", ".join(f"{k}={self.by_lvu[k]}" for k in sorted(self.by_lvu))


@dataclass(frozen=True)
class SentenceRule:
    """One sentence template of an action; the first rule whose conditions hold is used."""

    text: str
    ea: int | None = None
    va: int | None = None
    entity: tuple[str, ...] = ()
    aux: tuple[str, ...] = ()


@dataclass(frozen=True)
class Category:
    name: str
    atomic: bool
    children: Choice
    description: str = ""


@dataclass(frozen=True)
class AtomicNode:
    name: str
    sentence: str


@dataclass(frozen=True)
class Action:
    name: str
    category: str
    entities: Choice
    aux: Choice
    ea: Choice  # str(count) -> LVU
    va: Choice
    sentences: tuple[SentenceRule, ...]
    #: implicit (phase-1) grammars: aux value-type slots chosen by the first entity ("*" default)
    aux_by_entity: dict[str, tuple[Choice, ...]] = field(default_factory=dict)
    description: str = ""

    @property
    def ea_counts(self) -> list[int]:
        return sorted(int(k) for k in self.ea.by_name)

    @property
    def va_counts(self) -> list[int]:
        return sorted(int(k) for k in self.va.by_name)


@dataclass(frozen=True)
class Entity:
    name: str
    intrinsic: bool
    values: Choice
    phrase: str
    description: str = ""


@dataclass(frozen=True)
class ValueType:
    name: str
    intrinsic: bool
    codec: Codec | None
    #: how an entity specified by this value type reads: "the nearest {entity}"
    entity_phrase: str
    #: how the value reads as an auxiliary parameter: "{value}"
    phrase: str = "{value}"
    description: str = ""


@dataclass(frozen=True)
class Integrity:
    """The per-message check symbol: ``(sum_i w_i * lvu_i + L) mod modulus``, sent as +1 LVU.

    Weights cycle through 1..modulus-1 so that a change of any single symbol by less than the
    (prime) modulus always changes the check.
    """

    modulus: int

    def check_value(self, lvus: list[int] | tuple[int, ...]) -> int:
        m = self.modulus
        total = len(lvus)
        for i, k in enumerate(lvus):
            total += ((i % (m - 1)) + 1) * k
        return total % m

    def symbol(self, lvus: list[int] | tuple[int, ...]) -> int:
        return self.check_value(lvus) + 1


@dataclass(frozen=True)
class LinkSpec:
    """The link layer's frame (``[link]`` in a grammar file, docs/link.md): what sender and
    receiver must agree on to authenticate sessions and acknowledge them.

    An authenticated session starts with a header of ``counter_digits`` digits (each digit
    ``d``, 0 <= d < ``digit_base``, sent as ``d + 1`` LVU) then the MAC tag: ``tag_bits`` bits
    as ``tag_symbols`` symbols of the lightest code (``vbc_core.link.code``); the grammar's
    messages follow. An answer session is ``kind`` (``ack`` or ``nack`` LVU), the counter
    digits and an ``ack_tag_bits`` tag in ``ack_tag_symbols`` symbols.
    """

    digit_base: int = 4
    counter_digits: int = 2
    tag_bits: int = 20
    tag_symbols: int = 9
    ack_tag_bits: int = 20
    ack_tag_symbols: int = 9
    ack: int = 1
    nack: int = 2

    @property
    def header_len(self) -> int:
        return self.counter_digits + self.tag_symbols

    @property
    def answer_len(self) -> int:
        return 1 + self.counter_digits + self.ack_tag_symbols

    @property
    def window(self) -> int:
        """How many counter values the sent digits tell apart (``digit_base ** counter_digits``)."""
        return self.digit_base ** self.counter_digits


@dataclass(frozen=True)
class Grammar:
    name: str
    version: str
    description: str
    source: str
    structure: str  # "explicit" | "implicit"
    toggle_name: str
    categories: dict[str, Category]
    atomic: dict[str, AtomicNode]
    actions: dict[str, Action]
    entities: dict[str, Entity]
    value_types: dict[str, ValueType]
    codecs: dict[str, Codec]
    root: Choice
    integrity: Integrity | None = None
    notes: tuple[str, ...] = ()
    #: the link layer's frame; None when the grammar declares no ``[link]`` table
    link: LinkSpec | None = None

    @property
    def explicit(self) -> bool:
        return self.structure == "explicit"

    def symbol_names(self) -> dict[str, str]:
        """Every symbol name -> its group."""
        out: dict[str, str] = {}
        for group, names in (
            (CATEGORY, self.categories), (ATOMIC, self.atomic), (ACTION, self.actions),
            (ENTITY, self.entities), (VALUE_TYPE, self.value_types),
        ):
            for n in names:
                out[n] = group
        return out


def fmt_value(value: Any) -> str:
    """A literal in the message notation: 20, -7, [90,0,0], "hello", true."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(fmt_value(v) for v in value) + "]"
    return str(value)
