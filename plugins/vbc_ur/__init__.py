"""UR5e actuator for motion-based communication: kinematics, pre-flight, ur_rtde, loopback."""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): none: the UR
#: actuators are reached through their ActuatorSpecs.
PUBLIC_MODULES: tuple[str, ...] = ()
