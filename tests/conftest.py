"""Shared fixtures: the shipped grammars, loaded once per session."""

from __future__ import annotations

import pytest

from vbc_core.grammar_files import resolve_grammar


@pytest.fixture(scope="session")
def default_grammar():
    return resolve_grammar("default")


@pytest.fixture(scope="session")
def phase1_grammar():
    return resolve_grammar("phase1")
