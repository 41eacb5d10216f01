"""Overlay plot of a reference trace and others: plotting only, no solving."""

from __future__ import annotations

import os
from typing import Sequence

from icsi_pipette.renders import canvas
from icsi_pipette.results import Trace

STYLE = {"numeric": ("tab:blue", ":"), "mujoco": ("tab:red", "--")}


def overlay(reference: Trace, others: Sequence[Trace], path: str | os.PathLike, *, title: str = "") -> None:
    """Write a PNG: all traces w*(t*) on top, each one's difference from the reference below."""
    plt = canvas.pyplot()
    fig, (ax, ax_d) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, height_ratios=[3, 1],
                                   constrained_layout=True)
    ax.plot(reference.t_star, reference.base_star, color="0.7", lw=1, label="base b(t*)")
    ax.plot(reference.t_star, reference.w_star, color="k", lw=1.5, label=reference.method)
    for tr in others:
        color, ls = STYLE.get(tr.method, ("tab:green", "-."))
        ax.plot(tr.t_star, tr.w_star, color=color, lw=1, ls=ls, label=tr.method)
        ax_d.plot(tr.t_star, tr.w_star - reference.w_star, color=color, lw=1, ls=ls, label=tr.method)
    ax.set_ylabel(f"w*(x* = {reference.station:g}, t*)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)
    ax_d.set_ylabel(f"minus {reference.method}", fontsize=8)
    ax_d.set_xlabel("t* = f0 t")
    canvas.save(fig, path, dpi=120)
