"""LED alone through the camera simulator, the plugin's registration, bad inputs (fast)."""

from __future__ import annotations

import json

import cv2
import pytest
import vbc_hybrid.plugin as hybrid_plugin
from vbc_hybrid.decoder import make_decoder
from vbc_hybrid.encoder import encode
from vbc_hybrid.simulate import HybridSimError, render_session
from vbc_lbc.decoder import make_decoder as make_lbc_decoder
from vbc_lbc.encoder import encode as encode_led

from vbc_core.plugins import PluginManager


def _kinds(events, channel):
    return [(type(e).__name__, getattr(e, "lvu", None)) for e in events if e.channel == channel]


def test_plugin_registers_modality_and_simulator():
    pm = PluginManager(builtins=("vbc_mbc.plugin", "vbc_lbc.plugin", "vbc_sim.plugin"),
                       autoload=False)
    pm.register(hybrid_plugin, name="vbc_hybrid.plugin")
    spec = pm.modality("hybrid")
    assert spec.decoder_defaults["mask"] == "blob"
    assert pm.simulator_for("hybrid").name == "camera-led"
    assert pm.simulator_for("lbc").name == "camera-led"
    assert not pm.failures


def test_led_alone_on_a_still_arm(tmp_path):
    sched = encode_led([2, 1])
    gt = render_session(sched, tmp_path / "l.avi", meta={"text": "x"}, distance=3.0, seed=2)
    data = json.loads((tmp_path / "l.json").read_text())
    assert data["meta"]["lbc"]["lvus"] == [2, 1] and data["meta"]["mbc"] is None
    assert gt.frame_count == data["frame_count"]
    dec = make_lbc_decoder()
    events = []
    cap = cv2.VideoCapture(gt.video)  # decode what was written: the file is the interface
    i = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        events += dec.process(frame, i / gt.fps, i)
        i += 1
    cap.release()
    assert i == gt.frame_count
    events += dec.finish()
    assert _kinds(events, "lbc") == [("Toggle", None), ("Symbol", 2), ("Symbol", 1),
                                     ("Toggle", None)]


def test_hybrid_decoder_rejects_bad_options():
    from vbc_hybrid.mask import MaskError

    with pytest.raises(MaskError):
        make_decoder(mask="median")
    with pytest.raises(MaskError):
        make_decoder(colour="red")


def test_simulator_rejects_wrong_inputs(tmp_path):
    with pytest.raises(HybridSimError):
        render_session([1, 2], tmp_path / "x.avi")
    with pytest.raises(HybridSimError):
        render_session(encode_led([1]), tmp_path / "x.avi", lbc_lvus=[2])


def test_second_session_on_the_led(tmp_path):
    from vbc_hybrid.simulate import hybrid_scene

    scene, prep = hybrid_scene(encode([1]), lbc_lvus=[3, 3, 3, 3], distance=3.0)
    assert tuple(prep.schedule.lvus) == (3, 3, 3, 3)
    # the LED's schedule outlasts the arm: the clip is extended to hold it
    assert scene.clip_duration >= prep.schedule.duration + scene.params.lead_s
