"""Registers the motion modality (MBC) with vbc: encoder and decoder (its benchmark renders
clips with the simulator, so it lives in ``vbc_bench``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import CliOption, ModalitySpec

from .config import DECODERS, DEFAULT_DECODER, REMOVED, DecoderConfigError
from .encoder import Trajectory, encode
from .params import MotionParams
from .senders import SENDER_OPTIONS, coordinated_staged, sender_options
from .stages.config import StagedConfig


def encode_session(lvus: Sequence[Any], **options: Any) -> Trajectory:
    """The arm path of one session; ``options`` are :class:`MotionParams` fields."""
    return encode(list(lvus), MotionParams.from_mapping(options))


def window_xy(text: str) -> tuple[float, float]:
    """``"X,Y"`` -> (x, y) pixels (``--also-window``)."""
    x, y = (float(v) for v in text.split(","))
    return x, y


def make_decoder(fps: float | None = None, width: int | None = None, height: int | None = None,
                 decoder: str = DEFAULT_DECODER, **options: Any) -> Any:
    """A decoder of every sender in view (:class:`~vbc_mbc.senders.SenderCoordinator`, one
    decoder instance per sender, when ``max_senders`` > 1; else the decoder itself).
    ``decoder``: one of :data:`~vbc_mbc.config.DECODERS` (the staged pipeline; a removed
    one, :data:`~vbc_mbc.config.REMOVED`, is one error line saying so).
    ``options``: ``max_senders`` (:data:`~vbc_mbc.senders.SENDER_OPTIONS`) and
    :class:`~vbc_mbc.stages.config.StagedConfig` tables (``{"search": {...}, ...}``).
    Unknown ones: error.

    The stream's fps and frame size are accepted for the common factory signature; the decoder
    takes its timing from each frame's timestamp and its geometry from the frames themselves.
    """
    if isinstance(decoder, str) and decoder in REMOVED:
        raise DecoderConfigError(REMOVED[decoder], "decoder")
    if not isinstance(decoder, str) or decoder not in DECODERS:
        raise DecoderConfigError(f"unknown mbc decoder {str(decoder)[:30]!r} (expected one of "
                                 f"{', '.join(DECODERS)})", "decoder")
    from .stages.pipeline import StagedDecoder

    options = dict(options)
    mine = sender_options(options)
    staged = StagedConfig.from_mapping(options)
    if mine["max_senders"] == 1:  # one sender: the decoder itself (what the hybrid's uses)
        return StagedDecoder(staged)
    return coordinated_staged(staged, mine["max_senders"])


@hookimpl
def vbc_modalities() -> list[ModalitySpec]:
    return [
        ModalitySpec(
            name="mbc",
            description="motion-based communication: a robot arm traces arcs of a circle "
            "(one LVU = 5 cm of arc), decoded from dense optical flow",
            encoder=encode_session,
            decoder=make_decoder,
            # the decoder's parameters: the staged decoder's tables
            decoder_defaults={**StagedConfig().to_dict(),
                              **{k: r.default for k, r in SENDER_OPTIONS.items()}},
            default=True,  # vbc's first modality, the paper's: what runs without --modality
            cli_options=(
                CliOption("--waypoints", "write the TCP path (t,x,y)", ("encode",),
                          dest="waypoints", kind="output", metavar="OUT.csv"),
                CliOption("--decoder", "which MBC decoder reads the video: staged, the only "
                          "one (issue #28's staged pipeline; --config: its tables); the "
                          "legacy decoder was removed (docs/decoder.md)",
                          ("decode", "bench"),
                          dest="decoder", kind="decoder", metavar="NAME"),
                CliOption("--speed-scale", "the sender moves at F x the protocol's speeds "
                          "(moves take 1/F)", ("simulate",), dest="speed_scale", type=float,
                          metavar="F"),
                CliOption("--retime", "the arm's controller re-times every move (its own "
                          "speed and profile, longer rests at corners, servo lag), drawn from "
                          "the seed", ("simulate",), dest="retime", action="store_true"),
                CliOption("--retime-seed", "seed of the re-timing controller (implies "
                          "--retime; default: --seed)", ("simulate",), dest="retime_seed",
                          type=int, metavar="N"),
                CliOption("--max-senders", "read up to N senders in view at once (default "
                          "1: the single decoder)", ("decode",), dest="max_senders",
                          type=int, metavar="N"),
                CliOption("--also", "another sender in view, sending this session "
                          "(repeatable; its window, distance and start drawn from --seed)",
                          ("simulate",), dest="also", kind="session", metavar="MESSAGE",
                          action="append"),
                CliOption("--also-distance", "the distance of the next --also sender "
                          "(repeatable, in order)", ("simulate",), dest="also_distance",
                          type=float, metavar="M", action="append"),
                CliOption("--also-start", "the clip time its session starts (repeatable, in "
                          "order)", ("simulate",), dest="also_start", type=float,
                          metavar="S", action="append"),
                CliOption("--also-window", "its window centre in pixels (repeatable, in "
                          "order)", ("simulate",), dest="also_window", type=window_xy,
                          metavar="X,Y", action="append"),
            ),
            # session 26's bench: 54 of 3000 shifts wrong over the 260 clips (clean and two
            # lanes; docs/link.md)
            symbol_error_rate=0.018,
            answer_modality="lbc",  # the receiver answers on its LED
        )
    ]
