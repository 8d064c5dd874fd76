"""Messages as values: what a sentence of the language says, independent of any encoding."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .model import fmt_value


@dataclass(frozen=True)
class ValueBlock:
    """A value type and, unless the type is intrinsic, its literal value."""

    value_type: str
    value: Any = None

    def tokens(self) -> list[str]:
        out = [self.value_type]
        if self.value is not None:
            out.append(fmt_value(self.value))
        return out


@dataclass(frozen=True)
class EntityBlock:
    """An entity type and, unless it is intrinsic, the value block that picks which one."""

    entity: str
    value: ValueBlock | None = None

    def tokens(self) -> list[str]:
        return [self.entity] + (self.value.tokens() if self.value else [])


@dataclass(frozen=True)
class Message:
    """``Category -> AtomicNode`` or ``Category -> Action -> (EntityBlock)^EA -> (ValueBlock)^VA``.

    EA and VA are not stored: they are the lengths of ``entities`` and ``aux``.
    """

    category: str
    atomic: str | None = None
    action: str | None = None
    entities: tuple[EntityBlock, ...] = ()
    aux: tuple[ValueBlock, ...] = ()

    def tokens(self) -> list[str]:
        out = [self.category]
        if self.atomic:
            return out + [self.atomic]
        if self.action:
            out.append(self.action)
        for e in self.entities:
            out.extend(e.tokens())
        for a in self.aux:
            out.extend(a.tokens())
        return out

    def text(self) -> str:
        """The seeds' arrow notation: ``Manipulation -> Handling -> Tool -> Nearest``."""
        return " -> ".join(self.tokens())

    def __str__(self) -> str:
        return self.text()


def session_text(messages: list[Message] | tuple[Message, ...]) -> str:
    return " ; ".join(m.text() for m in messages)
