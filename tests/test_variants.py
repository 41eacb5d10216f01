"""The variants beyond the paper together: one at a time, and the shared entry points (compare)."""

import tomllib

import pytest

from icsi_pipette.errors import CaseError
from icsi_pipette.models import casefile

TAPER = {"pipette": {"tip_outer_diameter": 6e-6, "tip_inner_diameter": 4.8e-6}}
COLUMN = {"fill": {"column_length": 0.5e-3}}
DRAG = {"medium": {"drag": "nonlinear", "damping": 0.0}}
TILT = {"membrane": {"tilt_deg": 20.0, "tilt_azimuth_deg": 45.0}}
ORBIT = {"excitation": {"out_of_plane": 0.2}}


def _case(*mods, base="fig6_mercury", **output):
    d = tomllib.loads((casefile.bundled_dir() / f"{base}.toml").read_text())
    for mod in mods:
        for table, values in mod.items():
            d.setdefault(table, {}).update(values)
    if output:
        d["output"] = output
    return casefile.from_dict(d, name="combo")


@pytest.mark.parametrize("mods, field", [
    ((DRAG, TAPER), "medium.drag"), ((DRAG, COLUMN), "medium.drag"), ((DRAG, TILT), "medium.drag"),
    ((DRAG, ORBIT), "medium.drag"), ((TILT, TAPER), "membrane.tilt_deg"), ((ORBIT, COLUMN), "membrane.tilt_deg"),
])
def test_variants_are_refused_together(mods, field):
    with pytest.raises(CaseError, match=f"{field}.*one variant at a time"):
        _case(*mods)


@pytest.mark.parametrize("mods", [(DRAG,), (TAPER,), (COLUMN,), (TILT,), (ORBIT,)])
def test_each_variant_alone_is_accepted(mods):
    c = _case(*mods)
    assert sum(x is not None for x in (c.profile, c.drag, c.tilt)) == 1


def test_compare_uses_the_fem_reference_for_nonlinear_drag():
    from icsi_pipette.sim import comparison

    c = _case(base="fig5_mercury_nonlinear_drag", periods=2.0, samples=1001)
    r = comparison.compare_case(c).report
    assert r["reference"] == "numeric" and "numeric" in r and "analytic" not in r
    # default fidelity (linear kinematics) vs the FE reference: 0.36 % measured (0.28 % with geometric
    # kinematics, whose large-rotation effect alone is up to 0.74 % of the peak: docs/MUJOCO.md)
    assert r["mujoco"]["e_max"] < 1e-2
