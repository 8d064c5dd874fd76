"""Random messages of a grammar, for property tests and benchmarks (seeded, reproducible)."""

from __future__ import annotations

import random
from typing import Any

from .codecs import BinaryInteger, Boolean, Codec, String, UnaryInteger, Vector
from .message import EntityBlock, Message, ValueBlock
from .model import Grammar


def random_literal(codec: Codec, rng: random.Random) -> Any:
    if isinstance(codec, BinaryInteger):
        bits = rng.randint(0, codec.max_bits)
        v = rng.randint(0, (1 << bits) - 1) if bits else 0
        return -v if codec.signed and rng.random() < 0.3 else v
    if isinstance(codec, UnaryInteger):
        return rng.randint(codec.minimum, codec.maximum)
    if isinstance(codec, Boolean):
        return rng.random() < 0.5
    if isinstance(codec, Vector):
        n = codec.length if codec.length is not None else rng.randint(0, codec.max_length)
        return [random_literal(codec.element, rng) for _ in range(n)]
    if isinstance(codec, String):
        n = rng.randint(0, min(codec.max_length, 6))
        return "".join(rng.choice(codec.alphabet) for _ in range(n)).strip() or "a"
    raise TypeError(f"no sampler for {type(codec).__name__}")


def _value_block(g: Grammar, names: list[str], rng: random.Random) -> ValueBlock:
    vt = g.value_types[rng.choice(names)]
    if vt.intrinsic or vt.codec is None:
        return ValueBlock(vt.name)
    return ValueBlock(vt.name, random_literal(vt.codec, rng))


def random_message(g: Grammar, rng: random.Random) -> Message:
    category = g.categories[rng.choice(list(g.root.by_name))]
    children = list(category.children.by_name)
    if category.atomic:
        return Message(category.name, atomic=rng.choice(children))
    action = g.actions[rng.choice(children)]
    ea = rng.choice(action.ea_counts)
    entities = []
    for _ in range(ea):
        ent = g.entities[rng.choice(list(action.entities.by_name))]
        block = None if ent.intrinsic else _value_block(g, list(ent.values.by_name), rng)
        entities.append(EntityBlock(ent.name, block))
    aux: list[ValueBlock] = []
    if g.explicit:
        for _ in range(rng.choice(action.va_counts)):
            aux.append(_value_block(g, list(action.aux.by_name), rng))
    else:
        first = entities[0].entity if entities else "*"
        for slot in action.aux_by_entity.get(first, action.aux_by_entity.get("*", ())):
            aux.append(_value_block(g, list(slot.by_name), rng))
    return Message(category.name, action=action.name, entities=tuple(entities), aux=tuple(aux))


def random_session(g: Grammar, rng: random.Random, max_messages: int = 3) -> list[Message]:
    return [random_message(g, rng) for _ in range(rng.randint(1, max_messages))]
