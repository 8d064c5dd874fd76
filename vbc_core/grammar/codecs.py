"""Literal-value codecs: how a value (an integer, a vector, a string...) becomes LVU symbols.

Every codec is pure and stateless. Encoding returns the LVU list; decoding is incremental and
side-effect free: ``status(lvus)`` looks at the symbols received so far for this literal and says
whether it is complete (with its value), needs more (and which LVU counts are admissible next),
or cannot be valid. Re-reading the (short) prefix keeps parser states immutable, which the
parser's single-correction search relies on.

Symbol counts are always >= 1, so a digit ``d`` is sent as ``d + 1`` LVU.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


class LiteralError(ValueError):
    """A value that the codec cannot represent (out of range, wrong type, bad character)."""


@dataclass(frozen=True)
class Need:
    """More symbols are needed; ``low..high`` are the admissible LVU counts for the next one."""

    what: str
    low: int
    high: int


@dataclass(frozen=True)
class Done:
    value: Any


@dataclass(frozen=True)
class Invalid:
    reason: str


Status = Need | Done | Invalid


class Codec:
    """Base class. ``kind`` names the codec in grammar files."""

    kind = ""
    name: str

    def encode(self, value: Any) -> list[int]:  # pragma: no cover - interface
        raise NotImplementedError

    def status(self, lvus: tuple[int, ...]) -> Status:  # pragma: no cover - interface
        raise NotImplementedError

    def check_value(self, value: Any) -> Any:
        """Return the value normalised, or raise :class:`LiteralError`."""
        self.encode(value)
        return value

    def describe(self) -> str:  # pragma: no cover - interface
        raise NotImplementedError

    def max_symbols(self) -> int:  # pragma: no cover - interface
        """The most symbols one literal's encoding takes (the loader bounds it)."""
        raise NotImplementedError

    def sample_values(self) -> list[Any]:
        """A few representative values, for docs and tests."""
        return []

    def decode(self, lvus: list[int]) -> Any:
        st = self.status(tuple(lvus))
        if isinstance(st, Done):
            return st.value
        if isinstance(st, Need):
            raise LiteralError(f"{self.name}: incomplete literal {lvus}, still needs {st.what}")
        raise LiteralError(f"{self.name}: {st.reason}")


def _show(value: Any) -> str:
    """A value for an error message, on one line and short (it may be a 4000-digit number)."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass
class BinaryInteger(Codec):
    """Sign-magnitude binary: a length symbol, a sign symbol, then the bits below the leading 1.

    ``length``: ``n + 1`` LVU where ``n`` is the bit count of ``|v|`` (``n = 0`` means 0, and
    nothing follows). ``sign`` (signed codecs, ``n > 0``): 1 LVU positive, 2 LVU negative.
    Then ``n - 1`` bit symbols, most significant first: 1 LVU for a 0 bit, 2 LVU for a 1 bit (the
    leading 1 is implicit). Example: 20 = 0b10100 -> [6, 1, 1, 2, 1, 1].
    """

    name: str
    max_bits: int = 16
    signed: bool = True
    kind = "binary"

    def _limit(self) -> int:
        return (1 << self.max_bits) - 1

    def check_value(self, value: Any) -> int:
        if not _is_int(value):
            raise LiteralError(f"{self.name} takes an integer, got {_show(value)}")
        if value < 0 and not self.signed:
            raise LiteralError(f"{self.name} takes a non-negative integer, got {_show(value)}")
        if abs(value) > self._limit():
            raise LiteralError(
                f"{self.name} holds at most {self.max_bits} bits (|v| <= {self._limit()}), "
                f"got {_show(value)}"
            )
        return value

    def encode(self, value: Any) -> list[int]:
        value = self.check_value(value)
        magnitude = abs(value)
        n = magnitude.bit_length()
        out = [n + 1]
        if n == 0:
            return out
        if self.signed:
            out.append(2 if value < 0 else 1)
        out.extend(2 if (magnitude >> i) & 1 else 1 for i in range(n - 2, -1, -1))
        return out

    def status(self, lvus: tuple[int, ...]) -> Status:
        if not lvus:
            return Need("the bit count", 1, self.max_bits + 1)
        n = lvus[0] - 1
        if n < 0 or n > self.max_bits:
            return Invalid(f"bit count {n} outside 0..{self.max_bits}")
        if n == 0:
            return Done(0) if len(lvus) == 1 else Invalid("too many symbols")
        pos = 1
        negative = False
        if self.signed:
            if len(lvus) == 1:
                return Need("the sign (1 +, 2 -)", 1, 2)
            if lvus[1] not in (1, 2):
                return Invalid(f"sign must be 1 or 2 LVU, got {lvus[1]}")
            negative = lvus[1] == 2
            pos = 2
        bits = lvus[pos:]
        for b in bits:
            if b not in (1, 2):
                return Invalid(f"a bit must be 1 or 2 LVU, got {b}")
        if len(bits) < n - 1:
            return Need(f"bit {len(bits) + 2} of {n}", 1, 2)
        if len(bits) > n - 1:
            return Invalid("too many symbols")
        magnitude = 1
        for b in bits:
            magnitude = (magnitude << 1) | (b - 1)
        return Done(-magnitude if negative else magnitude)

    def max_symbols(self) -> int:
        return self.max_bits + (1 if self.signed else 0)

    def describe(self) -> str:
        sign = "signed" if self.signed else "unsigned"
        return f"{sign} binary integer, up to {self.max_bits} bits"

    def sample_values(self) -> list[Any]:
        return [0, 1, 20, -7, self._limit()] if self.signed else [0, 1, 20, self._limit()]


@dataclass
class UnaryInteger(Codec):
    """One symbol of ``v - minimum + 1`` LVU: fast for small numbers (IntegerD, registers)."""

    name: str
    minimum: int = 0
    maximum: int = 30
    kind = "unary"

    def check_value(self, value: Any) -> int:
        if not _is_int(value):
            raise LiteralError(f"{self.name} takes an integer, got {_show(value)}")
        if not self.minimum <= value <= self.maximum:
            raise LiteralError(
                f"{self.name} takes {self.minimum}..{self.maximum}, got {_show(value)}"
            )
        return value

    def encode(self, value: Any) -> list[int]:
        return [self.check_value(value) - self.minimum + 1]

    def status(self, lvus: tuple[int, ...]) -> Status:
        if not lvus:
            return Need(f"a value {self.minimum}..{self.maximum}", 1,
                        self.maximum - self.minimum + 1)
        if len(lvus) > 1:
            return Invalid("too many symbols")
        value = lvus[0] - 1 + self.minimum
        if value > self.maximum:
            return Invalid(f"value {value} above the maximum {self.maximum}")
        return Done(value)

    def max_symbols(self) -> int:
        return 1

    def describe(self) -> str:
        return f"one symbol of (value - {self.minimum} + 1) LVU, {self.minimum}..{self.maximum}"

    def sample_values(self) -> list[Any]:
        return sorted({self.minimum, min(self.minimum + 2, self.maximum), self.maximum})


@dataclass
class Boolean(Codec):
    """One symbol: 1 LVU false, 2 LVU true."""

    name: str
    kind = "boolean"

    def check_value(self, value: Any) -> bool:
        if not isinstance(value, bool):
            raise LiteralError(f"{self.name} takes true or false, got {_show(value)}")
        return value

    def encode(self, value: Any) -> list[int]:
        return [2 if self.check_value(value) else 1]

    def status(self, lvus: tuple[int, ...]) -> Status:
        if not lvus:
            return Need("1 (false) or 2 (true)", 1, 2)
        if len(lvus) > 1:
            return Invalid("too many symbols")
        if lvus[0] not in (1, 2):
            return Invalid(f"a boolean is 1 or 2 LVU, got {lvus[0]}")
        return Done(lvus[0] == 2)

    def max_symbols(self) -> int:
        return 1

    def describe(self) -> str:
        return "one symbol: 1 LVU false, 2 LVU true"

    def sample_values(self) -> list[Any]:
        return [False, True]


@dataclass
class Vector(Codec):
    """A sequence of elements in another codec: fixed ``length``, or a count symbol first."""

    name: str
    element: Codec
    length: int | None = 3
    max_length: int = 8
    kind = "vector"

    def check_value(self, value: Any) -> list:
        if not isinstance(value, (list, tuple)):
            raise LiteralError(f"{self.name} takes a list like [90,0,0], got {_show(value)}")
        if self.length is not None and len(value) != self.length:
            raise LiteralError(
                f"{self.name} takes exactly {self.length} elements, got {len(value)}")
        if self.length is None and len(value) > self.max_length:
            raise LiteralError(f"{self.name} takes at most {self.max_length} elements")
        return [self.element.check_value(v) for v in value]

    def encode(self, value: Any) -> list[int]:
        items = self.check_value(value)
        out: list[int] = [] if self.length is not None else [len(items) + 1]
        for v in items:
            out.extend(self.element.encode(v))
        return out

    def status(self, lvus: tuple[int, ...]) -> Status:
        pos = 0
        count = self.length
        if count is None:
            if not lvus:
                return Need("the element count", 1, self.max_length + 1)
            count = lvus[0] - 1
            if count > self.max_length:
                return Invalid(f"{count} elements, more than {self.max_length}")
            pos = 1
        values: list[Any] = []
        rest = lvus[pos:]
        while len(values) < count:
            # find the shortest prefix of rest that completes one element
            for end in range(0, len(rest) + 1):
                st = self.element.status(tuple(rest[:end]))
                if isinstance(st, Done):
                    values.append(st.value)
                    rest = rest[end:]
                    break
                if isinstance(st, Invalid):
                    return Invalid(f"element {len(values) + 1}: {st.reason}")
                if end == len(rest):
                    return Need(f"element {len(values) + 1} of {count}: {st.what}", st.low,
                                st.high)
        if rest:
            return Invalid("too many symbols")
        return Done(values)

    def max_symbols(self) -> int:
        if self.length is not None:
            return self.length * self.element.max_symbols()
        return 1 + self.max_length * self.element.max_symbols()

    def describe(self) -> str:
        size = f"{self.length}" if self.length is not None else "a count symbol then"
        return f"vector of {size} elements, each {self.element.describe()}"

    def sample_values(self) -> list[Any]:
        samples = self.element.sample_values() or [0]
        n = self.length if self.length is not None else 2
        return [[samples[i % len(samples)] for i in range(n)]]


@dataclass
class String(Codec):
    """A count symbol, then each character as ``digits`` base-``base`` digits of its index.

    Characters come from ``alphabet``; the digit count is the fewest that index the whole
    alphabet. Letters are case-folded to lower case when the alphabet has no capitals.
    """

    name: str
    alphabet: str = "abcdefghijklmnopqrstuvwxyz0123456789 .-_"
    base: int = 7
    max_length: int = 16
    kind = "string"

    def __post_init__(self) -> None:
        digits = 1
        while self.base**digits < len(self.alphabet):
            digits += 1
        self.digits = digits

    def check_value(self, value: Any) -> str:
        if not isinstance(value, str):
            raise LiteralError(f"{self.name} takes a quoted string, got {_show(value)}")
        if not any(c.isupper() for c in self.alphabet):
            value = value.lower()
        bad = sorted({c for c in value if c not in self.alphabet})
        if bad:
            raise LiteralError(f"{self.name}: characters {''.join(bad)!r} are not in the alphabet")
        if len(value) > self.max_length:
            raise LiteralError(f"{self.name} holds at most {self.max_length} characters")
        return value

    def encode(self, value: Any) -> list[int]:
        text = self.check_value(value)
        out = [len(text) + 1]
        for ch in text:
            index = self.alphabet.index(ch)
            digits = []
            for _ in range(self.digits):
                digits.append(index % self.base)
                index //= self.base
            out.extend(d + 1 for d in reversed(digits))
        return out

    def status(self, lvus: tuple[int, ...]) -> Status:
        if not lvus:
            return Need("the character count", 1, self.max_length + 1)
        count = lvus[0] - 1
        if count > self.max_length:
            return Invalid(f"{count} characters, more than {self.max_length}")
        digits = lvus[1:]
        for d in digits:
            if not 1 <= d <= self.base:
                return Invalid(f"a digit is 1..{self.base} LVU, got {d}")
        if len(digits) > count * self.digits:
            return Invalid("too many symbols")
        if len(digits) < count * self.digits:
            return Need(f"character {len(digits) // self.digits + 1} of {count}", 1, self.base)
        chars = []
        for i in range(count):
            index = 0
            for d in digits[i * self.digits:(i + 1) * self.digits]:
                index = index * self.base + (d - 1)
            if index >= len(self.alphabet):
                return Invalid(f"character index {index} outside the alphabet")
            chars.append(self.alphabet[index])
        return Done("".join(chars))

    def max_symbols(self) -> int:
        return 1 + self.max_length * self.digits

    def describe(self) -> str:
        return (f"string: a count symbol, then {self.digits} base-{self.base} digits per character "
                f"of a {len(self.alphabet)}-character alphabet")

    def sample_values(self) -> list[Any]:
        return ["hello", ""]


CODEC_KINDS: dict[str, type[Codec]] = {
    c.kind: c for c in (BinaryInteger, UnaryInteger, Boolean, Vector, String)
}
