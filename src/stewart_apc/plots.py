"""Figures of the paper, drawn with matplotlib (Agg: no screen needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from stewart_apc.efficiency import LOW_EFFICIENCY, EfficiencySweep


def plot_efficiency(sweeps: Sequence[EfficiencySweep], path: str | Path) -> Path:
    """Fig. 9: preload ratios of legs 1-6 along an axis, one panel per sweep, with the
    low-efficiency zone and the usable range marked."""
    fig, axes = plt.subplots(1, len(sweeps), figsize=(5.5 * len(sweeps), 4.2), squeeze=False)
    for ax, s in zip(axes[0], sweeps, strict=True):
        for i in range(6):
            ax.plot(s.values, s.ratios[:, i], label=f"leg {i + 1}")
        ax.axhspan(-LOW_EFFICIENCY, LOW_EFFICIENCY, color="#f4a6c8", alpha=0.35, lw=0)
        for y in (-LOW_EFFICIENCY, LOW_EFFICIENCY):
            ax.axhline(y, color="#e7298a", ls="--", lw=1)
        if s.usable is not None:
            ax.axvspan(*s.usable, color="#1b9e77", alpha=0.08, lw=0, label="usable")
        unreachable = ~s.reachable
        if unreachable.any():
            ax.fill_between(
                s.values,
                0,
                1,
                where=unreachable,
                color="0.85",
                transform=ax.get_xaxis_transform(),
                label="outside workspace",
            )
        ax.set_xlabel(f"{s.axis} ({s.unit})")
        ax.set_ylabel("preload ratio $f_i / f_7$")
        lowest = "-" if s.lowest_ratio is None else f"{s.lowest_ratio:.3f}"
        ax.set_title(
            f"{s.platform}: usable {_span(s.usable, s.unit)}, lowest {lowest}", fontsize=10
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _span(span, unit: str) -> str:
    return "none" if span is None else f"{span[0]:g} to {span[1]:g} {unit}"
