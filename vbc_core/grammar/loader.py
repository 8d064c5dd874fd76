"""Validating ATN grammars given as TOML text (decoded with :mod:`tomllib`). No file I/O here:
``vbc_core.grammar_files`` reads files and calls :func:`parse_grammar_text`.

A grammar file is data: nothing in it is executed. Loading checks everything and reports *every*
problem at once, each with the file, the key path and what is wrong (see
:class:`GrammarError`). The format is documented in ``docs/grammar-format.md``.
"""

from __future__ import annotations

import math
import re
import string
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .codecs import CODEC_KINDS, BinaryInteger, Boolean, Codec, String, UnaryInteger, Vector
from .model import (
    Action,
    AtomicNode,
    Category,
    Choice,
    Entity,
    Grammar,
    Integrity,
    LinkSpec,
    SentenceRule,
    ValueType,
)

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")

# -- bounds on every number a grammar file gives (docs/grammar-format.md, "Limits"). They keep
# loading, encoding and parsing linear in the message: a symbol of k LVU takes k pulses or
# k LVU of arc to send (and a modality's encoder builds its waveform sample by sample), and
# the parser re-reads a literal's received prefix at every symbol (quadratic in its length).
#: The most LVU one symbol may be: an explicit ``lvu``, a sibling's rank, the check symbol
#: (1..modulus) and every codec symbol (a unary span, a count symbol) stay within it.
MAX_SYMBOL_LVU = 256
#: The most symbols one literal's encoding may take (vectors multiply their elements').
MAX_LITERAL_SYMBOLS = 1024
#: The most entity or auxiliary blocks an action may take (``ea`` / ``va`` counts, slots).
MAX_BLOCKS = 16
#: A unary codec's ``min`` and ``max`` lie within +-MAX_INT_BOUND.
MAX_INT_BOUND = 2**31 - 1
#: A symbol's ``priority`` lies within +-MAX_PRIORITY.
MAX_PRIORITY = 1e9
#: The most characters a string codec's alphabet may have.
MAX_ALPHABET = 1024
#: The most bits of a ``[link]`` tag, and the most digits of its counter (below 2^64).
LINK_MAX_DIGITS = 64
LINK_MAX_COUNTER_DIGITS = 16
TOP_KEYS = {"grammar", "integrity", "link", "codecs", "categories", "atomic", "actions",
            "entities", "value_types"}


@dataclass(frozen=True)
class GrammarIssue:
    file: str
    key: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.key}: {self.message}"


class GrammarError(ValueError):
    """A grammar file that cannot be used; ``issues`` lists every problem found."""

    def __init__(self, issues: list[GrammarIssue]):
        self.issues = issues
        first = str(issues[0]) if issues else "invalid grammar"
        more = f" (and {len(issues) - 1} more problem(s))" if len(issues) > 1 else ""
        super().__init__(first + more)

    def report(self) -> str:
        return "\n".join(str(i) for i in self.issues)


class _Checker:
    def __init__(self, file: str):
        self.file = file
        self.issues: list[GrammarIssue] = []

    def err(self, key: str, message: str) -> None:
        self.issues.append(GrammarIssue(self.file, key, message))

    def table(self, data: Any, key: str) -> dict:
        if data is None:
            return {}
        if not isinstance(data, dict):
            self.err(key, f"must be a table, got {type(data).__name__}")
            return {}
        return data

    def keys(self, data: dict, key: str, allowed: set[str]) -> None:
        for k in data:
            if k not in allowed:
                self.err(f"{key}.{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def typed(self, data: dict, key: str, name: str, kind: type | tuple, default: Any) -> Any:
        if name not in data:
            return default
        value = data[name]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        ok = isinstance(value, kinds) and not (isinstance(value, bool) and bool not in kinds)
        if not ok:
            wanted = " or ".join(k.__name__ for k in kinds)
            self.err(f"{key}.{name}", f"must be {wanted}, got {type(value).__name__} {value!r}")
            return default
        return value

    def bounded(self, data: dict, key: str, name: str, kind: type | tuple, default: Any,
                lo: float, hi: float) -> Any:
        """``data[name]`` if it is a ``kind`` within ``[lo, hi]``, else an issue and ``default``
        (checked before any arithmetic: a 400-digit integer is simply out of range)."""
        value = self.typed(data, key, name, kind, default)
        if value is default:
            return value
        if not lo <= value <= hi:  # also false for nan
            shown = repr(value) if len(repr(value)) <= 24 else f"a {len(str(value))}-digit number"
            self.err(f"{key}.{name}", f"must be {lo:g}..{hi:g}, got {shown}")
            return default
        return value

    def name_list(self, data: dict, key: str, name: str) -> list[str]:
        value = data.get(name, [])
        if not isinstance(value, list):
            self.err(f"{key}.{name}", f"must be a list of names, got {type(value).__name__}")
            return []
        out = []
        for i, item in enumerate(value):
            if not isinstance(item, str):
                self.err(f"{key}.{name}[{i}]", f"must be a name, got {item!r}")
                continue
            if item in out:
                self.err(f"{key}.{name}[{i}]", f"{item} is listed twice")
                continue
            out.append(item)
        return out

    def int_list(self, data: dict, key: str, name: str, default: list[int]) -> list[int]:
        if name not in data:
            return list(default)
        value = data[name]
        if not isinstance(value, list) or not value:
            self.err(f"{key}.{name}", "must be a non-empty list of counts")
            return list(default)
        out: list[int] = []
        for i, item in enumerate(value):
            if (not isinstance(item, int) or isinstance(item, bool)
                    or not 0 <= item <= MAX_BLOCKS):
                shown = repr(item) if len(repr(item)) <= 24 else "a longer number"
                self.err(f"{key}.{name}[{i}]", f"must be a whole number 0..{MAX_BLOCKS}, "
                                               f"got {shown}")
            elif item in out:
                self.err(f"{key}.{name}[{i}]", f"count {item} is listed twice")
            else:
                out.append(item)
        return sorted(out) or list(default)


class _Symbols:
    """Priority and optional explicit LVU of every symbol of one group."""

    def __init__(self, ck: _Checker, group_key: str, tables: dict[str, dict]):
        self.ck = ck
        self.group_key = group_key
        self.order: dict[str, tuple[float, int]] = {}
        self.explicit: dict[str, int] = {}
        for index, (name, t) in enumerate(tables.items()):
            key = f"{group_key}.{name}"
            prio = ck.bounded(t, key, "priority", (int, float), index + 1, -MAX_PRIORITY,
                              MAX_PRIORITY)
            self.order[name] = (float(prio), index)
            lvu = ck.bounded(t, key, "lvu", int, None, 1, MAX_SYMBOL_LVU)
            if lvu is not None:
                self.explicit[name] = lvu

    def choice(self, parent_key: str, children: list[str], by_priority: bool = False) -> Choice:
        """Siblings differ: explicit LVUs first, the rest into the free slots in the order the
        parent lists them (or, for the root, by the symbols' ``priority``)."""
        assigned: dict[str, int] = {}
        used: dict[int, str] = {}
        for child in children:
            if child in self.explicit:
                lvu = self.explicit[child]
                if lvu in used:
                    self.ck.err(parent_key, f"duplicate sibling encoding: {used[lvu]} and {child} "
                                            f"are both {lvu} LVU")
                    continue
                assigned[child] = lvu
                used[lvu] = child
        rest = [c for c in children if c not in assigned and c in self.order]
        if by_priority:
            rest.sort(key=lambda c: self.order[c])
        slot = 1
        for child in rest:
            while slot in used:
                slot += 1
            if slot > MAX_SYMBOL_LVU:
                self.ck.err(parent_key, f"more than {MAX_SYMBOL_LVU} children: a symbol is at "
                                        f"most {MAX_SYMBOL_LVU} LVU")
                break
            assigned[child] = slot
            used[slot] = child
        return Choice.of(assigned)


def _counts_choice(counts: list[int]) -> Choice:
    return Choice.of({str(c): i + 1 for i, c in enumerate(sorted(counts))})


def _is_prime(n: int) -> bool:
    """Trial division: callers bound ``n`` first (the modulus is at most MAX_SYMBOL_LVU)."""
    return n >= 2 and all(n % d for d in range(2, math.isqrt(n) + 1))


def _check_template(ck: _Checker, key: str, text: str, allowed: set[str]) -> None:
    try:
        fields = [f for _, f, _, _ in string.Formatter().parse(text) if f is not None]
    except ValueError as exc:
        ck.err(key, f"bad template {text!r}: {exc}")
        return
    for f in fields:
        if f not in allowed:
            listed = ", ".join("{" + a + "}" for a in sorted(allowed)) or "none"
            ck.err(key, f"unknown placeholder {{{f}}} in {text!r} (allowed: {listed})")


def _build_codecs(ck: _Checker, tables: dict) -> dict[str, Codec]:
    codecs: dict[str, Codec] = {}
    pending_vectors: dict[str, tuple[str, dict]] = {}
    for name, raw in tables.items():
        key = f"codecs.{name}"
        t = ck.table(raw, key)
        if not NAME_RE.match(name):
            ck.err(key, "a codec name is a letter followed by letters, digits or _")
        kind = ck.typed(t, key, "kind", str, "")
        if kind not in CODEC_KINDS:
            ck.err(f"{key}.kind", f"unknown codec kind {kind!r} (known: {', '.join(CODEC_KINDS)})")
            continue
        common = {"kind", "description"}
        if kind == "binary":
            ck.keys(t, key, common | {"max_bits", "signed"})
            bits = ck.bounded(t, key, "max_bits", int, 16, 1, 64)
            codecs[name] = BinaryInteger(name, bits, ck.typed(t, key, "signed", bool, True))
        elif kind == "unary":
            ck.keys(t, key, common | {"min", "max"})
            lo = ck.bounded(t, key, "min", int, 0, -MAX_INT_BOUND, MAX_INT_BOUND)
            hi = ck.bounded(t, key, "max", int, 30, -MAX_INT_BOUND, MAX_INT_BOUND)
            if hi < lo:
                ck.err(key, f"max ({hi}) is below min ({lo})")
                hi = lo
            if hi - lo >= MAX_SYMBOL_LVU:
                ck.err(key, f"a unary codec spans at most {MAX_SYMBOL_LVU} values (one symbol "
                            f"of up to {MAX_SYMBOL_LVU} LVU)")
                hi = lo
            codecs[name] = UnaryInteger(name, lo, hi)
        elif kind == "boolean":
            ck.keys(t, key, common)
            codecs[name] = Boolean(name)
        elif kind == "string":
            ck.keys(t, key, common | {"alphabet", "base", "max_length"})
            alphabet = ck.typed(t, key, "alphabet", str, String.alphabet)
            if len(set(alphabet)) != len(alphabet) or not alphabet or len(alphabet) > MAX_ALPHABET:
                ck.err(f"{key}.alphabet", f"must be 1..{MAX_ALPHABET} characters, none repeated")
                alphabet = String.alphabet
            base = ck.bounded(t, key, "base", int, 7, 2, 32)
            codecs[name] = String(name, alphabet, base,
                                  ck.bounded(t, key, "max_length", int, 16, 0,
                                             MAX_SYMBOL_LVU - 1))
        elif kind == "vector":
            ck.keys(t, key, common | {"element", "length", "max_length"})
            pending_vectors[name] = (key, t)
    # vectors may nest: resolve references and refuse cycles (they could never terminate)
    resolving: set[str] = set()

    def resolve(name: str) -> Codec | None:
        if name in codecs:
            return codecs[name]
        if name not in pending_vectors:
            return None
        key, t = pending_vectors[name]
        if name in resolving:
            ck.err(f"{key}.element", f"codec cycle through {name}: a literal could never end")
            return None
        resolving.add(name)
        element_name = ck.typed(t, key, "element", str, "")
        element = resolve(element_name)
        resolving.discard(name)
        if element is None:
            if element_name not in pending_vectors:
                ck.err(f"{key}.element", f"unknown codec {element_name!r}")
            return None
        length = t.get("length", 3)
        if length == "prefixed":
            length = None
        elif (not isinstance(length, int) or isinstance(length, bool)
              or not 1 <= length <= MAX_SYMBOL_LVU - 1):
            shown = repr(length) if len(repr(length)) <= 24 else "a longer value"
            ck.err(f"{key}.length", f"must be a count 1..{MAX_SYMBOL_LVU - 1} or \"prefixed\", "
                                    f"got {shown}")
            length = 3
        codec = Vector(name, element, length,
                       ck.bounded(t, key, "max_length", int, 8, 0, MAX_SYMBOL_LVU - 1))
        codecs[name] = codec
        return codec

    for name in pending_vectors:
        resolve(name)
    for name, codec in codecs.items():
        if codec.max_symbols() > MAX_LITERAL_SYMBOLS:
            ck.err(f"codecs.{name}", f"a literal may take up to {codec.max_symbols()} symbols, "
                                     f"more than {MAX_LITERAL_SYMBOLS}")
    return codecs


def _build_link(ck: _Checker, data: dict) -> LinkSpec | None:
    """The ``[link]`` table (docs/link.md), or None when the grammar has none."""
    if "link" not in data:
        return None
    from ..link.code import MAX_LVU, auto_symbols

    table = ck.table(data.get("link"), "link")
    defaults = LinkSpec()
    fields = ("digit_base", "counter_digits", "tag_bits", "tag_symbols", "ack_tag_bits",
              "ack_tag_symbols", "ack", "nack")
    legacy = ("tag_digits", "ack_tag_digits")
    ck.keys(table, "link", set(fields) | set(legacy))
    # a digit is d + 1 LVU and an answer kind one symbol (at most MAX_SYMBOL_LVU); a counter
    # of more than LINK_MAX_COUNTER_DIGITS digits is never needed (a counter is below 2^64);
    # a tag of more than LINK_MAX_DIGITS bits costs airtime without adding security
    bounds = {"digit_base": (2, MAX_SYMBOL_LVU), "counter_digits": (1, LINK_MAX_COUNTER_DIGITS),
              "tag_bits": (1, LINK_MAX_DIGITS), "ack_tag_bits": (1, LINK_MAX_DIGITS),
              "tag_symbols": (1, 2 * LINK_MAX_DIGITS),
              "ack_tag_symbols": (1, 2 * LINK_MAX_DIGITS),
              "ack": (1, MAX_SYMBOL_LVU), "nack": (1, MAX_SYMBOL_LVU)}
    values = {f: ck.bounded(table, "link", f, int, getattr(defaults, f), *bounds[f])
              for f in fields}
    for old, bits in zip(legacy, ("tag_bits", "ack_tag_bits"), strict=True):
        # Grammar files of session 27 gave the tag as base-b digits: read as the same
        # strength (floor(digits * log2 b) bits) in the lightest code. The frame changed, so
        # both ends must run the same version (docs/link.md).
        if old not in table:
            continue
        if bits in table:
            ck.err(f"link.{old}", f"give {bits} or {old} (read as bits), not both")
            continue
        digits = ck.bounded(table, "link", old, int, 10, 1, LINK_MAX_DIGITS)
        values[bits] = min(LINK_MAX_DIGITS,
                           max(1, math.floor(digits * math.log2(values["digit_base"]) + 1e-9)))
    for bits, symbols in (("tag_bits", "tag_symbols"), ("ack_tag_bits", "ack_tag_symbols")):
        if symbols not in table:  # the cheapest length for the bits asked
            values[symbols] = auto_symbols(values[bits])
        elif MAX_LVU ** values[symbols] < 2 ** values[bits]:
            ck.err(f"link.{symbols}", f"{values[symbols]} symbols of 1..{MAX_LVU} LVU cannot "
                                      f"carry {values[bits]} bits")
            values[symbols] = auto_symbols(values[bits])
    if values["ack"] == values["nack"]:
        ck.err("link.nack", f"ACK and NACK must differ (both {values['ack']} LVU)")
    return LinkSpec(**values)


def parse_grammar(data: dict, source: str = "<grammar>") -> Grammar:
    """Build a :class:`Grammar` from decoded TOML data, or raise :class:`GrammarError`."""
    ck = _Checker(source)
    ck.keys(data, "(top level)", TOP_KEYS)
    head = ck.table(data.get("grammar"), "grammar")
    if "grammar" not in data:
        ck.err("grammar", "missing [grammar] table (name, version, structure)")
    ck.keys(head, "grammar", {"name", "version", "description", "structure", "toggle", "notes"})
    name = ck.typed(head, "grammar", "name", str, Path(source).stem)
    version = str(ck.typed(head, "grammar", "version", (str, int, float), "1"))
    structure = ck.typed(head, "grammar", "structure", str, "explicit")
    if structure not in ("explicit", "implicit"):
        ck.err("grammar.structure", f"must be \"explicit\" or \"implicit\", got {structure!r}")
        structure = "explicit"
    notes = ck.typed(head, "grammar", "notes", list, [])

    integrity = None
    itable = ck.table(data.get("integrity"), "integrity")
    ck.keys(itable, "integrity", {"enabled", "modulus"})
    if itable and ck.typed(itable, "integrity", "enabled", bool, True):
        modulus = ck.bounded(itable, "integrity", "modulus", int, None, 3, MAX_SYMBOL_LVU)
        if modulus is None:
            modulus = 5 if "modulus" not in itable else None
        if modulus is not None and not _is_prime(modulus):
            ck.err("integrity.modulus", f"must be a prime 3..{MAX_SYMBOL_LVU} (so every +-1 error "
                                        f"shows), got {modulus}")
        elif modulus is not None:
            integrity = Integrity(modulus)

    link = _build_link(ck, data)
    codecs = _build_codecs(ck, ck.table(data.get("codecs"), "codecs"))

    groups: dict[str, dict[str, dict]] = {}
    for group in ("categories", "atomic", "actions", "entities", "value_types"):
        tables = ck.table(data.get(group), group)
        clean = {}
        for sym, t in tables.items():
            if not NAME_RE.match(sym):
                ck.err(f"{group}.{sym}", "a symbol name is a letter followed by letters, digits "
                                         "or _")
            clean[sym] = ck.table(t, f"{group}.{sym}")
        groups[group] = clean
    if not groups["categories"]:
        ck.err("categories", "a grammar needs at least one category")
    sym = {g: _Symbols(ck, g, t) for g, t in groups.items()}

    # value types
    value_types: dict[str, ValueType] = {}
    for vname, t in groups["value_types"].items():
        key = f"value_types.{vname}"
        ck.keys(t, key, {"lvu", "intrinsic", "codec", "entity_phrase", "phrase",
                         "description"})
        intrinsic = ck.typed(t, key, "intrinsic", bool, False)
        codec_name = ck.typed(t, key, "codec", str, None)
        codec = None
        if intrinsic and codec_name:
            ck.err(f"{key}.codec", "an intrinsic value type takes no literal, so no codec")
        elif not intrinsic:
            if not codec_name:
                ck.err(key, "a value type that is not intrinsic needs a codec")
            elif codec_name not in codecs:
                ck.err(f"{key}.codec", f"unknown codec {codec_name!r}")
            else:
                codec = codecs[codec_name]
        ephrase = ck.typed(t, key, "entity_phrase", str,
                           "{entity}" if intrinsic else "{entity} {value}")
        _check_template(ck, f"{key}.entity_phrase", ephrase, {"entity", "value"})
        phrase = ck.typed(t, key, "phrase", str, vname.lower() if intrinsic else "{value}")
        _check_template(ck, f"{key}.phrase", phrase, {"value"})
        value_types[vname] = ValueType(vname, intrinsic, codec, ephrase, phrase,
                                       ck.typed(t, key, "description", str, ""))

    def refs(key: str, names: list[str], known: dict, what: str) -> list[str]:
        out = []
        for i, n in enumerate(names):
            if n not in known:
                ck.err(f"{key}[{i}]", f"unknown {what} {n!r}")
            else:
                out.append(n)
        return out

    # entities
    entities: dict[str, Entity] = {}
    for ename, t in groups["entities"].items():
        key = f"entities.{ename}"
        ck.keys(t, key, {"lvu", "intrinsic", "values", "phrase", "description"})
        intrinsic = ck.typed(t, key, "intrinsic", bool, False)
        values = refs(f"{key}.values", ck.name_list(t, key, "values"), value_types, "value type")
        if intrinsic and values:
            ck.err(f"{key}.values", "an intrinsic entity takes no value block")
        if not intrinsic and not values and "values" in t:
            ck.err(f"{key}.values", "an entity that is not intrinsic needs at least one value type")
        elif not intrinsic and "values" not in t:
            ck.err(key, "an entity that is not intrinsic needs `values` (or intrinsic = true)")
        phrase = ck.typed(t, key, "phrase", str, ename)
        _check_template(ck, f"{key}.phrase", phrase, set())
        entities[ename] = Entity(ename, intrinsic,
                                 sym["value_types"].choice(f"{key}.values", values),
                                 phrase, ck.typed(t, key, "description", str, ""))

    # actions
    explicit = structure == "explicit"
    actions: dict[str, Action] = {}
    for aname, t in groups["actions"].items():
        key = f"actions.{aname}"
        ck.keys(t, key, {"lvu", "entities", "ea", "va", "aux", "aux_by_entity",
                         "sentence", "description"})
        ents = refs(f"{key}.entities", ck.name_list(t, key, "entities"), entities, "entity type")
        ea = ck.int_list(t, key, "ea", [1])
        va = ck.int_list(t, key, "va", [0])
        aux = refs(f"{key}.aux", ck.name_list(t, key, "aux"), value_types, "value type")
        if max(ea) > 0 and not ents:
            ck.err(f"{key}.entities", "the action takes entity blocks but admits no entity type")
        if max(va) > 0 and not aux:
            ck.err(f"{key}.aux", "the action takes auxiliary values but admits no value type")
        for i, a in enumerate(aux):
            if value_types[a].intrinsic:
                ck.err(f"{key}.aux[{i}]", f"{a} is intrinsic: it carries no value, so it cannot "
                                          "be an auxiliary parameter")
        aux_by_entity: dict[str, tuple[Choice, ...]] = {}
        if explicit and "aux_by_entity" in t:
            ck.err(f"{key}.aux_by_entity", "only implicit (phase-1) grammars use aux_by_entity; "
                                           "explicit grammars send VA")
        if not explicit:
            if len(ea) != 1:
                ck.err(f"{key}.ea", "an implicit grammar cannot send EA, so it must be one count")
            if "va" in t or "aux" in t:
                ck.err(key, "implicit grammars give auxiliary slots in aux_by_entity, not va/aux")
            table = ck.table(t.get("aux_by_entity"), f"{key}.aux_by_entity")
            for ent, slots in table.items():
                skey = f"{key}.aux_by_entity.{ent}"
                if ent != "*" and ent not in ents:
                    ck.err(skey, f"{ent!r} is not one of the action's entity types")
                if not isinstance(slots, list) or not all(isinstance(s, list) for s in slots):
                    ck.err(skey, "must be a list of slots, each a list of value types")
                    continue
                if len(slots) > MAX_BLOCKS:
                    ck.err(skey, f"at most {MAX_BLOCKS} auxiliary slots, got {len(slots)}")
                    continue
                choices = []
                for i, slot in enumerate(slots):
                    names = refs(f"{skey}[{i}]", [s for s in slot if isinstance(s, str)],
                                 value_types, "value type")
                    if not names:
                        ck.err(f"{skey}[{i}]", "a slot needs at least one value type")
                    choices.append(sym["value_types"].choice(f"{skey}[{i}]", names))
                aux_by_entity[ent] = tuple(choices)
        max_e = max(ea) if explicit else ea[0]
        max_a = max(va) if explicit else max((len(s) for s in aux_by_entity.values()), default=0)
        allowed = {f"e{i}" for i in range(1, max_e + 1)} | {f"a{i}" for i in range(1, max_a + 1)}
        rules = []
        raw_rules = t.get("sentence", [])
        if isinstance(raw_rules, str):
            raw_rules = [{"text": raw_rules}]
        if not isinstance(raw_rules, list):
            ck.err(f"{key}.sentence", "must be a string or a list of tables")
            raw_rules = []
        for i, r in enumerate(raw_rules):
            rkey = f"{key}.sentence[{i}]"
            r = ck.table(r, rkey)
            ck.keys(r, rkey, {"text", "ea", "va", "entity", "aux"})
            text = ck.typed(r, rkey, "text", str, "")
            if not text:
                ck.err(f"{rkey}.text", "missing sentence text")
            _check_template(ck, f"{rkey}.text", text, allowed)
            ent_m = r.get("entity", [])
            aux_m = r.get("aux", [])
            ent_m = [ent_m] if isinstance(ent_m, str) else ent_m
            aux_m = [aux_m] if isinstance(aux_m, str) else aux_m
            refs(f"{rkey}.entity", ent_m, entities, "entity type")
            refs(f"{rkey}.aux", aux_m, value_types, "value type")
            rules.append(SentenceRule(text, ck.bounded(r, rkey, "ea", int, None, 0, MAX_BLOCKS),
                                      ck.bounded(r, rkey, "va", int, None, 0, MAX_BLOCKS),
                                      tuple(ent_m), tuple(aux_m)))
        if not rules:
            rules.append(SentenceRule(aname.lower() + (" {e1}" if max_e else "")))
        actions[aname] = Action(
            name=aname, category="",
            entities=sym["entities"].choice(f"{key}.entities", ents),
            aux=sym["value_types"].choice(f"{key}.aux", aux),
            ea=_counts_choice(ea), va=_counts_choice(va), sentences=tuple(rules),
            aux_by_entity=aux_by_entity, description=ck.typed(t, key, "description", str, ""),
        )

    # atomic nodes
    atomic: dict[str, AtomicNode] = {}
    for nname, t in groups["atomic"].items():
        key = f"atomic.{nname}"
        ck.keys(t, key, {"lvu", "sentence", "description"})
        sentence = ck.typed(t, key, "sentence", str, nname.lower())
        _check_template(ck, f"{key}.sentence", sentence, set())
        atomic[nname] = AtomicNode(nname, sentence)

    # categories: every action / atomic node belongs to exactly one
    categories: dict[str, Category] = {}
    owner: dict[str, str] = {}
    for cname, t in groups["categories"].items():
        key = f"categories.{cname}"
        ck.keys(t, key, {"priority", "lvu", "atomic", "children", "description"})
        is_atomic = ck.typed(t, key, "atomic", bool, False)
        pool, what, group = ((atomic, "atomic node", "atomic") if is_atomic
                             else (actions, "action type", "actions"))
        children = refs(f"{key}.children", ck.name_list(t, key, "children"), pool, what)
        if not children:
            ck.err(f"{key}.children", f"a category needs at least one {what}")
        for c in children:
            if c in owner:
                ck.err(f"{key}.children", f"{c} already belongs to category {owner[c]}")
            owner[c] = cname
        categories[cname] = Category(cname, is_atomic,
                                     sym[group].choice(f"{key}.children", children),
                                     ck.typed(t, key, "description", str, ""))
    for pool, group in ((actions, "actions"), (atomic, "atomic")):
        for n in pool:
            if n not in owner:
                ck.err(f"{group}.{n}", "not reachable: no category lists it as a child")
    for aname in list(actions):
        if aname in owner:
            a = actions[aname]
            actions[aname] = Action(a.name, owner[aname], a.entities, a.aux, a.ea, a.va,
                                    a.sentences, a.aux_by_entity, a.description)
    root = sym["categories"].choice("categories", list(categories), by_priority=True)

    if ck.issues:
        raise GrammarError(ck.issues)
    return Grammar(name=name, version=version, description=ck.typed(head, "grammar", "description",
                   str, ""), source=source, structure=structure,
                   toggle_name=ck.typed(head, "grammar", "toggle", str, "ToggleCommunications"),
                   categories=categories, atomic=atomic, actions=actions, entities=entities,
                   value_types=value_types, codecs=codecs, root=root, integrity=integrity,
                   notes=tuple(str(n) for n in notes), link=link)


def parse_grammar_text(text: str, source: str = "<grammar>") -> Grammar:
    """Decode TOML text and build the grammar; every problem is a :class:`GrammarError`."""
    try:
        data = tomllib.loads(text)
    except RecursionError:  # tomllib recurses once per nested array or inline table
        raise GrammarError([GrammarIssue(source, "(toml)", "not valid TOML: nested too deeply")]
                           ) from None
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # ValueError: an int over 4300 digits
        raise GrammarError([GrammarIssue(source, "(toml)", f"not valid TOML: {exc}")]) from None
    try:
        return parse_grammar(data, source)
    except RecursionError:  # a chain of vectors each the element of the next, thousands long
        raise GrammarError([GrammarIssue(source, "codecs", "vector codecs nested too deeply")]
                           ) from None
