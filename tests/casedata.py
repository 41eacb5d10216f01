"""The paper's physical case as a parsed case-file mapping (tests only), with tables changed by keyword."""

from __future__ import annotations

import json


def physical(**over) -> dict:
    """The paper's pipette, mercury-filled, free tip in liquid; `over`: {table: {key: value}} merged in."""
    data = {
        "pipette": {"length": 1.1e-3, "outer_diameter": 10e-6, "inner_diameter": 8e-6,
                    "youngs_modulus": 63.4e9, "density": 2290.0},
        "fill": {"material": "mercury"},
        "medium": {"damping": 0.025},
        "membrane": {"contact": "free"},
        "excitation": {"kind": "decaying_sine", "amplitude": 12e-6, "frequency": 6000.0, "decay_rate": 1000.0},
    }
    for table, values in over.items():
        data.setdefault(table, {}).update(values)
    return data


def to_toml(data: dict) -> str:
    """A flat {table: {key: value}} mapping as TOML text."""
    lines = []
    for table, values in data.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"
