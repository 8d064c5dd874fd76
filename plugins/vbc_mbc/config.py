"""The MBC decoder's configuration error, and the decoders ``--decoder`` names.

The staged decoder's parameters are :class:`~vbc_mbc.stages.config.StagedConfig`'s nested
tables; every field is declared with its type and range (:func:`vbc_core.params.param`), and
a ``--config`` table with an unknown key, a wrong type, a non-finite number or a value out of
range is a :class:`DecoderConfigError` naming the key.
"""

from __future__ import annotations

from vbc_core.params import ParamError

#: The MBC decoders ``--decoder`` names: the staged pipeline (``vbc_mbc.stages``) only. The
#: legacy decoder it replaced (issue #28) was removed (docs/decoder.md); ``--decoder legacy``
#: is one error line naming the staged decoder (:data:`REMOVED`).
DECODERS: tuple[str, ...] = ("staged",)
DEFAULT_DECODER = DECODERS[0]
#: Decoders that were removed, each with the line that says so.
REMOVED: dict[str, str] = {
    "legacy": "the legacy MBC decoder was removed (docs/decoder.md): the staged decoder (the "
              "default, --decoder staged) reads every clip; its --config takes the staged "
              "tables ([search], [window], ..., docs/decoder-staged.md)",
}


class DecoderConfigError(ParamError):
    """A decoder parameter is unknown, of the wrong type or out of range (names the key)."""
