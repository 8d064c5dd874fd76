"""The third-party human-motion plugin works through the public hooks, closed loop.

The main suite must not need the plugin installed: its source folder is put on sys.path and
its plugin module registered with a PluginManager directly, exactly as the entry point
``human = "vbc_human.plugin"`` would load it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import pytest

from vbc_core.interfaces import Decoder
from vbc_core.lvu import Symbol, Toggle
from vbc_core.plugins import PluginManager

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "vbc-human-motion"


@pytest.fixture(scope="module")
def pm() -> PluginManager:
    if str(EXAMPLE) not in sys.path:
        sys.path.insert(0, str(EXAMPLE))
    import vbc_human.plugin

    manager = PluginManager(autoload=False)
    manager.register(vbc_human.plugin, name="human", origin="registered")
    assert not manager.failures
    return manager


def test_the_plugin_declares_its_entry_point() -> None:
    text = (EXAMPLE / "pyproject.toml").read_text()
    assert "[project.entry-points.vbc]" in text and 'human = "vbc_human.plugin"' in text


def test_registers_the_modality_and_its_simulator(pm: PluginManager) -> None:
    spec = pm.modality("human")
    assert spec.encoder and spec.decoder and spec.bench
    assert "gate_radius" in spec.decoder_defaults
    assert pm.simulator_for("human").name == "human-camera"
    assert "mbc" in pm.modalities()  # the built-ins are untouched


def test_closed_loop_through_the_specs(pm: PluginManager, tmp_path: Path) -> None:
    """encoder -> simulator (a person, 3 m) -> video file -> decoder: the same LVUs."""
    lvus = [2, 1]
    spec = pm.modality("human")
    encoded = spec.encoder(lvus)
    assert encoded.summary()["lvus"] == lvus
    encoded.write_csv(tmp_path / "path.csv")
    out = tmp_path / "v.avi"
    truth = pm.simulator_for("human").render(encoded, out, meta={"lvu": lvus}, distance=3.0,
                                             seed=11)
    gt = json.loads(truth.to_json())
    assert gt["lvus"] == lvus and len(gt["shifts"]) == 2
    cap = cv2.VideoCapture(truth.video)
    fps = cap.get(cv2.CAP_PROP_FPS)
    decoder = spec.decoder(fps=fps, width=gt["width"], height=gt["height"],
                           **spec.decoder_defaults)
    assert isinstance(decoder, Decoder) and decoder.channel == "human"
    events, index = [], 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        events.extend(decoder.process(frame, index / fps, index))
        index += 1
    cap.release()
    events.extend(decoder.finish())
    assert [type(e) for e in events] == [Toggle] + [Symbol] * 2 + [Toggle]
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
