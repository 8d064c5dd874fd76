"""The plugin registers both actuators through the public hook."""

import numpy as np
import pytest
from vbc_ur import plugin
from vbc_ur.sim_actuator import SimArmActuator
from vbc_ur.ur5e import UR5eActuator


def test_actuator_specs():
    specs = {s.name: s for s in plugin.vbc_actuators()}
    assert set(specs) == {"ur5e", "sim"}
    assert all(s.modality == "mbc" for s in specs.values())
    assert isinstance(specs["sim"].factory(), SimArmActuator)
    assert isinstance(specs["ur5e"].factory(dry_run=True), UR5eActuator)


def test_ur5e_dry_run_plans_without_a_robot():
    act = plugin.vbc_actuators()[0].factory(dry_run=True)
    t = np.arange(0.0, 1.0, 0.002)
    xy = np.stack([0.02 * (1 - np.cos(t * 3)), 0.02 * np.sin(t * 3)], axis=1)
    report = act.plan(t, xy)
    assert report.ok and "window pose" in report.format()
    with pytest.raises(ValueError, match="dry run"):
        act.execute(t, xy)


def test_ur5e_needs_host_unless_dry_run():
    with pytest.raises(ValueError, match="--host"):
        UR5eActuator()
    with pytest.raises(ValueError, match="mode"):
        UR5eActuator(host="x", mode="movec")
