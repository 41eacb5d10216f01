"""Overlay plot of two traces (reference and MuJoCo): plotting only, no solving."""

from __future__ import annotations

import os

from icsi_pipette.trace import Trace, atomic_write


def overlay(reference: Trace, other: Trace, path: str | os.PathLike, *, title: str = "") -> None:
    """Write a PNG: both traces w*(t*) on top, their difference below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, height_ratios=[3, 1],
                                   constrained_layout=True)
    ax.plot(reference.t_star, reference.base_star, color="0.7", lw=1, label="base b(t*)")
    ax.plot(reference.t_star, reference.w_star, color="k", lw=1.5, label=reference.method)
    ax.plot(other.t_star, other.w_star, color="tab:red", lw=1, ls="--", label=other.method)
    ax.set_ylabel(f"w*(x* = {reference.station:g}, t*)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    ax_d.plot(other.t_star, other.w_star - reference.w_star, color="tab:red", lw=1)
    ax_d.set_ylabel(f"{other.method} - {reference.method}", fontsize=8)
    ax_d.set_xlabel("t* = f0 t")

    def write(tmp: str) -> None:
        fig.savefig(tmp, dpi=120, format="png")

    atomic_write(path, write)
    plt.close(fig)
