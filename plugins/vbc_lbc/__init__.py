"""Light-based communication (LBC): LVU <-> LED pulse bursts. See docs/protocol-lbc.md."""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): the LED
#: schedule and its parameters, the LED's bloom test and its camera models (the simulator and
#: the hybrid modality draw and mask the LED with them; the hybrid bench draws its LEDs'
#: colours from the light scenes' distribution). Its decoder is reached through the
#: ``lbc`` ModalitySpec.
PUBLIC_MODULES: tuple[str, ...] = ("bloom", "encoder", "lightscene", "params", "render")
