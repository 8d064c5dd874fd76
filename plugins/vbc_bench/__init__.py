"""vbc_bench: benchmarks that render their clips with the camera simulator (``vbc_sim``).

They live here, not in the modality's own package, because the simulator imports the motion
modality's encoder: a benchmark inside ``vbc_mbc`` importing ``vbc_sim`` made a loop.
"""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``).
PUBLIC_MODULES: tuple[str, ...] = ("mbc", "tuning")
