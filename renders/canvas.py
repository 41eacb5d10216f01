"""The one way a matplotlib figure reaches a file: the Agg back-end, an atomic PNG write, the figure closed.

Drawing modules get pyplot from `pyplot()` (Agg is chosen before pyplot's first import) and write
every figure with `save`.
"""

from __future__ import annotations

import io
import os

import matplotlib

from icsi_pipette.io import atomic_write


def pyplot():
    """matplotlib.pyplot on the off-screen Agg back-end."""
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str | os.PathLike, *, dpi: float, tight: bool = False, palette: int | None = None) -> str:
    """Write `fig` as a PNG at `path` (atomically) and close it; the path as a string.

    tight: fig.tight_layout() first. palette: quantise to that many colours (a palette PNG, for
    figures committed to the repository)."""
    plt = pyplot()
    if tight:
        fig.tight_layout()
    if palette is None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
        plt.close(fig)
        return str(path)
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    plt.close(fig)
    img = Image.open(buf).convert("RGB").quantize(colors=palette)
    atomic_write(path, lambda tmp: img.save(tmp, format="PNG", optimize=True))
    return str(path)
