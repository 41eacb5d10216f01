"""Materials with their densities and where each number comes from."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Material:
    name: str
    density: float  # kg/m^3
    source: str


GLASS = Material("glass", 2290.0, "paper, section III.A (drawn borosilicate pipette glass)")

FILLS: dict[str, Material] = {
    m.name: m
    for m in (
        Material("empty", 0.0, "paper: the 'empty' tip adds no mass (glass only)"),
        Material("mercury", 13543.0, "paper, section III.A (rho_Hg at about 20 C)"),
        Material("fluorinert", 1793.0, "3M Fluorinert FC-770 product data, 25 C (paper ref. [5] names Fluorinert)"),
        Material("medium", 1007.0, "culture medium, about water at 37 C plus salts (approximate)"),
    )
}
FILL_NAMES = (*FILLS, "custom")
