"""Preset sites, tracks and trains from DATA.md (misprints corrected; printed values kept under
clearly named presets).

``site(name)`` / ``sites()`` — soil profiles; ``track(name)`` / ``tracks()`` — track models
(the registry :mod:`rail_dyn.track.registry`); trains are in :mod:`rail_dyn.trains`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .soil.layers import Layer, SoilProfile


class PresetError(KeyError):
    """Unknown preset name."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0])


def _ledsgaard() -> SoilProfile:
    # DATA.md, Ledsgaard site values (Kaynia et al. 2000; thesis Article I Table 3).
    rows = [(1.1, 72, 500, 1500, 0.04), (3.0, 41, 500, 1260, 0.02), (4.5, 65, 1500, 1475, 0.05),
            (6.0, 87, 1500, 1475, 0.05), (None, 100, 1500, 1475, 0.05)]
    return SoilProfile([Layer.from_wave_speeds(*r) for r in rows], name="ledsgaard")


def _ledsgaard_thesis_table1() -> SoilProfile:
    # As printed in Article I Table 1: E = (1+ν)ρc_S², i.e. c_S is √2 lower than Table 3 states.
    rows = [(1.1, 11.58e6, 0.04, 1500), (3.0, 3.17e6, 0.02, 1260), (4.5, 9.34e6, 0.05, 1475),
            (6.0, 16.73e6, 0.05, 1475), (None, 22.09e6, 0.05, 1475)]
    return SoilProfile([Layer(h, E, 0.49, rho, eta) for h, E, eta, rho in rows],
                       name="ledsgaard_thesis_table1")


# Article II reference soils (E Pa, nu, eta, rho kg/m³).
_SOILS = {"peat": (4e6, 0.48, 0.05, 1300), "sand": (160e6, 0.40, 0.04, 2000),
          "clay": (15e6, 0.30, 0.045, 2000)}


def soil_layer(soil: str, thickness: float | None = None) -> Layer:
    """One Article II reference soil ('peat', 'sand', 'clay') as a layer."""
    E, nu, eta, rho = _SOILS[soil]
    return Layer(thickness, E, nu, rho, eta)


def _homogeneous(soil: str) -> Callable[[], SoilProfile]:
    return lambda: SoilProfile([soil_layer(soil)], name=f"homogeneous_{soil}")


def _over(top: str, bottom: str, h: float = 2.0) -> Callable[[], SoilProfile]:
    return lambda: SoilProfile([soil_layer(top, h), soil_layer(bottom)],
                               name=f"{top}_{h:g}m_over_{bottom}")


_SITES: dict[str, tuple[Callable[[], SoilProfile], str]] = {
    "ledsgaard": (_ledsgaard, "Ledsgaard, Sweden: 5 layers, soft organic clay under a dry crust "
                              "(site values, Kaynia et al. 2000)"),
    "ledsgaard_thesis_table1": (_ledsgaard_thesis_table1,
                                "Ledsgaard as printed in the thesis Article I Table 1 (E half "
                                "of the consistent value)"),
    "homogeneous_sand": (_homogeneous("sand"), "Article II: homogeneous sand half-space"),
    "homogeneous_clay": (_homogeneous("clay"), "Article II: homogeneous clay half-space"),
    "homogeneous_peat": (_homogeneous("peat"), "Article II: homogeneous peat half-space"),
    "peat_over_sand": (_over("peat", "sand"), "Article II: 2 m peat over sand"),
    "peat_over_clay": (_over("peat", "clay"), "Article II: 2 m peat over clay"),
}

DEFAULT_SITE = "ledsgaard"


def sites() -> dict[str, str]:
    """Names of the preset sites → one-line descriptions."""
    return {name: desc for name, (_, desc) in _SITES.items()}


def site(name: str) -> SoilProfile:
    """The preset site ``name`` (see :func:`sites`)."""
    try:
        factory, _ = _SITES[name]
    except KeyError:
        raise PresetError(f"unknown site {name!r}; choose one of {sorted(_SITES)}") from None
    return factory()


def tracks() -> dict[str, str]:
    """Names of the preset tracks → descriptions (the registry :data:`~rail_dyn.track.registry.
    TRACK_MODELS`: each model's class defaults are its DATA.md preset)."""
    from .track.registry import TRACK_MODELS

    return {key: m.description for key, m in TRACK_MODELS.items()}


def track(name: str) -> Any:
    """The preset track ``name`` (see :func:`tracks`): the model's DATA.md defaults.

    >>> track("model1").EI
    80000000.0
    """
    from .track.registry import TRACK_MODELS

    try:
        model = TRACK_MODELS[name]
    except (KeyError, TypeError):
        raise PresetError(f"unknown track {name!r}; choose one of {sorted(TRACK_MODELS)}"
                          ) from None
    return model.build()
