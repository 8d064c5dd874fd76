"""Shared link-layer fixtures: a fixed key and the default grammar's sessions."""

from __future__ import annotations

import pytest

from vbc_core.grammar import encode_session, lvus_of, parse_session
from vbc_core.link import LinkKey

TEXTS = ["Atomic -> Halt", "Manipulation -> Handling -> Tool -> Nearest", "Atomic -> Yes",
         "Movement -> TCPMovement -> Self -> Integer -> 20", "Manipulation -> Activate -> HeldS"]


@pytest.fixture(scope="session")
def key() -> LinkKey:
    return LinkKey(bytes(range(32)), "arm1")


@pytest.fixture(scope="session")
def sessions(default_grammar) -> list[list[int]]:
    return [lvus_of(encode_session(default_grammar, parse_session(default_grammar, t)))
            for t in TEXTS]
