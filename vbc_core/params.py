"""Declared types and ranges of user-set parameters, and the one validator they all go through.

Every parameter a user can set from a file or a flag (a decoder's ``--config`` keys, the
simulator's options) is declared once, next to its default, with its type and its range: a
dataclass field made with :func:`param` (the :class:`Range` sits in the field's
``metadata[RANGE]``), or an entry of a plain table ``{name: Range}`` for dict-shaped configs.
:func:`check_value` is the only place such a value is checked, so every bad value gives the same
kind of error: one line, naming the key, saying what it must be (:class:`ParamError`).

Why every number has a finite upper bound: a value read from a file must not be able to make a
decoder allocate without limit or run for ever (a Gaussian sigma of 1e9, a buffer of 1e9 s, a
pyramid scale of -3 made OpenCV ask for 628 GB). The bounds are generous (well outside what the
benchmarks ever tuned) and each modality documents its own in its config module.

The same ranges are the public search space of a parameter tuner: :func:`ranges_of` gives
``{name: Range}`` for a config class or table (type, ``lo``/``hi``, ``choices``, the ``off``
value, the default).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: The key of a dataclass field's metadata that holds its :class:`Range`.
RANGE = "vbc_range"

_KIND_NAMES = {bool: "a boolean (true or false)", int: "an integer", float: "a number",
               str: "a string"}


class ParamError(ValueError):
    """A parameter is unknown, of the wrong type, not finite or out of its declared range.

    ``key`` names the parameter; the message is one line and names it too.
    """

    def __init__(self, message: str, key: str = ""):
        super().__init__(message)
        self.key = key


def _short(value: Any, limit: int = 40) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (a value may be huge)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 100:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except Exception:  # a repr that fails must not hide the error being reported
        text = f"<{type(value).__name__}>"
    text = text.replace("\n", " ")
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _keys(keys: list[str]) -> str:
    """Key names for a message: quoted when they are not plain names (``""``, spaces...)."""
    return ", ".join(k if k.isidentifier() else repr(k) for k in keys)


def _num(x: float) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


@dataclass(frozen=True)
class Range:
    """What one parameter may be.

    ``kind`` is ``bool``, ``int``, ``float`` or ``str``. Numbers lie in ``[lo, hi]`` (either end
    open with ``lo_open`` / ``hi_open``) or equal ``off`` (the value that switches a feature off,
    when it lies outside the range, e.g. 0 or -1). Strings are one of ``choices``. A ``float``
    parameter accepts an integer and keeps it as a float; an ``int`` parameter refuses 2.5 and
    ``true``. ``unit`` and ``log`` (sample this one on a log scale) are hints for docs and tuners.
    """

    kind: type
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    off: float | None = None
    unit: str = ""
    log: bool = False
    default: Any = None
    #: ``None`` is accepted too (a value taken from elsewhere, e.g. a preset).
    optional: bool = False

    def __post_init__(self) -> None:
        if self.kind in (int, float) and (self.lo is None or self.hi is None):
            raise TypeError("a numeric parameter needs both bounds")  # a declaration bug
        if self.kind is str and not self.choices:
            raise TypeError("a string parameter needs its choices")

    def describe(self) -> str:
        """What the value must be, as the end of "``key`` must be ...": one phrase."""
        if self.kind is bool:
            return _KIND_NAMES[bool]
        if self.kind is str:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        assert self.lo is not None and self.hi is not None
        left, right = ("(" if self.lo_open else "["), (")" if self.hi_open else "]")
        unit = f" {self.unit}" if self.unit else ""
        text = f"{_KIND_NAMES[self.kind]} in {left}{_num(self.lo)}, {_num(self.hi)}{right}{unit}"
        if self.off is not None:
            text += f", or {_num(self.off)} (off)"
        if self.optional:
            text += ", or none"
        return text

    def _in_range(self, x: float) -> bool:
        assert self.lo is not None and self.hi is not None
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return (above and below) or (self.off is not None and x == self.off)

    def check(self, key: str, value: Any, error: type[ParamError] = ParamError,
              what: str = "") -> Any:
        """``value`` normalised (an int given for a float: a float), or ``error`` naming ``key``.

        ``what`` prefixes the key in the message (e.g. "mbc decoder parameter").
        """
        name = f"{what} {key}".strip()
        if value is None and self.optional:
            return None

        def fail(reason: str) -> ParamError:
            return error(f"{name} must be {self.describe()}, got {reason}", key)

        if self.kind is bool:
            if not isinstance(value, bool):
                raise fail(_short(value))
            return value
        if self.kind is str:
            if not isinstance(value, str) or value not in self.choices:
                raise fail(_short(value))
            return value
        # numbers.Real / Integral: numpy's scalars too (a benchmark's seeds, a mean)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise fail(f"{type(value).__name__} {_short(value)}")
        if self.kind is int and not isinstance(value, numbers.Integral):
            raise fail(f"{_short(value)} (not a whole number)")
        value = int(value) if isinstance(value, numbers.Integral) else float(value)
        if isinstance(value, float) and not math.isfinite(value):
            raise fail(_short(value))
        # compared before any float(): an integer of 400 digits is simply out of range
        if not self._in_range(value):
            raise fail(_short(value))
        return float(value) if self.kind is float else value


def spec(default: Any, lo: float | None = None, hi: float | None = None, *,
         kind: type | None = None, choices: tuple[str, ...] = (), off: float | None = None,
         lo_open: bool = False, hi_open: bool = False, unit: str = "",
         log: bool = False, optional: bool = False) -> Range:
    """The :class:`Range` of a parameter whose default is ``default`` (its kind, unless given)."""
    rng = Range(kind or type(default), lo, hi, lo_open, hi_open, tuple(choices), off, unit, log,
                default, optional)
    rng.check("(default)", default, TypeError)  # a declaration must accept its own default
    return rng


def param(default: Any, lo: float | None = None, hi: float | None = None, **kw: Any) -> Any:
    """A dataclass field with ``default`` and its :class:`Range` (see :func:`spec`) in its
    metadata."""
    return dataclasses.field(default=default, metadata={RANGE: spec(default, lo, hi, **kw)})


def ranges_of(spec: Any) -> dict[str, Range]:
    """``{name: Range}`` of a config dataclass (its fields made with :func:`param`) or table."""
    if isinstance(spec, Mapping):
        return {k: v for k, v in spec.items() if isinstance(v, Range)}
    return {f.name: f.metadata[RANGE] for f in dataclasses.fields(spec) if RANGE in f.metadata}


def check_fields(obj: Any, error: type[ParamError] = ParamError, what: str = "") -> None:
    """Check (and normalise, in place) every declared field of a dataclass instance.

    For a frozen dataclass's ``__post_init__``: a float field given an int keeps a float.
    """
    for name, rng in ranges_of(type(obj)).items():
        value = rng.check(name, getattr(obj, name), error, what)
        object.__setattr__(obj, name, value)


def check_table(table: Mapping[str, Range], mapping: Mapping[str, Any] | None,
                error: type[ParamError] = ParamError, what: str = "",
                extra: frozenset[str] = frozenset()) -> dict[str, Any]:
    """Every key of ``table`` with ``mapping``'s value checked, or the default.

    Keys neither in ``table`` nor in ``extra`` are an error; ``extra`` keys are passed through
    unchecked (the caller checks them, e.g. a nested table).
    """
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, Mapping):
        raise error(f"{what or 'config'} must be a table, got {_short(mapping)}")
    unknown = sorted(str(k) for k in set(mapping) - set(table) - set(extra))
    if unknown:
        raise error(f"unknown {what or 'parameter'}(s): {_keys(unknown)} "
                    f"(known: {', '.join(sorted(set(table) | set(extra)))})", unknown[0])
    out = {k: r.default for k, r in table.items()}
    for key, value in mapping.items():
        out[key] = table[key].check(key, value, error, what) if key in table else value
    return out


def check_mapping(cls: Any, mapping: Mapping[str, Any] | None,
                  error: type[ParamError] = ParamError, what: str = "") -> dict[str, Any]:
    """The checked keyword arguments for config dataclass ``cls`` from ``mapping``."""
    if mapping is None:
        return {}
    if not isinstance(mapping, Mapping):
        raise error(f"{what or 'config'} must be a table, got {_short(mapping)}")
    table = ranges_of(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(mapping) - names)
    if unknown:
        raise error(f"unknown {what or 'parameter'}(s): {_keys(unknown)}", unknown[0])
    return {k: (table[k].check(k, v, error, what) if k in table else v)
            for k, v in mapping.items()}


def ranges_doc(spec: Any) -> str:
    """A Markdown table of ``spec``'s parameters: name, default, what it must be."""
    rows = ["| parameter | default | range |", "|---|---|---|"]
    for name, rng in ranges_of(spec).items():
        rows.append(f"| `{name}` | `{rng.default!r}` | {rng.describe()} |")
    return "\n".join(rows)
