"""Registers the hybrid modality (motion + light at once) and the LED-on-arm simulator."""

from __future__ import annotations

from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import CliOption, ModalitySpec, ParallelSession, SimulatorSpec

from .decoder import DECODER_DEFAULTS, make_decoder
from .encoder import encode
from .simulate import render_session


def run_benchmark(**options: Any) -> dict:
    """Motion alone, light alone and hybrid in one run (see :func:`vbc_hybrid.bench.bench`)."""
    from .bench import bench

    return bench(**options)


@hookimpl
def vbc_modalities() -> list[ModalitySpec]:
    return [
        ModalitySpec(
            name="hybrid",
            description="motion and light at once: an arm tracing arcs with a blinking LED on "
            "its end effector (two channels, or one session cross-checked)",
            encoder=encode,
            decoder=make_decoder,
            decoder_defaults=dict(DECODER_DEFAULTS),
            bench=run_benchmark,
            cli_options=(CliOption("--lbc-message", "send this other session on the LED "
                                   "(default: the same one)", ("simulate",), dest="lbc_lvus",
                                   kind="session", metavar="MESSAGE"),),
            # the LED's session on its own channel, beside the arm's (same clock)
            parallel_session=ParallelSession("lbc_lvus", "lbc", "mbc", "lbc"),
        )
    ]


@hookimpl
def vbc_simulators() -> list[SimulatorSpec]:
    return [
        SimulatorSpec(
            name="camera-led",
            description="the camera simulator with an LED on the end effector (bloom, saturated "
            "core, integrated over the exposure); lbc: the arm holds still",
            modalities=["lbc", "hybrid"],
            render=render_session,
        )
    ]
