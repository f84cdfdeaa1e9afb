"""rail_dyn — dynamic amplification of railway track deflection on soft layered ground.

Public API (DESIGN §5). Names are resolved lazily so that importing ``rail_dyn`` stays cheap
(no solver or plotting import until it is used).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "Layer": "rail_dyn.soil.layers",
    "SoilProfile": "rail_dyn.soil.layers",
    "SoilInputError": "rail_dyn.soil.layers",
    "rayleigh_speed": "rail_dyn.soil.layers",
    "WinklerFoundation": "rail_dyn.soil.winkler",
    "surface_flexibility": "rail_dyn.soil.kernel",
    "soil_displacement": "rail_dyn.soil.kernel",
    "strip_flexibility": "rail_dyn.soil.green",
    "nodal_flexibility": "rail_dyn.soil.green",
    "modal_dispersion": "rail_dyn.soil.modes",
    "EulerBernoulliTrack": "rail_dyn.track",
    "Model2Track": "rail_dyn.track",
    "Model3Track": "rail_dyn.track",
    "Train": "rail_dyn.trains",
    "simulate": "rail_dyn.solvers",
    "Result": "rail_dyn.results",
    "speed_sweep": "rail_dyn.sweeps",
    "critical_speed": "rail_dyn.dispersion",
    "dispersion_map": "rail_dyn.dispersion",
}
_SUBMODULES = {"presets", "trains", "cache", "soil", "track", "solvers", "results", "studies",
               "sweeps", "dispersion", "scenario", "plots", "units"}

__all__ = sorted(_EXPORTS) + sorted(_SUBMODULES)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    if name in _SUBMODULES:
        return importlib.import_module(f"rail_dyn.{name}")
    raise AttributeError(f"module 'rail_dyn' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
