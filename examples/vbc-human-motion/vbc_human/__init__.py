"""vbc_human: the ``human`` modality, a person tracing the motion protocol's circle by hand.

A third-party vbc plugin (entry point group ``vbc``) built only on vbc's public API: the
human sender profile for the simulator (:mod:`vbc_human.profile`, :mod:`vbc_human.body`),
a decoder that measures symbols as the angle swept about the cross-calibrated centre
(:mod:`vbc_human.decoder`), a guide video that shows a person what to trace
(:mod:`vbc_human.guide`) and a benchmark (:mod:`vbc_human.bench`).
"""

from .body import HumanBody
from .decoder import HumanDecoder, HumanDecoderConfig
from .errors import HumanError
from .guide import render_guide
from .params import HUMAN_MOTION, human_motion
from .profile import HumanProfile, humanise

__all__ = [
    "HUMAN_MOTION", "HumanBody", "HumanDecoder", "HumanDecoderConfig", "HumanError",
    "HumanProfile", "human_motion", "humanise", "render_guide",
]
