"""The hybrid benchmark, quick, with its default mask (``blob``) only.

``vbc bench --modality hybrid --quick --split dev`` decodes every hybrid scene with four
masks; this runs the same scenes and seeds with the default one, a quarter of the decoding,
for a shared machine. Usage::

    PYTHONPATH=$PWD:$PWD/plugins python examples/hybrid_bench_blob.py OUT.json [dev|validation]
"""

from __future__ import annotations

import logging
import sys

from vbc_hybrid.bench import bench

from vbc_core.bench_messages import bench_messages
from vbc_core.grammar_files import resolve_grammar


def main(argv: list[str]) -> int:
    if not argv or len(argv) > 2 or (len(argv) == 2 and argv[1] not in ("dev", "validation")):
        print("usage: hybrid_bench_blob.py OUT.json [dev|validation]", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.ERROR)
    split = argv[1] if len(argv) == 2 else "dev"
    bench(quick=True, out=argv[0], messages=bench_messages(resolve_grammar(), split),
          masks=("blob",), jobs=1, split=split)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
