"""Solvers: one train at one speed on a track over a soil → :class:`rail_dyn.results.Result`.

``simulate(soil, track, train, speed, method="moving" | "finite", **options)`` dispatches to
:func:`rail_dyn.solvers.moving.simulate_moving` (steady state in the frame of the train, DESIGN
§2.4) or :func:`rail_dyn.solvers.finite.simulate_finite` (the seed's finite track). Both accept
``coupling``, ``f_max`` (Hz) and ``progress`` (callable(done, total) or None) plus their own
resolution options. The solver modules are imported only when used.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..results import Result

METHODS = {"moving": ("rail_dyn.solvers.moving", "simulate_moving"),
           "finite": ("rail_dyn.solvers.finite", "simulate_finite")}


class SolverInputError(ValueError):
    """Invalid solver input; ``field`` names the offending argument or option."""

    def __init__(self, message: str, *, field: str):
        super().__init__(f"solver input '{field}': {message}")
        self.field = field
        self.reason = message


def check_speed(speed: Any, name: str = "speed") -> float:
    """``speed`` as a float, m/s; raises :class:`SolverInputError` unless finite and > 0."""
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise SolverInputError(f"must be a number in m/s, got {speed!r}", field=name) from None
    if not math.isfinite(v) or v <= 0:
        raise SolverInputError(f"must be finite and > 0 m/s, got {v}", field=name)
    return v


def solver_for(method: str) -> Callable[..., Result]:
    """The solver function of ``method`` ("moving" or "finite")."""
    if method not in METHODS:
        raise SolverInputError(f"unknown method {method!r}; use one of {sorted(METHODS)}",
                               field="method")
    module, name = METHODS[method]
    return getattr(importlib.import_module(module), name)


def simulate(soil: object, track: object, train: object, speed: float, method: str = "moving",
             **options: object) -> Result:
    """Deflection of ``track`` on ``soil`` (SoilProfile or WinklerFoundation) under ``train``
    running at ``speed`` (m/s) → :class:`rail_dyn.results.Result`.

    ``method="moving"`` (default): the steady-state wavenumber-domain solution (milliseconds once
    the soil table is cached); ``"finite"``: the seed's finite-track time-domain solution.
    ``soil_model``: None (linear soil) or a soil model such as
    :class:`rail_dyn.soil.equivalent_linear.EquivalentLinear` (strain-compatible moduli)."""
    v = check_speed(speed)
    soil_model = options.pop("soil_model", None)
    if soil_model is not None:  # e.g. rd.EquivalentLinear: iterates moduli, then solves
        return soil_model.simulate(soil, track, train, v, method=method, **options)
    return solver_for(method)(soil, track, train, v, **options)


__all__ = ["METHODS", "SolverInputError", "check_speed", "simulate", "solver_for"]
