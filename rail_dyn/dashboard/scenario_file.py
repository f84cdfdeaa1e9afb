"""The dashboard's scenario file: TOML in the units the user typed (exact round trip).

``rail_dyn.scenario`` stores speeds in m/s (its canonical form) and also reads ``speeds_kmh``.
A speed typed as 185 km/h written as ``speeds = [51.388888888888886]`` reads back through a
division and a multiplication by 3.6, which is not exact for every value; written as
``speeds_kmh = [185.0]`` it is the number the user typed. This module writes that form through
the public scenario API (``Scenario.to_dict`` + ``dumps_dict``) and, when reading, returns the
typed km/h values from the file itself, so 185 km/h → save → load gives 185 km/h exactly.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from .. import scenario as sc
from ..units import kmh_to_ms, ms_to_kmh


def dumps_kmh(scenario: sc.Scenario, speeds_kmh: Sequence[float] | None) -> str:
    """TOML text of ``scenario`` with its speeds as the typed ``speeds_kmh`` (km/h) instead of
    ``speeds`` (m/s). ``speeds_kmh=None`` writes the canonical SI form."""
    if speeds_kmh is None:
        return sc.dumps(scenario)
    d = scenario.to_dict()
    d.pop("speeds")
    # Keep the key order of the file layout: name, description, speeds, then the tables.
    head = {k: d.pop(k) for k in ("name", "description") if k in d}
    return sc.dumps_dict({**head, "speeds_kmh": [float(v) for v in speeds_kmh], **d})


def loads_kmh(text: str, source: str = "upload") -> tuple[sc.Scenario, tuple[float, ...]]:
    """Parse a scenario file; returns the scenario and its speeds in km/h — exactly as written
    when the file gives ``speeds_kmh``, else converted from the m/s ``speeds``. Raises
    :class:`rail_dyn.scenario.ScenarioError` naming the file, table and key."""
    raw = sc.read_toml_text(text, source)
    scen = sc.Scenario.from_dict(raw, source)
    if "speeds_kmh" in raw:
        return scen, tuple(float(v) for v in raw["speeds_kmh"])
    return scen, tuple(_kmh_of(v) for v in scen.speeds)


def _kmh_of(speed_ms: float) -> float:
    """km/h of a speed given in m/s: the short decimal (9 digits) when it converts back to the
    very same m/s double, else the full conversion. 120 km/h written in SI as
    33.333333333333336 m/s reads back as 120 km/h, not 120.00000000000001, and the engine gets
    exactly the file's m/s speed either way."""
    kmh = float(ms_to_kmh(speed_ms))
    short = round(kmh, 9)
    return short if float(kmh_to_ms(short)) == float(speed_ms) else kmh


def apply_scenario(state: Any, scenario: sc.Scenario, speed_kmh: float | None = None) -> None:
    """Set every input of the dashboard's input model (``state``: ``DashboardState``) from
    ``scenario``, the speed exactly ``speed_kmh`` (km/h) when given."""
    if speed_kmh is not None:
        scenario = dataclasses.replace(scenario, speeds=(kmh_to_ms(speed_kmh),)
                                       + tuple(scenario.speeds[1:]))
    state.apply_scenario(scenario)
    if speed_kmh is not None and state.speed_kmh != speed_kmh:
        state.speed_kmh = speed_kmh  # the typed value, exactly


__all__ = ["apply_scenario", "dumps_kmh", "loads_kmh"]
