"""Figures of the paper, drawn with matplotlib (Agg: no screen needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backend_bases import FigureCanvasBase
from matplotlib.figure import Figure

from stewart_apc.control.control_tick import task_sign
from stewart_apc.errors import InputError
from stewart_apc.preload.efficiency import LOW_EFFICIENCY, EfficiencySweep

if TYPE_CHECKING:  # the runs' modules load the simulations; the figures only read them
    from stewart_apc.sim.experiment_run import ExperimentRun
    from stewart_apc.sim.force_tracking import ForceTrackingRun
    from stewart_apc.sim.optimisation import OptimisationRun

# What savefig writes here: pgf needs a TeX installation, raw and rgba are no image files.
FIGURE_SUFFIXES = tuple(
    f".{kind}"
    for kind in sorted(FigureCanvasBase.get_supported_filetypes())
    if kind not in ("pgf", "raw", "rgba")
)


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
    return _save(fig, path)


def _span(span: tuple[float, float] | None, unit: str) -> str:
    return "none" if span is None else f"{span[0]:g} to {span[1]:g} {unit}"


def plot_optimisation(
    run: OptimisationRun, path: str | Path, safe_edge: float | None = None
) -> Path:
    """Figs. 10 and 11: (a) the six legs' control forces with the backlash-free threshold
    and the danger-zone edge, (b) the redundant leg's preload."""
    fig, (ax_f, ax_p) = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True)
    for i in range(6):
        ax_f.plot(run.t, run.leg_forces[:, i], lw=1.2, label=f"leg {i + 1}")
    sign = task_sign(run.leg_forces[0])
    ax_f.axhline(
        sign * run.limits_threshold,
        color="#e7298a",
        ls="--",
        lw=1.2,
        label=f"backlash-free threshold {run.limits_threshold:g} N",
    )
    if safe_edge is not None:
        ax_f.axhline(
            sign * safe_edge,
            color="#e7298a",
            ls=":",
            lw=1,
            label=f"danger-zone edge {safe_edge:g} N",
        )
    ax_f.set_ylabel("control force (N)")
    ax_f.set_title(
        f"(a) leg forces, {run.case}, strategy {run.strategy}, model {run.model}", fontsize=10
    )
    ax_f.legend(fontsize=7, ncol=4)
    ax_f.grid(alpha=0.3)
    m = run.preload.shape[1]
    for j in range(m):
        colour = "k" if m == 1 else plt.get_cmap("Dark2")(j)
        ax_p.plot(run.t, run.preload[:, j], color=colour, lw=1.4, label=f"redundant leg {7 + j}")
    if m > 1:
        ax_p.legend(fontsize=8, loc="upper right")
    ax_p.set_ylabel("redundant preload (N)")
    ax_p.set_xlabel("time (s)")
    ax_p.set_title(
        f"(b) preload: peak {abs(run.preload).max():.0f} N, violations {int(run.violations.sum())}",
        fontsize=10,
    )
    ax_p.grid(alpha=0.3)
    return _save(fig, path)


def plot_force_tracking(run: ForceTrackingRun, path: str | Path) -> Path:
    """Fig. 12: desired and achieved redundant preload over the second cycle, and the
    tracking error with the error it puts on legs 1-6."""
    w = run.in_window
    t = run.t[w]
    fig, (ax_f, ax_e) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax_f.plot(t, run.f_7d[w], color="k", lw=1.4, label="desired $f_{7d}$")
    ax_f.plot(t, run.f_7[w], color="#d95f02", lw=1.2, ls="--", label="achieved $f_7$")
    ax_f.set_ylabel("preload (N)")
    ax_f.set_title(f"(a) redundant-leg force tracking, {run.case} ({run.strategy})", fontsize=10)
    ax_f.legend(fontsize=8)
    ax_f.grid(alpha=0.3)
    ax_e.plot(t, run.error[w], color="#d95f02", lw=1.2, label="preload error")
    ax_e.plot(
        t,
        np.abs(run.leg_error[w]).max(axis=1),
        color="#7570b3",
        lw=1,
        label="largest error on legs 1-6",
    )
    s = run.summary()
    ax_e.set_title(
        f"(b) max error {s['max_error_N']:.1f} N, on legs 1-6 {s['max_leg_error_N']:.1f} N",
        fontsize=10,
    )
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("error (N)")
    ax_e.legend(fontsize=8)
    ax_e.grid(alpha=0.3)
    return _save(fig, path)


def plot_experiment(runs: Sequence[ExperimentRun], path: str | Path) -> Path:
    """Fig. 16: one column per run (dead mass, then active preload control): (a) the
    translational tracking errors (um), (b) the rotational ones (arcsec), (c) the six legs'
    forces with the backlash-free threshold."""
    arcsec = np.pi / 180.0 / 3600.0
    fig, axes = plt.subplots(
        3, len(runs), figsize=(6.0 * len(runs), 8.4), sharex="col", squeeze=False
    )
    for col, run in enumerate(runs):
        ax_t, ax_r, ax_f = axes[:, col]
        for j, name in enumerate(("x", "y", "z")):
            ax_t.plot(run.t, run.pose_error[:, j] / 1e-6, lw=0.8, label=f"T{name}")
            ax_r.plot(run.t, run.pose_error[:, 3 + j] / arcsec, lw=0.8, label=f"R{name}")
        for i in range(6):
            ax_f.plot(run.t, run.leg_forces[:, i], lw=0.8, label=f"leg {i + 1}")
        for y in (-run.threshold, run.threshold):
            ax_f.axhline(y, color="#e7298a", ls="--", lw=1)
        ax_f.axhline(0.0, color="0.3", lw=0.6)
        title = f"{run.case}, {run.preload_method}"
        ax_t.set_title(f"(a) translational error, {title}", fontsize=10)
        ax_r.set_title("(b) rotational error", fontsize=10)
        ax_f.set_title(
            f"(c) leg forces: min |f| {run.min_abs_leg_force:.0f} N, "
            f"{int(run.sign_changes.sum())} sign changes",
            fontsize=10,
        )
        ax_t.set_ylabel("error (um)")
        ax_r.set_ylabel("error (arcsec)")
        ax_f.set_ylabel("leg force (N)")
        ax_f.set_xlabel("time (s)")
        for ax in (ax_t, ax_r, ax_f):
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=3)
    return _save(fig, path)


def _save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path``; a path it cannot be written to is an :class:`InputError`
    naming it (the figure is closed either way)."""
    path = Path(path)
    try:
        if path.suffix.lower() not in FIGURE_SUFFIXES:
            raise InputError("plot", str(path), f"must end in {', '.join(FIGURE_SUFFIXES)}")
        fig.tight_layout()
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    except OSError as error:
        raise InputError(
            "plot", str(path), f"cannot be written: {error.strerror or error}"
        ) from None
    finally:
        plt.close(fig)
    return path
