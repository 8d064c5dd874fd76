"""Registers the motion modality (MBC) with vbc: encoder, decoder, benchmark."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import ModalitySpec

from .config import MBCDecoderConfig
from .decoder import MBCDecoder
from .encoder import Trajectory, encode
from .params import MotionParams


def encode_session(lvus: Sequence[Any], **options: Any) -> Trajectory:
    """The arm path of one session; ``options`` are :class:`MotionParams` fields."""
    return encode(list(lvus), MotionParams.from_mapping(options))


def make_decoder(fps: float | None = None, width: int | None = None, height: int | None = None,
                 **options: Any) -> MBCDecoder:
    """A decoder; ``options`` are :class:`MBCDecoderConfig` fields (unknown ones: error).

    The stream's fps and frame size are accepted for the common factory signature; the decoder
    takes its timing from each frame's timestamp and its geometry from the frames themselves.
    """
    return MBCDecoder(MBCDecoderConfig.from_mapping(options))


def run_benchmark(config: dict[str, Any] | None = None, split: str = "dev",
                  **options: Any) -> dict:
    """The Table-1 benchmark on simulated clips (see :func:`vbc_mbc.bench.run_bench`):
    ``config`` holds decoder parameters (a ``--config`` TOML), ``split`` the scenes' split."""
    from .bench import run_bench

    return run_bench(config=config, split=split, **options)


@hookimpl
def vbc_modalities() -> list[ModalitySpec]:
    return [
        ModalitySpec(
            name="mbc",
            description="motion-based communication: a robot arm traces arcs of a circle "
            "(one LVU = 5 cm of arc), decoded from dense optical flow",
            encoder=encode_session,
            decoder=make_decoder,
            decoder_defaults=MBCDecoderConfig().to_dict(),
            bench=run_benchmark,
        )
    ]


@hookimpl
def vbc_tunables() -> list:
    """The decoder parameters ``vbc tune --modality mbc`` searches (see ``vbc_mbc.tuning``)."""
    from .tuning import tuning_spec

    return [tuning_spec()]
