"""icsi-pipette: the piezo-ICSI micropipette tip, solved analytically, by finite elements and in MuJoCo.

    import icsi_pipette as ip
    case = ip.load_case("fig5_mercury")
    tr = ip.trace(case, method="mujoco")

The names below are icsi_pipette/api.py's (docs/API.md is the tour); importing the package loads
no solver and no MuJoCo.
"""

from __future__ import annotations

# the compare layer's package first: `ip.compare` below is then the API's function, which the
# subpackage's own import would otherwise overwrite (its modules import as icsi_pipette.compare.X)
import icsi_pipette.compare  # noqa: F401  # isort: skip
from icsi_pipette.api import (Case, CaseError, Comparison, Groups, Mode, PipetteError, SimulationError, Trace,  # isort: skip
                              cases, compare, environment, export_mjcf, groups, load_case, modes, render, sweep,
                              trace, write_video)

__version__ = "0.2.0"
__all__ = ["Case", "CaseError", "Comparison", "Groups", "Mode", "PipetteError", "SimulationError", "Trace",
           "cases", "compare", "environment", "export_mjcf", "groups", "load_case", "modes", "render", "sweep",
           "trace", "write_video"]
