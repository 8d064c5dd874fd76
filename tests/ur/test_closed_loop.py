"""Closed loop through the sim actuator: encode -> arm model -> camera -> decode."""

import pytest

vbc_mbc_encoder = pytest.importorskip("vbc_mbc.encoder")
vbc_mbc_pipeline = pytest.importorskip("vbc_mbc.stages.pipeline")
vbc_sim_render = pytest.importorskip("vbc_sim.render")

from vbc_ur.sim_actuator import SimArmActuator  # noqa: E402

from vbc_core.lvu import Symbol, Toggle  # noqa: E402


def test_session_executed_by_the_arm_model_decodes():
    lvus = [2]
    planned = vbc_mbc_encoder.encode(lvus)
    executed = SimArmActuator().send(planned)
    assert len(executed.t) >= len(planned.t)
    scene = vbc_sim_render.Scene(
        executed,
        distance=2.0,
        seed=4,
        params=vbc_sim_render.SimParams(lead_s=0.4, tail_s=0.4),
    )
    dec = vbc_mbc_pipeline.StagedDecoder()
    events = []
    for i, t, frame in scene.frames():
        events.extend(dec.process(frame, t, i))
    events += dec.finish()
    kinds = [type(e).__name__ for e in events if isinstance(e, Toggle | Symbol)]
    assert kinds == ["Toggle", "Symbol", "Toggle"], events
    assert [e.lvu for e in events if isinstance(e, Symbol)] == lvus
