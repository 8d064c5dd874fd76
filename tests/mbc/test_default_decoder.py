"""The MBC modality's default decoder is the staged one; ``--decoder legacy`` runs the legacy
one (issue #28 item 1: kept runnable until the staged one has replaced it)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from vbc_mbc.config import DECODERS, DEFAULT_DECODER, DecoderConfigError
from vbc_mbc.decoder import MBCDecoder
from vbc_mbc.plugin import make_decoder
from vbc_mbc.senders import SenderCoordinator
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.cli import main
from vbc_core.plugins import get_plugin_manager


def test_the_factory_makes_the_staged_decoder_unless_told_legacy() -> None:
    assert DEFAULT_DECODER == "staged" and DECODERS == ("staged", "legacy")
    assert isinstance(make_decoder(), StagedDecoder)
    assert isinstance(make_decoder(search={"scale": 0.4}), StagedDecoder)
    assert isinstance(make_decoder(decoder="legacy"), MBCDecoder)
    assert isinstance(make_decoder(decoder="legacy", gate_k=3.0), MBCDecoder)
    assert isinstance(make_decoder(max_senders=2), SenderCoordinator)
    # each decoder takes its own parameters only: the other's is one error naming it
    with pytest.raises(DecoderConfigError, match="gate_k"):
        make_decoder(gate_k=3.0)
    with pytest.raises(DecoderConfigError, match="search"):
        make_decoder(decoder="legacy", search={"scale": 0.4})


def test_the_modality_s_factory_and_defaults_are_the_staged_decoder_s() -> None:
    spec = get_plugin_manager().modality("mbc")
    assert isinstance(spec.decoder(fps=30.0, width=640, height=480), StagedDecoder)
    assert spec.decoder_defaults == {**StagedConfig().to_dict(), "max_senders": 1}


def _decode(clip: Path, capsys, *extra: str) -> list[dict]:
    capsys.readouterr()
    assert main(["decode", "--modality", "mbc", str(clip), "--json", "--no-progress",
                 *extra]) == 0
    return [json.loads(x) for x in capsys.readouterr().out.splitlines()]


@pytest.mark.parametrize("options, decoder", [((), "staged"),
                                              (("--decoder", "legacy"), "legacy")])
def test_vbc_decode_reads_the_clip_with_the_chosen_decoder(halt_clip, capsys, options,
                                                           decoder) -> None:
    lines = _decode(halt_clip, capsys, *options)
    starts = [x for x in lines if x["event"] == "session_start"]
    # the staged decoder names itself in its session's facts; the legacy one names none
    assert len(starts) == 1 and starts[0]["info"].get("decoder", "legacy") == decoder
    assert [x["text"] for x in lines if x["event"] == "message"] == ["Atomic -> Halt"]


def test_a_legacy_config_without_decoder_legacy_is_one_line_saying_so(tmp_path, capsys
                                                                       ) -> None:
    cfg = tmp_path / "legacy.toml"
    cfg.write_text("[decoder]\ngate_k = 3.0\n", encoding="utf-8")
    capsys.readouterr()
    # refused before the video is opened (it need not exist)
    assert main(["decode", str(tmp_path / "none.mkv"), "--config", str(cfg)]) != 0
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1
    assert "gate_k" in err and "--decoder" in err and "legacy" in err
