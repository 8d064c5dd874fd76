"""Registers the ``human`` modality and its simulator with vbc (entry point group ``vbc``).

Only public API: ``vbc_core.hookspecs.hookimpl``, the spec dataclasses of
``vbc_core.interfaces``, and the public modules of the built-in ``vbc_mbc`` / ``vbc_sim``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from vbc_mbc.encoder import Trajectory, encode

from vbc_core.hookspecs import hookimpl
from vbc_core.interfaces import ModalitySpec, SimulatorSpec

from .decoder import HumanDecoderConfig, make_decoder
from .params import human_motion
from .simulate import render_session


def encode_session(lvus: Sequence[Any], **options: Any) -> Trajectory:
    """The ideal path a person is guided along; ``options`` are ``MotionParams`` fields.

    The simulator's human profile perturbs it (seeded); the guide video shows it.
    """
    return encode(list(lvus), human_motion(options))


def run_benchmark(**options: Any) -> dict:
    """Message accuracy at 1-5 m on simulated human senders (:func:`vbc_human.bench.run`)."""
    from .bench import run

    return run(**options)


@hookimpl
def vbc_modalities() -> list[ModalitySpec]:
    return [
        ModalitySpec(
            name="human",
            description="a person traces the motion protocol's circle holding an orange "
            "marker; symbols are measured as the angle swept about the cross's centre",
            encoder=encode_session,
            decoder=make_decoder,
            decoder_defaults=HumanDecoderConfig().to_dict(),
            bench=run_benchmark,
        )
    ]


@hookimpl
def vbc_simulators() -> list[SimulatorSpec]:
    return [
        SimulatorSpec(
            name="human-camera",
            description="the C270-like webcam simulator watching a person (irregular speed, "
            "wobble, pauses, tremor, a moving body) trace the session",
            modalities=["human"],
            render=render_session,
        )
    ]
