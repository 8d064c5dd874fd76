"""The benchmark splits: dev and validation share no message and no scene seed."""

from __future__ import annotations

import pytest
from vbc_mbc.bench import DISTANCES, clip_specs

from vbc_core.bench_messages import (
    SPLITS,
    VALIDATION_SEED_BASE,
    SplitError,
    bench_messages,
    split_seed,
)
from vbc_core.grammar_files import resolve_grammar


@pytest.mark.parametrize("grammar", ["default", "phase1", "examples/grammars/underwater.toml"])
def test_splits_share_no_message(grammar):
    g = resolve_grammar(grammar)
    dev, val = (bench_messages(g, s) for s in SPLITS)
    assert dev and val
    assert not {t for *_, t in dev} & {t for *_, t in val}
    assert not {n for n, *_ in dev} & {n for n, *_ in val}


def test_mbc_splits_share_no_scene_seed(default_grammar):
    specs = {s: clip_specs(bench_messages(default_grammar, s), DISTANCES, split_seed(s))
             for s in SPLITS}
    dev, val = ({c["seed"] for c in specs[s]} for s in SPLITS)
    assert len(dev) == len(specs["dev"]) == 260 and len(val) == 260
    assert max(dev) < VALIDATION_SEED_BASE <= min(val)
    # dev is the benchmark as it always was: seed + 1000 * message index + clip number
    assert specs["dev"][0]["seed"] == 1 and specs["dev"][20]["seed"] == 1021


def test_unknown_split_is_an_error(default_grammar):
    with pytest.raises(SplitError, match="unknown split 'test'"):
        bench_messages(default_grammar, "test")
