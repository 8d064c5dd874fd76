"""Motion-based communication (MBC): LVU <-> arcs of a circle traced by a robot arm.

See docs/protocol-mbc.md.
"""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): the encoder
#: and its parameters (the simulator draws the arm's path), the decoder's configuration error
#: and input checks (``config``, ``inputs``), the staged decoder and its configuration
#: (``stages``, the benchmark in ``vbc_bench``), the coordinator of several senders
#: (``senders``), the sender timing model (the simulator re-times moves), the flow engines
#: (``flow``: the benchmark times full-frame Farneback with the decoder's own parameters).
#: Everything else is this package's own.
PUBLIC_MODULES: tuple[str, ...] = ("config", "encoder", "flow", "inputs", "params",
                                   "senders", "stages", "timing")
