"""The serial LED actuator, its line protocol and firmware. See docs/led-firmware.md."""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): none: the LED
#: actuator is reached through its ActuatorSpec.
PUBLIC_MODULES: tuple[str, ...] = ()
