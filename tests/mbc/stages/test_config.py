"""The staged decoder's nested configuration: one checked table per stage."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st
from vbc_mbc.config import DecoderConfigError
from vbc_mbc.stages.config import (
    BufferConfig,
    LookBackConfig,
    SearchConfig,
    StagedConfig,
    WindowConfig,
)

from vbc_core.params import ranges_of

STAGES = {"buffer": BufferConfig, "search": SearchConfig, "window": WindowConfig,
          "lookback": LookBackConfig}


def test_every_field_has_a_declared_range_and_a_default_inside_it():
    for cls in STAGES.values():
        ranges = ranges_of(cls)
        assert set(ranges) == {f.name for f in dataclasses.fields(cls)}
        cls()  # the defaults pass their own checks


def test_a_nested_mapping_builds_each_stage():
    cfg = StagedConfig.from_mapping({"search": {"scale": 0.25, "gate_k": 3},
                                     "window": {"corners": False}})
    assert cfg.search.scale == 0.25 and cfg.search.gate_k == 3.0
    assert isinstance(cfg.search.gate_k, float)
    assert cfg.window.corners is False
    assert cfg.buffer == BufferConfig() and cfg.lookback == LookBackConfig()
    assert StagedConfig.from_mapping(cfg.to_dict()) == cfg


@pytest.mark.parametrize("mapping, key", [
    ({"serach": {}}, "serach"),
    ({"search": {"scael": 1}}, "scael"),
    ({"search": {"scale": 2.0}}, "scale"),
    ({"window": {"corners": "yes"}}, "corners"),
    ({"window": 3}, "window"),
    ({"search": {"cross_min_d": 50.0, "cross_max_d": 10.0}}, "cross_min_d"),
])
def test_a_bad_key_or_value_is_one_error_naming_it(mapping, key):
    with pytest.raises(DecoderConfigError) as err:
        StagedConfig.from_mapping(mapping)
    assert err.value.key == key and "\n" not in str(err.value)


@given(seconds=st.floats(1.0, 60.0), fps=st.floats(1.0, 240.0))
def test_the_buffer_capacity_follows_its_seconds_and_rate(seconds, fps):
    cap = BufferConfig(seconds=seconds, max_fps=fps).capacity
    assert cap >= 2 and abs(cap - seconds * fps) <= 1.0 + 1e-9 or cap == 2
