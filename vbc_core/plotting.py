"""Plots people would rather look at than read (matplotlib is an optional extra: ``vbc[plot]``)."""

from __future__ import annotations

from typing import Any


class PlotUnavailable(RuntimeError):
    pass


def plot_trace(trace: list[dict[str, Any]], out: str, title: str = "") -> None:
    """Measured vs expected magnitude per shift with the LVU grid (the paper's figure 3).

    Each trace row has ``measured`` (LVU, float) and optionally ``expected`` (LVU, int).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise PlotUnavailable("--plot needs matplotlib: pip install 'vbc[plot]'") from None
    xs = list(range(1, len(trace) + 1))
    measured = [float(r.get("measured", float("nan"))) for r in trace]
    rounded = [round(m) if m == m else float("nan") for m in measured]
    expected = [r.get("expected") for r in trace]
    fig, ax = plt.subplots(figsize=(9, 4))
    top = max([m for m in measured if m == m] + [e for e in expected if e] + [1])
    for k in range(1, int(top) + 2):
        ax.axhline(k, color="orange", linestyle=":", linewidth=0.8)
    if any(e is not None for e in expected):
        ax.plot(xs, [e if e is not None else float("nan") for e in expected], color="green",
                label="expected", drawstyle="steps-mid")
    ax.plot(xs, measured, "r.:", label="measured (LVU)")
    ax.plot(xs, rounded, "c--", label="rounded")
    ax.set_xlabel("shift")
    ax.set_ylabel("magnitude (LVU)")
    ax.set_title(title)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
