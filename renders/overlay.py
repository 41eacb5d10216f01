"""Text and scale bars drawn onto rendered frames with PIL (no mujoco import).

Every frame says what it shows: the lateral magnification, the time in ms (and t*), and a scale
bar along the pipette axis (true length) plus one across it (magnified), so nobody reads the
magnified deflection as real.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from PIL import Image, ImageDraw, ImageFont


@functools.lru_cache(maxsize=8)
def font(size: int) -> ImageFont.ImageFont:
    """DejaVu Sans from matplotlib's bundled fonts (always installed with matplotlib)."""
    try:
        from matplotlib import font_manager

        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except (ImportError, OSError):
        return ImageFont.load_default(size=size)


@dataclasses.dataclass(frozen=True)
class Annotation:
    """What the overlay writes on one frame.

    title: top-left line (case name); time_ms, t_star: the instant; magnify: lateral display
    factor; px_per_m_axial / px_per_m_lateral: scale of the frame along / across the pipette axis
    (lateral already includes the magnification), None to omit the bars (perspective views).
    """

    title: str
    time_ms: float
    t_star: float
    magnify: float
    px_per_m_axial: float | None = None
    px_per_m_lateral: float | None = None


def _nice_length(target_m: float) -> float:
    """The 1-2-5 length nearest below target (m)."""
    exp = np.floor(np.log10(target_m))
    for m in (5, 2, 1):
        if m * 10**exp <= target_m:
            return float(m * 10**exp)
    return float(10**exp)


def _label(length_m: float) -> str:
    um = length_m * 1e6
    return f"{um:g} µm" if um < 1000 else f"{um / 1000:g} mm"


def draw(frame: np.ndarray, a: Annotation) -> np.ndarray:
    """Annotated copy of frame (H, W, 3) uint8."""
    img = Image.fromarray(frame)
    d = ImageDraw.Draw(img)
    h, w = frame.shape[:2]
    s = max(10, int(round(min(max(h, w * 9 / 16), 2 * h) / 32)))
    big, small = font(s), font(max(8, int(s * 0.8)))
    pad = max(4, s // 2)
    fg, shade = (245, 245, 245), (0, 0, 0)

    lines = [a.title, f"t = {a.time_ms:6.3f} ms   (t* = {a.t_star:5.2f})",
             f"lateral motion magnified ×{a.magnify:g}"]
    y = pad
    for i, text in enumerate(lines):
        f = big if i == 0 else small
        d.text((pad, y), text, font=f, fill=fg, stroke_width=2, stroke_fill=shade)
        y += int(f.size * 1.3)

    if a.px_per_m_axial:
        length = _nice_length(0.25 * w / a.px_per_m_axial)
        px = length * a.px_per_m_axial
        x0, y0 = w - pad - px, h - pad - s
        d.rectangle([x0, y0, x0 + px, y0 + max(2, s // 5)], fill=fg, outline=shade)
        d.text((x0, y0 - int(small.size * 1.35)), f"{_label(length)} (axial)", font=small, fill=fg,
               stroke_width=2, stroke_fill=shade)
    if a.px_per_m_lateral:
        length = _nice_length(0.18 * h / a.px_per_m_lateral)
        px = length * a.px_per_m_lateral
        x0, y1 = pad + s // 2, h - pad
        d.rectangle([x0, y1 - px, x0 + max(2, s // 5), y1], fill=(255, 210, 90), outline=shade)
        d.text((x0 + s // 2, y1 - int(small.size * 1.2)), f"{_label(length)} lateral (×{a.magnify:g})",
               font=small, fill=(255, 210, 90), stroke_width=2, stroke_fill=shade)
    return np.asarray(img)


def label(frame: np.ndarray, text: str) -> np.ndarray:
    """A caption at the top right (used for the panels of a side-by-side video)."""
    img = Image.fromarray(frame)
    d = ImageDraw.Draw(img)
    h, w = frame.shape[:2]
    f = font(max(10, int(round(min(max(h, w * 9 / 16), 2 * h) / 28))))
    tw = d.textlength(text, font=f)
    d.text((w - tw - f.size // 2, f.size // 2), text, font=f, fill=(255, 255, 255), stroke_width=2,
           stroke_fill=(0, 0, 0))
    return np.asarray(img)
