"""The lightest fixed-length code: ``2^bits`` values as ``n`` symbols of 1..``max_lvu`` LVU.

Pure code (no I/O). A symbol of ``k`` LVU costs its modality a fixed overhead plus a time
proportional to ``k`` (an arc of ``k`` LVU, a burst of ``k`` pulses), so among all sequences of
``n`` symbols the cheapest ones are those of the smallest LVU sum. This code maps the values
``0 .. 2^bits - 1`` one-to-one onto the ``2^bits`` sequences of ``n`` symbols with the smallest
sums (ordered by sum, then lexicographically): it minimises both the mean and the longest
airtime of a uniformly distributed value, such as a MAC tag, among fixed-length codes of ``n``
symbols. Fixed length keeps the frame self-delimiting (the receiver knows where the messages
start). A sequence outside the code (a sum above the code's largest, a symbol above
``max_lvu``, the wrong length) decodes to None. docs/link.md has the measured costs and the
bound against which this code is compared.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache

#: the largest symbol the code uses: longer symbols cost more than they carry here
MAX_LVU = 8
#: the per-symbol overhead, in LVU, under which ``auto_symbols`` picks the length: between
#: the arm's 0.74 LVU (0.245 s against 0.333 s per LVU) and the LED's 1.5 (0.3 s against 0.2 s)
AUTO_OVERHEAD_LVU = 1.0


@lru_cache(maxsize=64)
def _counts(n: int, max_lvu: int) -> tuple[tuple[int, ...], ...]:
    """``c[i][s]``: how many sequences of ``i`` symbols in 1..max_lvu sum to ``s``."""
    top = n * max_lvu
    rows = [tuple([1] + [0] * top)]
    for _ in range(n):
        prev = rows[-1]
        rows.append(tuple(sum(prev[s - k] for k in range(1, max_lvu + 1) if s - k >= 0)
                          for s in range(top + 1)))
    return tuple(rows)


@dataclass(frozen=True)
class LightestCode:
    bits: int
    symbols: int
    max_lvu: int = MAX_LVU
    _table: tuple[tuple[int, ...], ...] = field(init=False, repr=False, compare=False)
    #: the largest LVU sum of a code word
    max_sum: int = field(init=False, compare=False)

    def __post_init__(self) -> None:
        if self.bits < 1 or self.symbols < 1 or self.max_lvu < 2:
            raise ValueError(f"a code needs bits, symbols >= 1 and max_lvu >= 2, got "
                             f"{self.bits}, {self.symbols}, {self.max_lvu}")
        if self.max_lvu ** self.symbols < 2 ** self.bits:
            raise ValueError(f"{self.symbols} symbols of 1..{self.max_lvu} LVU cannot carry "
                             f"{self.bits} bits")
        table = _counts(self.symbols, self.max_lvu)
        total, s = 0, self.symbols
        while total + table[self.symbols][s] < self.size:
            total += table[self.symbols][s]
            s += 1
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "max_sum", s)

    @property
    def size(self) -> int:
        return 2 ** self.bits

    def encode(self, value: int) -> list[int]:
        """The code word (LVU symbols) of ``value`` in ``0 .. 2^bits - 1``."""
        if not 0 <= value < self.size:
            raise ValueError(f"value {value} is outside 0..2^{self.bits}-1")
        c, n = self._table, self.symbols
        s = n
        while value >= c[n][s]:
            value -= c[n][s]
            s += 1
        out = []
        for pos in range(n):
            rest = c[n - pos - 1]
            for k in range(1, self.max_lvu + 1):
                here = rest[s - k] if s - k >= 0 else 0
                if value < here:
                    out.append(k)
                    s -= k
                    break
                value -= here
        return out

    def decode(self, lvus: Sequence[int]) -> int | None:
        """The value of a code word, or None when ``lvus`` is not one."""
        n = self.symbols
        if len(lvus) != n or any(not 1 <= k <= self.max_lvu for k in lvus):
            return None
        s = sum(lvus)
        if s > self.max_sum:
            return None
        c = self._table
        value = sum(c[n][t] for t in range(n, s))
        for pos, k in enumerate(lvus):
            rest = c[n - pos - 1]
            value += sum(rest[s - j] for j in range(1, k) if s - j >= 0)
            s -= k
        return value if value < self.size else None

    def mean_lvu(self) -> float:
        """The mean LVU sum of a code word over uniformly distributed values."""
        c, n = self._table[self.symbols], self.symbols
        left, total = self.size, 0
        for s in range(n, self.max_sum + 1):
            take = min(c[s], left)
            total += take * s
            left -= take
        return total / self.size


@lru_cache(maxsize=64)
def auto_symbols(bits: int, max_lvu: int = MAX_LVU,
                 overhead_lvu: float = AUTO_OVERHEAD_LVU) -> int:
    """The code length whose mean cost ``overhead_lvu * n + mean LVU sum`` is least."""
    best: tuple[float, int] | None = None
    n = 1
    while max_lvu ** n < 2 ** bits:
        n += 1
    for symbols in range(n, n + 2 * bits + 2):
        cost = overhead_lvu * symbols + LightestCode(bits, symbols, max_lvu).mean_lvu()
        if best is not None and cost > best[0]:
            break
        if best is None or cost < best[0]:
            best = (cost, symbols)
    assert best is not None
    return best[1]
