"""Registers the benchmarks of this package (hook ``vbc_benchmarks``)."""

from __future__ import annotations

from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import BenchmarkSpec


def run_mbc(**options: Any) -> dict:
    """The motion modality's Table-1 benchmark (see :func:`vbc_bench.mbc.run_bench`)."""
    from .mbc import run_bench

    return run_bench(**options)


@hookimpl
def vbc_benchmarks() -> list[BenchmarkSpec]:
    return [BenchmarkSpec(modality="mbc", description="the paper's Table 1 protocol on "
                          "simulated clips (13 messages x 1-5 m x light x distractors)",
                          run=run_mbc)]
