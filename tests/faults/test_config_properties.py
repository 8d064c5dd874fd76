"""Every modality's ``--config`` loader, fed random tables: a valid decoder or one clean error.

The tables are what a TOML file can hold: keys from the modality's real parameter set (and a
few unknown ones), values of any type, nan, inf, huge, negative, strings, lists and nested
tables. The loader is the factory the CLI calls (``ModalitySpec.decoder``). The only
acceptable failure is a :class:`vbc_core.params.ParamError`: one line that names the key.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vbc_core.params import ParamError, Range, ranges_of
from vbc_core.plugins import get_plugin_manager

#: The modalities' decoders.
MODALITIES = ("mbc", "lbc", "hybrid")


def _factory(modality: str):
    """The decoder factory the CLI calls for ``modality``."""
    return get_plugin_manager().modality(modality).decoder


def _stages() -> dict:
    """The staged MBC decoder's tables (its ``--config``'s), each stage's dataclass."""
    from vbc_mbc.stages.config import StagedConfig

    return {f.name: type(getattr(StagedConfig(), f.name)) for f in dataclasses.fields(StagedConfig)}

#: Values of every type TOML can give, and the kinds of number that broke the decoders.
NASTY = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(min_value=-(10**400), max_value=10**400),
    st.sampled_from([0, -1, 1, 2**63, 10**18, -(10**9)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 1e308, 5e-324]),
    st.text(max_size=8),
    st.sampled_from(["bright", "", "dis", "peak", "red", "auto", "1", "nan"]),
    st.lists(st.integers(min_value=-5, max_value=300), max_size=3),
    st.lists(st.lists(st.integers(min_value=-5, max_value=300), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _valid_values(rng: Range) -> st.SearchStrategy:
    """Values inside (or on the edges of) a declared range."""
    if rng.kind is bool:
        return st.booleans()
    if rng.kind is str:
        return st.sampled_from(rng.choices)
    assert rng.lo is not None and rng.hi is not None
    edges = [v for v, open_end in ((rng.lo, rng.lo_open), (rng.hi, rng.hi_open),
                                   (rng.default, False), (rng.off, False))
             if v is not None and not open_end]
    if rng.kind is int:
        inner = st.integers(min_value=int(rng.lo), max_value=int(rng.hi))
    else:
        inner = st.floats(min_value=rng.lo, max_value=rng.hi, allow_nan=False,
                          exclude_min=rng.lo_open, exclude_max=rng.hi_open)
    return st.one_of(st.sampled_from(edges), inner)


def _field_set(modality: str) -> dict[str, Range | None]:
    """Every key ``--config`` accepts for ``modality``: its Range where one is declared."""
    from vbc_hybrid.decoder import DECODER_FIELDS as HYBRID
    from vbc_lbc.decoder import DECODER_FIELDS as LBC
    from vbc_lbc.params import LedParams
    from vbc_mbc.senders import SENDER_OPTIONS

    spec = get_plugin_manager().modality(modality)
    declared = {"mbc": dict(SENDER_OPTIONS),  # and the stages' tables (no Range of their own)
                "lbc": {**ranges_of(LedParams), **LBC},
                "hybrid": dict(HYBRID)}[modality]
    return {k: declared.get(k) for k in spec.decoder_defaults}


def _stage_table(kind) -> st.SearchStrategy:
    """A staged decoder's table: some of its stage's keys (and a few unknown ones), each
    a value in its range or a nasty one."""
    fields = ranges_of(kind)
    known = st.sampled_from(sorted(fields)).flatmap(
        lambda k: st.tuples(st.just(k), st.one_of(NASTY, _valid_values(fields[k]))))
    unknown = st.tuples(st.sampled_from(["gate_kk", "scale_", ""]), NASTY)
    return st.lists(st.one_of(known, known, known, unknown), max_size=4).map(dict)


def _tables(modality: str, depth: int = 0) -> st.SearchStrategy:
    fields = _field_set(modality)
    keys = sorted(fields)

    def value_for(key: str) -> st.SearchStrategy:
        rng = fields[key]
        options = [NASTY]
        if rng is not None:
            options.append(_valid_values(rng))
        if modality == "hybrid" and key in ("mbc", "lbc") and depth == 0:
            # the channels' own tables (the motion channel's: the staged decoder's)
            options.append(_tables(key, depth + 1))
        if modality == "mbc" and key in _stages():
            options += [_stage_table(_stages()[key])] * 3
        return st.one_of(*options)

    known = st.sampled_from(keys).flatmap(lambda k: st.tuples(st.just(k), value_for(k)))
    unknown = st.tuples(st.sampled_from(["gate_kk", "v_max", "Pulse", "decoder", ""]), NASTY)
    pairs = st.lists(st.one_of(known, known, known, unknown), max_size=6)
    return pairs.map(dict)


def _check(modality: str, table: dict) -> None:
    factory = _factory(modality)
    try:
        decoder = factory(**table)
    except ParamError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        assert len(message) < 400, message
        nested = set()  # the keys of its tables (the hybrid's channels, the staged stages)
        subs = [sub for sub in table.values() if isinstance(sub, dict)]
        while subs:
            sub = subs.pop()
            nested |= set(sub)
            subs += [v for v in sub.values() if isinstance(v, dict)]
        assert isinstance(exc.key, str), message
        assert exc.key in table or exc.key in nested or exc.key in ("mbc", "lbc"), (exc.key, table)
        assert exc.key in message, message
    else:
        assert decoder is not None


@pytest.mark.parametrize("modality", MODALITIES)
def test_random_tables_give_a_decoder_or_one_clean_error(modality):
    @settings(max_examples=150, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(_tables(modality))
    def check(table):
        _check(modality, table)

    check()


@pytest.mark.parametrize("modality", MODALITIES)
def test_every_declared_value_in_range_is_accepted(modality):
    """The ranges are true: any one value inside a declared range alone gives a decoder."""
    fields = {k: r for k, r in _field_set(modality).items() if r is not None}

    @settings(max_examples=150, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(st.sampled_from(sorted(fields)).flatmap(
        lambda k: st.tuples(st.just(k), _valid_values(fields[k]))))
    def check(pair):
        key, value = pair
        factory = _factory(modality)
        try:
            factory(**{key: value})
        except ParamError as exc:
            # only the few cross-field rules may refuse a lone in-range value
            assert exc.key in {"cross_min_d", "in_place_min_path", "ipi", "tc_pulse",
                               "lost_after", "fft_min_hz"}, str(exc)

    check()


def test_the_issue_cases_name_their_key():
    """The values issue 30 found: each refused, naming the key (and nothing decodes silently)."""
    cases = [("mbc", {"search": {"crop_pad": 0}}), ("mbc", {"window": {"margin": -1}}),
             ("mbc", {"search": {"finest_scale": -3}}), ("mbc", {"search": {"gate_k": math.nan}}),
             ("mbc", {"search": {"pre_blur": math.inf}}),
             ("mbc", {"window": {"margin": math.nan}}), ("mbc", {"buffer": {"seconds": 0}}),
             ("lbc", {"v_min": "bright"}), ("hybrid", {"lbc": {"v_min": "bright"}}),
             ("hybrid", {"mbc": {"search": {"gate_k": math.nan}}}), ("hybrid", {"mbc": 5})]
    for modality, table in cases:
        factory = _factory(modality)
        with pytest.raises(ParamError) as info:
            factory(**table)
        named, inner = next(iter(table.items()))
        while isinstance(inner, dict):  # the innermost key names the value
            named, inner = next(iter(inner.items()))
        assert info.value.key == named and named in str(info.value), str(info.value)


def test_ranges_are_public_and_complete():
    """Every MBC, LBC and hybrid parameter but the nested tables and hues has a Range (the
    tuner's search space); each default lies in its own range."""
    for modality in MODALITIES:
        fields = _field_set(modality)
        missing = sorted(k for k, r in fields.items() if r is None)
        assert missing == ({"hybrid": ["lbc", "mbc"], "lbc": ["hues"],
                            "mbc": sorted(_stages())}.get(modality, [])), missing
        for key, rng in fields.items():
            if rng is not None:
                assert rng.check(key, rng.default) == rng.default
                if rng.kind in (int, float):
                    assert math.isfinite(rng.lo) and math.isfinite(rng.hi)
    for kind in _stages().values():  # the staged MBC decoder's tables, field by field
        for key, rng in ranges_of(kind).items():
            assert rng.check(key, rng.default) == rng.default


def _sim_fields() -> dict[str, Range | None]:

    from vbc_sim.render import SCENE_OPTIONS, SimParams

    declared = {**ranges_of(SimParams), **SCENE_OPTIONS}
    objects = {"sender", "effector_drawers"}  # Python objects, not settable from a file
    names = {f.name for f in dataclasses.fields(SimParams)} - objects
    return {k: declared.get(k) for k in sorted(names | set(SCENE_OPTIONS))}


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(
    st.sampled_from(sorted(_sim_fields())).flatmap(
        lambda k: st.tuples(st.just(k), st.one_of(
            NASTY, _valid_values(_sim_fields()[k]) if _sim_fields()[k] else NASTY))),
    st.tuples(st.sampled_from(["distanse", "fps_"]), NASTY)), max_size=6).map(dict))
def test_random_simulator_options_are_checked_or_refused_naming_the_key(table):
    """The simulator's options (``vbc simulate`` flags and ``SimParams``), checked before any
    frame is drawn by :func:`vbc_sim.render.check_options`."""
    from vbc_sim.render import check_options

    try:
        scene, params = check_options(**table)
    except ParamError as exc:
        message = str(exc)
        assert "\n" not in message and exc.key in table and exc.key in message, message
    else:
        for key, value in table.items():
            got = scene[key] if key in scene else getattr(params, key)
            assert got == value or (value is not None and got == tuple(value)), key
