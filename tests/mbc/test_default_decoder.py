"""The MBC modality's decoder is the staged one; the legacy decoder it replaced (issue #28
item 1) was removed in session 34, and asking for it is one line naming the staged one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from vbc_mbc.config import DECODERS, DEFAULT_DECODER, DecoderConfigError
from vbc_mbc.plugin import make_decoder
from vbc_mbc.senders import SenderCoordinator
from vbc_mbc.stages.config import StagedConfig
from vbc_mbc.stages.pipeline import StagedDecoder

from vbc_core.cli import main
from vbc_core.params import ParamError
from vbc_core.plugins import get_plugin_manager


def test_the_factory_makes_the_staged_decoder() -> None:
    assert DEFAULT_DECODER == "staged" and DECODERS == ("staged",)
    assert isinstance(make_decoder(), StagedDecoder)
    assert isinstance(make_decoder(decoder="staged", search={"scale": 0.4}), StagedDecoder)
    assert isinstance(make_decoder(max_senders=2), SenderCoordinator)
    # a flat key of the removed decoder is one error naming it
    with pytest.raises(DecoderConfigError, match="gate_k"):
        make_decoder(gate_k=3.0)
    with pytest.raises(DecoderConfigError, match="removed.*staged"):
        make_decoder(decoder="legacy")
    with pytest.raises(DecoderConfigError, match="unknown mbc decoder"):
        make_decoder(decoder="fancy")


def test_the_modality_s_factory_and_defaults_are_the_staged_decoder_s() -> None:
    spec = get_plugin_manager().modality("mbc")
    assert isinstance(spec.decoder(fps=30.0, width=640, height=480), StagedDecoder)
    assert spec.decoder_defaults == {**StagedConfig().to_dict(), "max_senders": 1}


def _decode(clip: Path, capsys, *extra: str) -> tuple[int, list[dict], str]:
    capsys.readouterr()
    rc = main(["decode", "--modality", "mbc", str(clip), "--json", "--no-progress", *extra])
    out, err = capsys.readouterr()
    return rc, [json.loads(x) for x in out.splitlines()], err


@pytest.mark.parametrize("options", [(), ("--decoder", "staged")])
def test_vbc_decode_reads_the_clip_with_the_staged_decoder(halt_clip, capsys, options) -> None:
    rc, lines, _ = _decode(halt_clip, capsys, *options)
    assert rc == 0
    starts = [x for x in lines if x["event"] == "session_start"]
    assert len(starts) == 1 and starts[0]["info"].get("decoder") == "staged"
    assert [x["text"] for x in lines if x["event"] == "message"] == ["Atomic -> Halt"]


def test_decoder_legacy_is_one_line_naming_the_staged_decoder(halt_clip, capsys) -> None:
    rc, lines, err = _decode(halt_clip, capsys, "--decoder", "legacy")
    assert rc != 0 and lines == [] and len(err.splitlines()) == 1
    assert "legacy" in err and "removed (docs/decoder.md)" in err and "staged" in err


@pytest.mark.parametrize("command", ["decode", "bench"])
def test_a_legacy_config_is_one_line_naming_the_key(tmp_path, capsys, command) -> None:
    cfg = tmp_path / "legacy.toml"
    cfg.write_text("[decoder]\ngate_k = 3.0\n", encoding="utf-8")
    capsys.readouterr()
    # refused before the video is opened (it need not exist) or any clip rendered: a usage
    # error, as a wrong type is (docs/decoder-staged.md)
    args = [str(tmp_path / "none.mkv")] if command == "decode" else []
    assert main([command, *args, "--config", str(cfg)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "gate_k" in err
    assert f"config {cfg}: unknown decoder parameter(s) gate_k" in err
    # there is no other decoder whose parameters these could be
    assert "another decoder" not in err


def test_vbc_bench_says_a_bad_config_value_as_vbc_decode_does(tmp_path, capsys) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[search]\ngate_k = nan\n", encoding="utf-8")
    capsys.readouterr()
    assert main(["bench", "--modality", "mbc", "--config", str(cfg)]) == 2  # before any clip
    out, err = capsys.readouterr()
    assert out == "" and err.splitlines() == [
        f"vbc: error: config {cfg}: staged search parameter gate_k must be a number in "
        "[0, 20], got nan"]


def test_the_benchmark_takes_a_decode_config_s_sender_options(caplog) -> None:
    from vbc_bench.mbc import BenchError, run_bench

    # max_senders (a vbc decode option) is checked and said unused, the tables are read:
    # with no message to render the run stops right after the config
    with pytest.raises(BenchError, match="at least one message"):
        run_bench(config={"max_senders": 2, "search": {"gate_k": 3.0}}, messages=[])
    assert "does not use max_senders = 2" in caplog.text
    with pytest.raises(ParamError, match="max_senders"):  # a bad one: one line naming it
        run_bench(config={"max_senders": 0}, messages=[])


def test_several_senders_ask_for_grey_frames_as_one_decoder_does() -> None:
    # vbc decode asks its source for grey frames (the luma plane) when the decoder takes them
    spec = get_plugin_manager().modality("mbc")
    assert spec.decoder(max_senders=1).takes_grey
    assert spec.decoder(max_senders=2).takes_grey
    assert not SenderCoordinator(lambda: object(), max_senders=2).takes_grey
