"""Registers the benchmarks of this package (hook ``vbc_benchmarks``) and the motion
modality's tuning space (``vbc_tunables``: ``vbc tune`` scores configurations on this
benchmark's clips)."""

from __future__ import annotations

from typing import Any

from vbc_mbc.config import DEFAULT_DECODER

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import BenchmarkSpec


def run_mbc(config: dict[str, Any] | None = None, split: str = "dev",
            decoder: str = DEFAULT_DECODER, **options: Any) -> dict:
    """The motion modality's Table-1 benchmark (see :func:`vbc_bench.mbc.run_bench`):
    ``config`` holds decoder parameters (a ``--config`` TOML), ``split`` the scenes' split,
    ``decoder`` which MBC decoder runs (``--decoder staged``, the only one)."""
    from .mbc import run_bench

    return run_bench(config=config, split=split, decoder=decoder, **options)


@hookimpl
def vbc_benchmarks() -> list[BenchmarkSpec]:
    return [BenchmarkSpec(modality="mbc", description="the paper's Table 1 protocol on "
                          "simulated clips (13 messages x 1-5 m x light x distractors)",
                          run=run_mbc)]


@hookimpl
def vbc_tunables() -> list:
    """The decoder parameters ``vbc tune --modality mbc`` searches (see ``vbc_bench.tuning``)."""
    from .tuning import tuning_spec

    return [tuning_spec()]
