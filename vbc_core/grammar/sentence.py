"""Plain-language rendering of a message: ``Pick up the nearest Tool``."""

from __future__ import annotations

from .message import EntityBlock, Message, ValueBlock
from .model import Grammar, SentenceRule, fmt_value


def _value_text(value: object) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt_value(v) for v in value) + "]"
    return fmt_value(value)


def entity_phrase(g: Grammar, block: EntityBlock) -> str:
    ent = g.entities[block.entity]
    if block.value is None:
        return ent.phrase
    vt = g.value_types[block.value.value_type]
    value = "" if block.value.value is None else _value_text(block.value.value)
    return vt.entity_phrase.format(entity=ent.phrase, value=value)


def value_phrase(g: Grammar, block: ValueBlock) -> str:
    vt = g.value_types[block.value_type]
    value = "" if block.value is None else _value_text(block.value)
    return vt.phrase.format(value=value)


def _matches(rule: SentenceRule, msg: Message) -> bool:
    if rule.ea is not None and rule.ea != len(msg.entities):
        return False
    if rule.va is not None and rule.va != len(msg.aux):
        return False
    if rule.entity and (not msg.entities or msg.entities[0].entity not in rule.entity):
        return False
    if rule.aux and (not msg.aux or msg.aux[0].value_type not in rule.aux):
        return False
    return True


def render(g: Grammar, msg: Message) -> str:
    """The message as a sentence, from the grammar's templates."""
    if msg.atomic:
        text = g.atomic[msg.atomic].sentence
    else:
        action = g.actions[msg.action or ""]
        rule = next((r for r in action.sentences if _matches(r, msg)), action.sentences[-1])
        fields = {f"e{i + 1}": entity_phrase(g, e) for i, e in enumerate(msg.entities)}
        fields.update({f"a{i + 1}": value_phrase(g, a) for i, a in enumerate(msg.aux)})
        try:
            text = rule.text.format(**fields)
        except (KeyError, IndexError):
            parts = [action.name] + list(fields.values())
            text = " ".join(parts)
    return text[:1].upper() + text[1:]


def render_session(g: Grammar, messages: list[Message]) -> str:
    return "; then ".join(render(g, m) for m in messages) + ("." if messages else "")
