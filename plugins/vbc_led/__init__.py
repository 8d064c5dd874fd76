"""The serial LED actuator, its line protocol and firmware. See docs/led-firmware.md."""
