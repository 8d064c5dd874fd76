"""Plots people would rather look at than read (matplotlib is an optional extra: ``vbc[plot]``)."""

from __future__ import annotations

from typing import Any


class PlotUnavailable(RuntimeError):
    pass


def trace_points(trace: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The symbol rows of a decoder's trace, per channel: measured, decoded, expected LVU.

    Decoders keep their own trace rows: the light decoder's carry ``measured``, the
    motion decoder's carry ``raw`` (and rows for the cross, the lead-in and junk, which
    have none and are no symbols). ``expected`` is the true LVU where someone knows it
    (the simulator's ground truth, see ``vbc decode --plot``).
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for r in trace:
        measured = r.get("measured", r.get("raw"))
        if measured is None:
            continue
        out.setdefault(str(r.get("channel") or ""), []).append(
            {"measured": float(measured), "decoded": r.get("lvu"),
             "expected": r.get("expected")})
    return out


def plot_trace(trace: list[dict[str, Any]], out: str, title: str = "") -> None:
    """Measured vs expected magnitude per shift with the LVU grid (the paper's figure 3),
    one panel per channel (see :func:`trace_points`)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator
    except ImportError:
        raise PlotUnavailable("--plot needs matplotlib: pip install 'vbc[plot]'") from None
    channels = trace_points(trace) or {"": []}
    fig, axes = plt.subplots(len(channels), 1, figsize=(9, 3.6 * len(channels)),
                             squeeze=False)
    for ax, (channel, rows) in zip(axes[:, 0], channels.items(), strict=True):
        xs = list(range(1, len(rows) + 1))
        measured = [r["measured"] for r in rows]
        expected = [r["expected"] for r in rows]
        top = max(measured + [e for e in expected if e] + [1])
        for k in range(1, int(top) + 2):
            ax.axhline(k, color="orange", linestyle=":", linewidth=0.8)
        if any(e is not None for e in expected):
            ax.plot(xs, [e if e is not None else float("nan") for e in expected],
                    color="green", label="expected", drawstyle="steps-mid")
        ax.plot(xs, measured, "r.:", label="measured (LVU)")
        ax.plot(xs, [r["decoded"] if r["decoded"] is not None else round(r["measured"])
                     for r in rows], "c--", label="decoded")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("shift")
        ax.set_ylabel("magnitude (LVU)")
        ax.set_title(f"{title} [{channel}]" if channel else title)
        if not rows:
            ax.text(0.5, 0.5, "no symbols decoded", ha="center", va="center",
                    transform=ax.transAxes)
        ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
