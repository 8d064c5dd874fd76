"""vbc_hybrid: motion and light from the same frames (an arm with a blinking LED on it)."""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): none: the hybrid
#: modality is reached through its ModalitySpec.
PUBLIC_MODULES: tuple[str, ...] = ()
