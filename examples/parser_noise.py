"""How often the grammar parser reads, refuses or misreads sessions whose symbols were
measured with Gaussian noise (a sans-I/O experiment: no video, no decoder).

Each of the benchmark's 13 messages (``vbc_core.bench_messages``) is sent ``--sessions``
times per noise level; every symbol's raw value is its LVU count plus N(0, sigma), rounded
(at least 1) with the decoder's confidence 1 - 2 |raw - rounded|. Every session goes once
through the parser as configured by default and once with ``hold_contested`` off (a message
read as measured taken the moment it completes), on the same noise.

    python examples/parser_noise.py --sessions 400 --seed 0
"""

from __future__ import annotations

import argparse

import numpy as np

from vbc_core.bench_messages import bench_messages
from vbc_core.grammar import Parser, parse_session
from vbc_core.grammar.parser import MessageDecoded
from vbc_core.grammar_files import resolve_grammar
from vbc_core.lvu import Symbol, Toggle


def read(grammar, symbols: list[Symbol], **options) -> list[str]:
    p = Parser(grammar, **options)
    events = p.feed(Toggle())
    for s in symbols:
        events += p.feed(s)
    events += p.feed(Toggle(t=float(len(symbols))))
    return [e.text for e in events if isinstance(e, MessageDecoded)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sessions", type=int, default=400, help="sessions per message and sigma")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sigma", type=float, nargs="+", default=[0.1, 0.15, 0.2, 0.25, 0.3])
    args = ap.parse_args()
    g = resolve_grammar(None)
    msgs = [(str(n), [int(getattr(k, "lvu", k)) for k in lv], str(tx))
            for n, lv, tx in bench_messages(g)]
    sent = {n: [m.text() for m in parse_session(g, tx)] for n, _lv, tx in msgs}
    rng = np.random.default_rng(args.seed)
    variants = {"contested held": {}, "taken at once": {"hold_contested": False}}
    print("| sigma (LVU) | parser | read as sent | refused | any wrong message |")
    print("| --- | --- | --- | --- | --- |")
    for sigma in args.sigma:
        counts = {v: [0, 0, 0] for v in variants}
        for name, lvus, _text in msgs:
            for _ in range(args.sessions):
                symbols = []
                for i, k in enumerate(lvus):
                    raw = k + rng.normal(0.0, sigma)
                    r = max(1, int(round(raw)))
                    symbols.append(Symbol(r, raw=raw, confidence=float(np.clip(
                        1 - 2 * abs(raw - r), 0, 1)), t_start=float(i), t_end=i + 0.5))
                for v, options in variants.items():
                    texts = read(g, symbols, **options)
                    if texts == sent[name]:
                        counts[v][0] += 1
                    elif any(t not in sent[name] for t in texts):
                        counts[v][2] += 1
                    else:
                        counts[v][1] += 1
        for v, (ok, refused, wrong) in counts.items():
            n = ok + refused + wrong
            print(f"| {sigma:g} | {v} | {100 * ok / n:.1f} % | {100 * refused / n:.1f} % | "
                  f"{100 * wrong / n:.2f} % ({wrong}/{n}) |", flush=True)


if __name__ == "__main__":
    main()
