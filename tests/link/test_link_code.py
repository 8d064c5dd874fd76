"""The lightest fixed-length code the tag is sent in (vbc_core.link.code)."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vbc_core.link.code import LightestCode, auto_symbols


@given(bits=st.integers(1, 40), extra=st.integers(0, 6), data=st.data())
def test_every_value_round_trips(bits, extra, data):
    n = auto_symbols(bits) + extra - 3
    n = max(n, next(k for k in range(1, 64) if 8 ** k >= 2 ** bits))
    code = LightestCode(bits, n)
    value = data.draw(st.integers(0, code.size - 1))
    word = code.encode(value)
    assert len(word) == n and all(1 <= k <= 8 for k in word) and sum(word) <= code.max_sum
    assert code.decode(word) == value


def test_the_code_is_the_lightest_words_in_order():
    code = LightestCode(6, 4)
    words = [code.encode(v) for v in range(code.size)]
    every = sorted((sum(w), list(w)) for w in itertools.product(range(1, 9), repeat=4))
    assert [list(w) for _, w in every[:code.size]] == words
    assert code.mean_lvu() == sum(map(sum, words)) / code.size
    assert all(code.decode(list(w)) is None for _, w in every[code.size:])


@given(word=st.lists(st.integers(0, 12), min_size=0, max_size=12))
def test_anything_else_decodes_to_a_code_word_or_none(word):
    code = LightestCode(20, 9)
    value = code.decode(word)
    assert value is None or code.encode(value) == word


def test_too_short_a_code_is_refused():
    with pytest.raises(ValueError, match="cannot carry"):
        LightestCode(20, 6)
    with pytest.raises(ValueError, match="outside"):
        LightestCode(4, 2).encode(16)
