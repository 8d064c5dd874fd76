"""Registers the light modality (LBC): LVU -> LED schedule, frames -> LVU events, benchmark."""

from __future__ import annotations

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import CliOption, ModalitySpec

from .bench import bench
from .decoder import DECODER_DEFAULTS, make_decoder
from .encoder import encode
from .params import LedParams


def decoder_defaults() -> dict:
    """Everything a ``--config`` TOML may set for LBC decoding: LED timing/colour + detection."""
    out = LedParams().to_dict()
    out.pop("lead_in")
    out.pop("tail")
    out.update(DECODER_DEFAULTS)
    return out


@hookimpl
def vbc_modalities() -> list[ModalitySpec]:
    return [
        ModalitySpec(
            name="lbc",
            description="light: bursts of LED pulses (LVU = pulses), IPI between symbols",
            encoder=encode,
            decoder=make_decoder,
            decoder_defaults=decoder_defaults(),
            bench=bench,
            cli_options=(CliOption("--led-schedule", "write the LED schedule (t,on)",
                                   ("encode",), dest="led_schedule", kind="output",
                                   metavar="OUT.csv"),
                         CliOption("--scene-seed", "bench: also run the plan on the scenes of "
                                   "this seed of the split (repeatable; 0 = the default scenes,"
                                   " dev seeds below the validation base)", ("bench",),
                                   dest="scene_seeds", kind="decoder", metavar="S", type=int,
                                   action="append")),
            symbol_error_rate=0.0008,  # the bench's 99.92 % symbol accuracy (docs/link.md)
        )
    ]
