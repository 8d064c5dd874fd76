"""The staged decoder's nested configuration: one checked table per stage."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vbc_mbc.config import DecoderConfigError
from vbc_mbc.stages.calibration import CalibrationConfig
from vbc_mbc.stages.config import (
    BufferConfig,
    LookBackConfig,
    SearchConfig,
    StagedConfig,
    WindowConfig,
)
from vbc_mbc.stages.reader import ReaderConfig

from vbc_core.params import ParamError, ranges_of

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


# -- every table, valid and out of range (hypothesis) ------------------------------------

#: (table path in the TOML, its dataclass); the calibration's table is nested in the reader's.
TABLES = [(("buffer",), BufferConfig), (("search",), SearchConfig), (("window",), WindowConfig),
          (("lookback",), LookBackConfig), (("reader",), ReaderConfig),
          (("reader", "calibration"), CalibrationConfig)]


def _value(rng, draw):
    """A value inside ``rng`` (its ``off`` value too, sometimes)."""
    if rng.kind is bool:
        return draw(st.booleans())
    if rng.kind is str:
        return draw(st.sampled_from(rng.choices))
    if rng.off is not None and draw(st.booleans()):
        return rng.kind(rng.off)
    if rng.kind is int:
        return draw(st.integers(int(rng.lo) + rng.lo_open, int(rng.hi) - rng.hi_open))
    return draw(st.floats(rng.lo, rng.hi, exclude_min=rng.lo_open, exclude_max=rng.hi_open,
                          allow_nan=False))


def _nest(path, table):
    out = table
    for name in reversed(path):
        out = {name: out}
    return out


def _get(cfg, path):
    for name in path:
        cfg = getattr(cfg, name)
    return cfg


@st.composite
def valid_tables(draw):
    path, cls = draw(st.sampled_from(TABLES))
    ranges = ranges_of(cls)
    keys = draw(st.lists(st.sampled_from(sorted(ranges)), unique=True, max_size=6))
    return path, cls, {k: _value(ranges[k], draw) for k in keys}


def _cross_field_rule(path, table) -> bool:
    """Whether ``table`` breaks a rule between two parameters (checked after the ranges)."""
    if path == ("search",):
        c = {**dataclasses.asdict(SearchConfig()), **table}
        return (c["cross_min_d"] > c["cross_max_d"]
                or c["probe_min_d"] > c["cross_min_d"]
                or c["in_place_min_path"] > c["in_place_max_path"])
    if path == ("reader",):
        c = {**dataclasses.asdict(ReaderConfig()), **table}
        return not c["lead_out_r"] < c["circle_lo"] < c["extreme_lo"]
    return False


@settings(max_examples=60, deadline=None)
@given(valid_tables())
def test_property_a_valid_table_loads_and_round_trips(drawn):
    path, cls, table = drawn
    if _cross_field_rule(path, table):
        with pytest.raises(ParamError):
            StagedConfig.from_mapping(_nest(path, table))
        return
    cfg = StagedConfig.from_mapping(_nest(path, table))
    got = _get(cfg, path)
    for k, v in table.items():
        assert getattr(got, k) == v and type(getattr(got, k)) is type(v)
    assert StagedConfig.from_mapping(cfg.to_dict()) == cfg


@st.composite
def out_of_range(draw):
    path, cls = draw(st.sampled_from(TABLES))
    ranges = {k: r for k, r in ranges_of(cls).items() if r.kind in (int, float)}
    key = draw(st.sampled_from(sorted(ranges)))
    rng = ranges[key]
    span = max(1.0, float(rng.hi) - float(rng.lo))
    above = draw(st.booleans())
    step = draw(st.floats(0.01, 10.0)) * span
    if rng.kind is int:
        step = max(1, int(step))
    value = rng.hi + step if above else rng.lo - step
    if rng.off is not None and value == rng.off:
        value = rng.hi + step
    bad = draw(st.sampled_from([value, float("nan"), float("inf")])) if rng.kind is float \
        else value
    return path, key, bad


@settings(max_examples=60, deadline=None)
@given(out_of_range())
def test_property_an_out_of_range_value_is_refused_naming_its_key(drawn):
    path, key, value = drawn
    with pytest.raises(ParamError) as err:
        StagedConfig.from_mapping(_nest(path, {key: value}))
    assert err.value.key == key and key in str(err.value) and "\n" not in str(err.value)
